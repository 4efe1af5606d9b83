//! Textbook bond graphs, built directly (the same models exist as `.bg` files under
//! `tests/textbook/`). Each function documents its physics; the tests hold the
//! hand-written state equations.

use super::*;
use bgc_lang::elaborate::ElementKind::*;

/// Series RLC driven by a voltage source: `Se V -> 1 -> {R, I L, C}`.
pub fn rlc() -> Graph {
    let mut b = Builder::new("rlc");
    let v = b.param("V", 12.0);
    let r = b.param("R", 2.0);
    let l = b.param("L", 0.5);
    let c = b.param("C", 1e-3);
    let src = b.lin(Se, "source", v);
    let loop_ = b.junction(One, "loop");
    let res = b.lin(R, "resistor", r);
    let ind = b.lin(I, "inductor", l);
    let cap = b.lin(C, "capacitor", c);
    b.bond(src, loop_);
    b.bond(loop_, res);
    b.bond(loop_, ind);
    b.bond(loop_, cap);
    let i = b.f(ind);
    b.output("current", i);
    b.g
}

/// Mass-spring-damper driven by `F0 sin(w t)`; the spring is given by its stiffness
/// (`C = 1 / k`), the mass starts with momentum `m v0`.
pub fn mass_spring_damper() -> Graph {
    let mut b = Builder::new("mass_spring_damper");
    let m = b.param("m", 2.0);
    let k = b.param("k", 100.0);
    let c = b.param("c", 3.0);
    let f0 = b.param("F0", 10.0);
    let w = b.param("w", 5.0);
    let v0 = b.param("v0", 0.5);
    let force = b.lin(Se, "force", f0 * X::call(Func::Sin, vec![w * X::t()]));
    let v = b.junction(One, "v");
    let mass = b.lin(I, "mass", m.clone());
    let spring = b.lin(C, "spring", X::num(1.0) / k);
    let damper = b.lin(R, "damper", c);
    b.bond(force, v);
    b.bond(v, mass);
    b.bond(v, spring);
    b.bond(v, damper);
    b.init(mass, m * v0);
    let x = b.state(spring);
    b.output("x", x);
    b.g
}

/// Two masses joined by a lever (TF, `v1 = n v2`) through a spring `k_c` on the far
/// side; a force drives mass 1, mass 2 has a damper to ground.
pub fn lever() -> Graph {
    let mut b = Builder::new("lever");
    let m1 = b.param("m1", 1.0);
    let m2 = b.param("m2", 3.0);
    let n = b.param("n", 2.0);
    let kc = b.param("k_c", 50.0);
    let c2 = b.param("c2", 0.7);
    let f = b.param("F", 4.0);
    let force = b.lin(Se, "force", f);
    let v1 = b.junction(One, "v1");
    let mass1 = b.lin(I, "mass1", m1);
    let lever = b.lin(TF, "lever", n);
    let link = b.junction(Zero, "link");
    let spring = b.lin(C, "spring", X::num(1.0) / kc);
    let v2 = b.junction(One, "v2");
    let mass2 = b.lin(I, "mass2", m2);
    let damper = b.lin(R, "damper", c2);
    b.bond(force, v1);
    b.bond(v1, mass1);
    b.bond(v1, lever);
    b.bond(lever, link);
    b.bond(link, spring);
    b.bond(link, v2);
    b.bond(v2, mass2);
    b.bond(v2, damper);
    b.g
}

/// DC motor: armature `Se V -> 1 {R winding, I coil}`, gyrator `Km` to the shaft
/// `1 {I J, R b}`, and a load torque from a table of time (MSe).
pub fn dc_motor() -> Graph {
    let mut b = Builder::new("dc_motor");
    let v = b.param("V", 24.0);
    let ra = b.param("Ra", 1.5);
    let la = b.param("La", 0.02);
    let km = b.param("Km", 0.1);
    let j = b.param("J", 0.01);
    let bf = b.param("b", 1e-3);
    let load = b.table("load", &[(0.0, 0.0), (1.0, 0.05), (2.0, 0.02)]);
    let supply = b.lin(Se, "supply", v);
    let armature = b.junction(One, "armature");
    let res = b.lin(R, "winding", ra);
    let ind = b.lin(I, "coil", la);
    let motor = b.lin(GY, "motor", km);
    let shaft = b.junction(One, "shaft");
    let rotor = b.lin(I, "rotor", j);
    let friction = b.lin(R, "friction", bf);
    let torque = b.lin(
        MSe,
        "load_torque",
        -X(Expr::Table(load, Box::new(X::t().0))),
    );
    b.bond(supply, armature);
    b.bond(armature, res);
    b.bond(armature, ind);
    b.bond(armature, motor);
    b.bond(motor, shaft);
    b.bond(shaft, rotor);
    b.bond(shaft, friction);
    b.bond(torque, shaft);
    let w = b.f(rotor);
    b.output("speed", w);
    b.g
}

/// Electrical network with two 0-junctions (nodes): current source into node a
/// (`cap1`, conductance `res1`), branch `res2` + `coil` to node b (`cap2`, `res3`).
pub fn network() -> Graph {
    let mut b = Builder::new("network");
    let i0 = b.param("I0", 0.3);
    let c1 = b.param("C1", 2e-3);
    let r1 = b.param("R1", 100.0);
    let r2 = b.param("R2", 5.0);
    let l = b.param("L", 0.1);
    let c2 = b.param("C2", 1e-3);
    let r3 = b.param("R3", 50.0);
    let src = b.lin(Sf, "source", i0);
    let na = b.junction(Zero, "a");
    let cap1 = b.lin(C, "cap1", c1);
    let res1 = b.lin(R, "res1", r1);
    let branch = b.junction(One, "branch");
    let res2 = b.lin(R, "res2", r2);
    let ind = b.lin(I, "coil", l);
    let nb = b.junction(Zero, "b");
    let cap2 = b.lin(C, "cap2", c2);
    let res3 = b.lin(R, "res3", r3);
    b.bond(src, na);
    b.bond(na, cap1);
    b.bond(na, res1);
    b.bond(na, branch);
    b.bond(branch, res2);
    b.bond(branch, ind);
    b.bond(branch, nb);
    b.bond(nb, cap2);
    b.bond(nb, res3);
    let vb = b.e(cap2);
    b.output("v_b", vb);
    b.g
}

/// Quarter car: road velocity source `A w sin(w t)`, one-sided nonlinear tyre
/// `e = max(0, k_t q + c_t f) * (q > 0)`, unsprung and sprung masses with gravity,
/// suspension spring and damper in parallel, and an integrator of the body velocity.
pub fn quarter_car() -> Graph {
    let mut b = Builder::new("quarter_car");
    let m_s = b.param("m_s", 250.0);
    let m_u = b.param("m_u", 40.0);
    let k_s = b.param("k_s", 1.6e4);
    let c_s = b.param("c_s", 1e3);
    let k_t = b.param("k_t", 1.6e5);
    let c_t = b.param("c_t", 50.0);
    let g = b.param("g", 9.81);
    let a = b.param("A", 0.05);
    let w = b.param("omega", 8.0);
    let vr = b.signal("vr", a * w.clone() * X::call(Func::Sin, vec![w * X::t()]));
    let road = b.lin(MSf, "road", vr);
    let contact = b.junction(Zero, "contact");
    let tyre = b.law(
        C,
        "tyre",
        PortVariable::Effort,
        X::call(
            Func::Max,
            vec![X::num(0.0), k_t * own_state() + c_t * own_f()],
        ) * own_state().gt(X::num(0.0)),
    );
    let wheel = b.junction(One, "wheel");
    let unsprung = b.lin(I, "unsprung", m_u.clone());
    let g_u = b.lin(Se, "g_u", -(m_u * g.clone()));
    let susp = b.junction(Zero, "susp");
    let rel = b.junction(One, "rel");
    let spring = b.lin(C, "spring", X::num(1.0) / k_s);
    let damper = b.lin(R, "damper", c_s);
    let body = b.junction(One, "body");
    let sprung = b.lin(I, "sprung", m_s.clone());
    let g_s = b.lin(Se, "g_s", -(m_s.clone() * g));
    b.bond(road, contact);
    b.bond(contact, tyre);
    b.bond(contact, wheel);
    b.bond(wheel, unsprung);
    b.bond(g_u, wheel);
    b.bond(wheel, susp);
    b.bond(susp, rel);
    b.bond(rel, spring);
    b.bond(rel, damper);
    b.bond(susp, body);
    b.bond(body, sprung);
    b.bond(g_s, body);
    let vs = b.f(sprung);
    let height = b.integrator("height", vs, X::num(0.0));
    let acc = b.e(sprung) / m_s;
    b.output("acc", acc);
    b.output("height", height);
    b.group("suspension", vec![spring, damper, rel, spring]);
    b.g
}

/// R-R algebraic loop: current source into node a with `R1` to ground, `R2` from a
/// to node b, where `C` and `R3` go to ground. In resistance form `R1` closes a causal
/// loop through `R2`.
pub fn rr_loop() -> Graph {
    rr_loop_with(None)
}

/// The same with `R1` nonlinear `e = R1 f + beta f^3` (fixed in resistance form): the
/// loop is then nonlinear.
pub fn nonlinear_loop() -> Graph {
    rr_loop_with(Some(0.5))
}

fn rr_loop_with(beta: Option<f64>) -> Graph {
    let mut b = Builder::new(if beta.is_some() {
        "nonlinear_loop"
    } else {
        "rr_loop"
    });
    let i0 = b.param("I0", 2.0);
    let r1 = b.param("R1", 10.0);
    let r2 = b.param("R2", 20.0);
    let r3 = b.param("R3", 30.0);
    let c = b.param("C", 0.01);
    let src = b.lin(Sf, "source", i0);
    let na = b.junction(Zero, "a");
    let res1 = match beta {
        None => b.lin(R, "r1", r1),
        Some(beta) => b.law(
            R,
            "r1",
            PortVariable::Effort,
            r1 * own_f() + own_f().pow(3.0) * beta,
        ),
    };
    let branch = b.junction(One, "branch");
    let res2 = b.lin(R, "r2", r2);
    let nb = b.junction(Zero, "b");
    let cap = b.lin(C, "cap", c);
    let res3 = b.lin(R, "r3", r3);
    b.bond(src, na);
    b.bond(na, res1);
    b.bond(na, branch);
    b.bond(branch, res2);
    b.bond(branch, nb);
    b.bond(nb, cap);
    b.bond(nb, res3);
    b.g
}

/// Two masses joined rigidly by a lever: the second inertia is in derivative causality.
pub fn rigid_lever() -> Graph {
    let mut b = Builder::new("rigid_lever");
    let m1 = b.param("m1", 1.0);
    let m2 = b.param("m2", 3.0);
    let n = b.param("n", 2.0);
    let f = b.param("F", 4.0);
    let force = b.lin(Se, "force", f);
    let v1 = b.junction(One, "v1");
    let mass1 = b.lin(I, "mass1", m1);
    let lever = b.lin(TF, "lever", n);
    let v2 = b.junction(One, "v2");
    let mass2 = b.lin(I, "mass2", m2);
    b.bond(force, v1);
    b.bond(v1, mass1);
    b.bond(v1, lever);
    b.bond(lever, v2);
    b.bond(v2, mass2);
    b.g
}

/// Two effort sources on one 0-junction.
pub fn two_efforts() -> Graph {
    let mut b = Builder::new("two_efforts");
    let v1 = b.param("V1", 1.0);
    let v2 = b.param("V2", 2.0);
    let s1 = b.lin(Se, "battery1", v1);
    let s2 = b.lin(Se, "battery2", v2);
    let node = b.junction(Zero, "node");
    let load = b.lin(R, "load", X::num(10.0));
    b.bond(s1, node);
    b.bond(s2, node);
    b.bond(node, load);
    b.g
}

/// A nonlinear damper written `f = g(e)` on a mass's velocity junction: the mass fixes
/// the flow, so the law would have to be inverted.
pub fn inverted_law() -> Graph {
    let mut b = Builder::new("inverted_law");
    let m = b.param("m", 1.0);
    let v = b.junction(One, "v");
    let mass = b.lin(I, "mass", m);
    let drag = b.law(
        R,
        "drag",
        PortVariable::Flow,
        X::call(Func::Sqrt, vec![X::call(Func::Abs, vec![own_e()])]),
    );
    b.bond(v, mass);
    b.bond(v, drag);
    b.g
}

/// Resistor ladder: current source into node a (`r1` to ground), `r2` from a to node
/// b (`r3` to ground), `r4` from b to node c (`cap` and `r5` to ground). With the
/// resistors in resistance form where free, two coupled algebraic loops (through
/// `r1`-`r2` and through `r2`-`r3`) need a 2x2 linear solve.
pub fn ladder() -> Graph {
    let mut b = Builder::new("ladder");
    let i0 = b.param("I0", 1.0);
    let r: Vec<X> = (1..=5)
        .map(|i| b.param(&format!("R{i}"), 10.0 * i as f64))
        .collect();
    let c = b.param("C", 0.01);
    let src = b.lin(Sf, "source", i0);
    let na = b.junction(Zero, "a");
    let r1 = b.lin(R, "r1", r[0].clone());
    let s1 = b.junction(One, "s1");
    let r2 = b.lin(R, "r2", r[1].clone());
    let nb = b.junction(Zero, "b");
    let r3 = b.lin(R, "r3", r[2].clone());
    let s2 = b.junction(One, "s2");
    let r4 = b.lin(R, "r4", r[3].clone());
    let nc = b.junction(Zero, "c");
    let cap = b.lin(C, "cap", c);
    let r5 = b.lin(R, "r5", r[4].clone());
    b.bond(src, na);
    b.bond(na, r1);
    b.bond(na, s1);
    b.bond(s1, r2);
    b.bond(s1, nb);
    b.bond(nb, r3);
    b.bond(nb, s2);
    b.bond(s2, r4);
    b.bond(s2, nc);
    b.bond(nc, cap);
    b.bond(nc, r5);
    b.g
}

/// Wheatstone bridge fed by a current source into node a, which holds a capacitor:
/// `r1` a-b, `r2` a-c, `r3` b-ground, `r4` c-ground, `r5` b-c. The algebraic loops at
/// b and at c share no variable, so the coupled loop needs a 2x2 linear solve.
pub fn bridge() -> Graph {
    let mut b = Builder::new("bridge");
    let i0 = b.param("I0", 1.0);
    let r: Vec<X> = (1..=5)
        .map(|i| b.param(&format!("R{i}"), 10.0 * i as f64))
        .collect();
    let c = b.param("C", 0.01);
    let src = b.lin(Sf, "source", i0);
    let na = b.junction(Zero, "a");
    let cap = b.lin(C, "cap", c);
    let ab = b.junction(One, "ab");
    let r1 = b.lin(R, "r1", r[0].clone());
    let ac = b.junction(One, "ac");
    let r2 = b.lin(R, "r2", r[1].clone());
    let nb = b.junction(Zero, "b");
    let r3 = b.lin(R, "r3", r[2].clone());
    let nc = b.junction(Zero, "c");
    let r4 = b.lin(R, "r4", r[3].clone());
    let bc = b.junction(One, "bc");
    let r5 = b.lin(R, "r5", r[4].clone());
    b.bond(src, na);
    b.bond(na, cap);
    b.bond(na, ab);
    b.bond(na, ac);
    b.bond(ab, r1);
    b.bond(ab, nb);
    b.bond(ac, r2);
    b.bond(ac, nc);
    b.bond(nb, r3);
    b.bond(nb, bc);
    b.bond(bc, r5);
    b.bond(bc, nc);
    b.bond(nc, r4);
    b.g
}
