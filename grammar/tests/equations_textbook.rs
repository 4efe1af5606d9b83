//! Textbook bond graphs through causality and equations: the derived state
//! derivatives agree with state equations written by hand (to 1e-12 at random states,
//! parameters and times), junctions conserve power, metadata is complete, and the
//! listings are snapshotted.

mod equations_support;

use bgc_lang::equations::{derive, Step, System};
use bgc_lang::interpret::Interpreter;
use bgc_runtime::{Model, SignalSource, StateKind};
use equations_support::textbook::*;
use equations_support::*;

fn system(g: &bgc_lang::elaborate::Graph) -> System {
    let (s, d) = derive(g);
    assert!(d.is_empty(), "{}", bgc_lang::causality::plain_text(&d));
    let s = s.expect("a system");
    check_ir(&s);
    s
}

/// Junction and 2-port power structure at random parameters in `params`.
fn check_power(s: &System, params: &[(f64, f64)]) {
    let mut rng = Rng::new(5);
    for seed in 0..5 {
        let p: Vec<Option<f64>> = params
            .iter()
            .map(|&(lo, hi)| Some(rng.uniform(lo, hi)))
            .collect();
        check_power_structure(s, &p, seed);
    }
}

#[test]
fn rlc_matches_hand_equations() {
    let s = system(&rlc());
    let (p, q) = (state(&s, "inductor.p"), state(&s, "capacitor.q"));
    let ranges = [(1.0, 20.0), (0.1, 5.0), (0.1, 2.0), (1e-3, 1e-1)];
    check_against(&s, &ranges, 50, &|_, x, k| {
        let (v, r, l, c) = (k[0], k[1], k[2], k[3]);
        let i = x[p] / l;
        let mut d = vec![0.0; 2];
        d[p] = v - r * i - x[q] / c;
        d[q] = i;
        d
    });
    check_power(&s, &ranges);
    // Energies are the closed forms; the output is the current.
    let model = Interpreter::new(s.clone());
    let k = model.prepare(&[None; 4]);
    let x = [0.3, -0.002];
    let mut energy = [0.0; 2];
    model.stored_energy(&x, &k, &mut energy);
    assert!((energy[p] - 0.3f64.powi(2) / (2.0 * 0.5)).abs() < 1e-15);
    assert!((energy[q] - 0.002f64.powi(2) / (2.0 * 1e-3)).abs() < 1e-15);
    let mut y = [0.0];
    model.outputs(0.0, &x, &k, &mut y);
    assert!((y[0] - 0.3 / 0.5).abs() < 1e-15);
    insta::assert_snapshot!("rlc", s.display());
}

#[test]
fn mass_spring_damper_matches_hand_equations() {
    let s = system(&mass_spring_damper());
    let (p, q) = (state(&s, "mass.p"), state(&s, "spring.q"));
    let ranges = [
        (0.5, 5.0),
        (10.0, 500.0),
        (0.0, 10.0),
        (0.0, 20.0),
        (0.5, 10.0),
        (-1.0, 1.0),
    ];
    check_against(&s, &ranges, 50, &|t, x, k| {
        let (m, ks, c, f0, w) = (k[0], k[1], k[2], k[3], k[4]);
        let mut d = vec![0.0; 2];
        d[p] = f0 * (w * t).sin() - ks * x[q] - c * x[p] / m;
        d[q] = x[p] / m;
        d
    });
    check_power(&s, &ranges);
    // The initial momentum is m v0, from the parameters; the compliance 1/k is a
    // hoisted constant, so no step reads parameters alone.
    let model = Interpreter::new(s.clone());
    let k = model.prepare(&[Some(3.0), None, None, None, None, Some(0.25)]);
    let mut x0 = [0.0; 2];
    model.initial_state(&k, &mut x0);
    assert_eq!(x0[p], 0.75);
    assert_eq!(x0[q], 0.0);
    assert_eq!(s.constants.len(), 1, "{}", s.display());
    let mut energy = [0.0; 2];
    model.stored_energy(&[1.0, 0.1], &k, &mut energy);
    assert!((energy[q] - 0.1f64.powi(2) * 100.0 / 2.0).abs() < 1e-12);
    insta::assert_snapshot!("mass_spring_damper", s.display());
}

#[test]
fn lever_matches_hand_equations() {
    let s = system(&lever());
    let (p1, q, p2) = (
        state(&s, "mass1.p"),
        state(&s, "spring.q"),
        state(&s, "mass2.p"),
    );
    let ranges = [
        (0.5, 3.0),
        (0.5, 5.0),
        (0.2, 4.0),
        (10.0, 100.0),
        (0.0, 2.0),
        (-5.0, 5.0),
    ];
    check_against(&s, &ranges, 50, &|_, x, k| {
        let (m1, m2, n, kc, c2, f) = (k[0], k[1], k[2], k[3], k[4], k[5]);
        let mut d = vec![0.0; 3];
        d[p1] = f - kc * x[q] / n;
        d[q] = x[p1] / (m1 * n) - x[p2] / m2;
        d[p2] = kc * x[q] - c2 * x[p2] / m2;
        d
    });
    check_power(&s, &ranges);
    insta::assert_snapshot!("lever", s.display());
}

fn load_torque(t: f64) -> f64 {
    let (xs, ys) = ([0.0, 1.0, 2.0], [0.0, 0.05, 0.02]);
    if t <= xs[0] {
        return ys[0];
    }
    if t >= xs[2] {
        return ys[2];
    }
    let i = if t < xs[1] { 0 } else { 1 };
    ys[i] + (ys[i + 1] - ys[i]) * (t - xs[i]) / (xs[i + 1] - xs[i])
}

#[test]
fn dc_motor_matches_hand_equations() {
    let s = system(&dc_motor());
    let (pl, pj) = (state(&s, "coil.p"), state(&s, "rotor.p"));
    let ranges = [
        (1.0, 48.0),
        (0.5, 3.0),
        (0.005, 0.1),
        (0.01, 1.0),
        (0.001, 0.1),
        (0.0, 0.01),
    ];
    check_against(&s, &ranges, 50, &|t, x, k| {
        let (v, ra, la, km, j, b) = (k[0], k[1], k[2], k[3], k[4], k[5]);
        let (i, w) = (x[pl] / la, x[pj] / j);
        let mut d = vec![0.0; 2];
        d[pl] = v - ra * i - km * w;
        d[pj] = km * i - b * w - load_torque(t);
        d
    });
    check_power(&s, &ranges);
    assert_eq!(s.tables.len(), 1);
    assert_eq!(s.tables[0].ys, vec![0.0, 0.05, 0.02]);
    insta::assert_snapshot!("dc_motor", s.display());
}

#[test]
fn network_matches_hand_equations() {
    let s = system(&network());
    let (q1, pl, q2) = (
        state(&s, "cap1.q"),
        state(&s, "coil.p"),
        state(&s, "cap2.q"),
    );
    let ranges = [
        (-1.0, 1.0),
        (1e-4, 1e-2),
        (10.0, 1000.0),
        (1.0, 10.0),
        (0.01, 1.0),
        (1e-4, 1e-2),
        (10.0, 100.0),
    ];
    check_against(&s, &ranges, 50, &|_, x, k| {
        let (i0, c1, r1, r2, l, c2, r3) = (k[0], k[1], k[2], k[3], k[4], k[5], k[6]);
        let (e1, e2, il) = (x[q1] / c1, x[q2] / c2, x[pl] / l);
        let mut d = vec![0.0; 3];
        d[q1] = i0 - e1 / r1 - il;
        d[pl] = e1 - r2 * il - e2;
        d[q2] = il - e2 / r3;
        d
    });
    check_power(&s, &ranges);
    insta::assert_snapshot!("network", s.display());
}

#[test]
fn quarter_car_matches_hand_equations() {
    let s = system(&quarter_car());
    let ix = |n| state(&s, n);
    let (qt, pu, qs, ps, h) = (
        ix("tyre.q"),
        ix("unsprung.p"),
        ix("spring.q"),
        ix("sprung.p"),
        ix("height"),
    );
    assert_eq!(s.info.states[h].kind, StateKind::Integral);
    assert_eq!(s.info.states[qt].kind, StateKind::Displacement);
    let ranges = [
        (100.0, 400.0),
        (20.0, 60.0),
        (1e4, 3e4),
        (500.0, 3000.0),
        (1e5, 3e5),
        (0.0, 100.0),
        (9.0, 10.0),
        (0.0, 0.1),
        (1.0, 20.0),
    ];
    check_against(&s, &ranges, 100, &|t, x, k| {
        let (ms, mu, ks, cs, kt, ct, g, a, w) =
            (k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8]);
        let vr = a * w * (w * t).sin();
        let (vu, vs) = (x[pu] / mu, x[ps] / ms);
        let ft = (kt * x[qt] + ct * (vr - vu)).max(0.0) * if x[qt] > 0.0 { 1.0 } else { 0.0 };
        let fs = ks * x[qs] + cs * (vu - vs);
        let mut d = vec![0.0; 5];
        d[qt] = vr - vu;
        d[pu] = ft - mu * g - fs;
        d[qs] = vu - vs;
        d[ps] = fs - ms * g;
        d[h] = vs;
        d
    });
    check_power(&s, &ranges);
    // The nonlinear tyre has no closed-form energy; the linear spring has.
    assert!(s.states[qt].energy.is_none());
    assert!(s.states[qs].energy.is_some());
    assert!(s.states[h].energy.is_none());
    // Metadata.
    let info = &s.info;
    assert_eq!(info.outputs, vec!["acc".to_string(), "height".to_string()]);
    assert_eq!(info.parameters[0].name, "m_s");
    assert_eq!(info.parameters[0].default, 250.0);
    let road = info.element_index("road").unwrap();
    assert!(
        info.elements[road].modulated_by.is_empty(),
        "vr reads only t and parameters"
    );
    let group = &info.groups[0];
    assert_eq!(group.name, "suspension");
    assert_eq!(group.elements.len(), 3, "flattened without duplicates");
    assert_eq!(info.elements.len(), 13);
    assert_eq!(info.bonds.len(), 12);
    insta::assert_snapshot!("quarter_car", s.display());
}

#[test]
fn rr_loop_is_solved() {
    let s = system(&rr_loop());
    let q = state(&s, "cap.q");
    let ranges = [
        (-5.0, 5.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1e-3, 1.0),
    ];
    check_against(&s, &ranges, 50, &|_, x, k| {
        let (i0, r1, r2, r3, c) = (k[0], k[1], k[2], k[3], k[4]);
        let eb = x[q] / c;
        let ea = (i0 + eb / r2) / (1.0 / r1 + 1.0 / r2);
        vec![(ea - eb) / r2 - eb / r3]
    });
    check_power(&s, &ranges);
    let text = s.display();
    assert!(
        s.steps.iter().any(
            |st| matches!(st, Step::Assign { origin, .. } if origin.what.contains("algebraic loop"))
        ),
        "{text}"
    );
    insta::assert_snapshot!("rr_loop", text);
}

/// A modulated R whose law reads a signal that reads a state and a bond: both are
/// listed (transitively), and time and parameters are not.
#[test]
fn modulated_by_is_transitive() {
    use bgc_lang::elaborate::ElementKind::*;
    let mut b = Builder::new("modulated");
    let m = b.param("m", 1.0);
    let f = b.lin(Se, "push", X::num(1.0));
    let v = b.junction(One, "v");
    let mass = b.lin(I, "mass", m);
    let spring = b.lin(C, "spring", X::num(0.1));
    b.bond(f, v);
    b.bond(v, mass);
    b.bond(v, spring);
    let sp = b.state(spring);
    let fm = b.f(mass);
    let inner = b.signal("inner", sp * 2.0 + X::t());
    let outer = b.signal("outer", inner * fm);
    let damper = b.lin(R, "damper", outer + 1.0);
    b.bond(v, damper);
    // A law that names its own bond is not modulated by it.
    let drag = b.law(
        R,
        "drag",
        bgc_lang::elaborate::PortVariable::Effort,
        X::num(0.0),
    );
    let drag_bond = b.bond(v, drag);
    b.g.elements[drag].law = bgc_lang::elaborate::Law::Equation {
        output: bgc_lang::elaborate::PortVariable::Effort,
        expr: (X::q(bgc_lang::elaborate::Quantity::Flow(drag_bond)) * 0.3).0,
    };
    let s = system(&b.g);
    let d = s.info.element_index("damper").unwrap();
    let q = state(&s, "spring.q");
    assert_eq!(
        s.info.elements[d].modulated_by,
        vec![SignalSource::State(q), SignalSource::Flow(1)]
    );
    assert!(s.info.elements[mass].modulated_by.is_empty());
    assert!(s.info.elements[drag].modulated_by.is_empty());
    // Hand check: dp = 1 - (1 + (2q + t) * p/m) * p/m - 0.3 p/m - q / 0.1.
    let pi = state(&s, "mass.p");
    check_against(&s, &[(0.5, 2.0)], 30, &|t, x, k| {
        let vel = x[pi] / k[0];
        let mut d = vec![0.0; 2];
        d[pi] = 1.0 - (1.0 + (2.0 * x[q] + t) * vel) * vel - 0.3 * vel - x[q] / 0.1;
        d[q] = vel;
        d
    });
}

#[test]
fn json_round_trips() {
    let s = system(&quarter_car());
    let json = serde_json::to_string(&s).unwrap();
    let back: System = serde_json::from_str(&json).unwrap();
    assert_eq!(back, s);
}

/// Two loops that share node b's effort: one tear variable solves both (1x1).
#[test]
fn loops_sharing_a_variable_need_one_tear() {
    let s = system(&ladder());
    assert!(!s.steps.iter().any(|st| matches!(st, Step::Linear { .. })));
    let solved = s
        .steps
        .iter()
        .filter(|st| matches!(st, Step::Assign { origin, .. } if origin.what.contains("algebraic loop")))
        .count();
    assert_eq!(solved, 1, "{}", s.display());
    let q = state(&s, "cap.q");
    let ranges = [
        (-5.0, 5.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1e-3, 1.0),
    ];
    check_against(&s, &ranges, 50, &|_, x, k| {
        let (i0, r1, r2, r3, r4, r5, c) = (k[0], k[1], k[2], k[3], k[4], k[5], k[6]);
        let ec = x[q] / c;
        // Nodal equations of a and b, solved by Cramer's rule:
        //   (1/r1 + 1/r2) ea - eb/r2 = i0
        //   -ea/r2 + (1/r2 + 1/r3 + 1/r4) eb = ec/r4
        let (a11, a12, a21, a22) = (
            1.0 / r1 + 1.0 / r2,
            -1.0 / r2,
            -1.0 / r2,
            1.0 / r2 + 1.0 / r3 + 1.0 / r4,
        );
        let (b1, b2) = (i0, ec / r4);
        let det = a11 * a22 - a12 * a21;
        let eb = (a11 * b2 - a21 * b1) / det;
        vec![(eb - ec) / r4 - ec / r5]
    });
    check_power(&s, &ranges);
    insta::assert_snapshot!("ladder", s.display());
}

/// A bridge: the loops at b and c share no variable; one 2x2 linear solve.
#[test]
fn coupled_loops_are_solved_together() {
    let s = system(&bridge());
    let linear: Vec<&Step> = s
        .steps
        .iter()
        .filter(|st| matches!(st, Step::Linear { .. }))
        .collect();
    assert_eq!(linear.len(), 1, "{}", s.display());
    let Step::Linear {
        unknowns,
        matrix,
        rhs,
        ..
    } = linear[0]
    else {
        unreachable!()
    };
    assert_eq!(unknowns.len(), 2, "{}", s.display());
    assert_eq!((matrix.len(), matrix[0].len(), rhs.len()), (2, 2, 1 + 1));
    let q = state(&s, "cap.q");
    let ranges = [
        (-5.0, 5.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1.0, 100.0),
        (1e-3, 1.0),
    ];
    check_against(&s, &ranges, 50, &|_, x, k| {
        let (i0, r1, r2, r3, r4, r5, c) = (k[0], k[1], k[2], k[3], k[4], k[5], k[6]);
        let ea = x[q] / c;
        // Nodal equations of b and c:
        //   (1/r1 + 1/r3 + 1/r5) eb - ec/r5 = ea/r1
        //   -eb/r5 + (1/r2 + 1/r4 + 1/r5) ec = ea/r2
        let (a11, a12, a21, a22) = (
            1.0 / r1 + 1.0 / r3 + 1.0 / r5,
            -1.0 / r5,
            -1.0 / r5,
            1.0 / r2 + 1.0 / r4 + 1.0 / r5,
        );
        let (b1, b2) = (ea / r1, ea / r2);
        let det = a11 * a22 - a12 * a21;
        let eb = (b1 * a22 - a12 * b2) / det;
        let ec = (a11 * b2 - a21 * b1) / det;
        vec![i0 - (ea - eb) / r1 - (ea - ec) / r2]
    });
    check_power(&s, &ranges);
    insta::assert_snapshot!("bridge", s.display());
}

#[test]
fn an_empty_model_derives_an_empty_system() {
    let b = Builder::new("empty");
    let s = system(&b.g);
    assert!(s.steps.is_empty() && s.states.is_empty());
    assert_eq!(s.display(), "model empty\nequations:\n");
}
