//! Focused checks of what elaboration guarantees (beyond the snapshots): port order,
//! name resolution, ordering, expansion counts, const overrides.

use bgc_lang::diagnostic::{has_errors, Sources};
use bgc_lang::elaborate::{
    elaborate_source, BondId, ElementId, ElementKind, Graph, IntegratorId, Law, ParamId, Quantity,
    SignalId,
};
use bgc_lang::expr::{Expr, Func};
use bgc_lang::render_diagnostics;

fn elab_consts(text: &str, consts: &[(String, f64)]) -> Graph {
    let mut sources = Sources::default();
    let id = sources.add("tests/valid/inline.bg", text.to_string());
    let (g, d) = elaborate_source(&mut sources, id, consts);
    assert!(!has_errors(&d), "{}", render_diagnostics(&sources, &d));
    g.expect("graph")
}

fn elab(text: &str) -> Graph {
    elab_consts(text, &[])
}

fn errors(text: &str) -> String {
    let mut sources = Sources::default();
    let id = sources.add("tests/valid/inline.bg", text.to_string());
    let (g, d) = elaborate_source(&mut sources, id, &[]);
    assert!(g.is_none() && has_errors(&d));
    render_diagnostics(&sources, &d)
}

fn el(g: &Graph, name: &str) -> ElementId {
    ElementId(
        g.elements
            .iter()
            .position(|e| e.name == name)
            .unwrap_or_else(|| panic!("no element {name}")),
    )
}

fn param(g: &Graph, name: &str) -> ParamId {
    ParamId(g.params.iter().position(|p| p.name == name).unwrap())
}

#[test]
fn two_port_port_one_is_the_incoming_bond() {
    let g = elab(
        "model m { Se s = 1; 1 a; 1 b; I ma = 1; I mb = 1; TF t = 2;
           t -> b; a -> t; s -> a; a -> ma; b -> mb; }",
    );
    let t = &g.elements[el(&g, "t")];
    let p1 = &g.bonds[t.bonds[0]];
    let p2 = &g.bonds[t.bonds[1]];
    assert_eq!(
        (g.elements[p1.from].name.as_str(), p1.to),
        ("a", el(&g, "t"))
    );
    assert_eq!(
        (p2.from, g.elements[p2.to].name.as_str()),
        (el(&g, "t"), "b")
    );
}

#[test]
fn explicit_ports_override_direction() {
    let g = elab(
        "model m { Se s = 1; 1 a; 1 b; I ma = 1; I mb = 1; TF t = 2;
           t.1 -> a; b -> t.2; s -> a; a -> ma; b -> mb; }",
    );
    let t = &g.elements[el(&g, "t")];
    assert_eq!(g.elements[g.bonds[t.bonds[0]].to].name, "a");
    assert_eq!(g.elements[g.bonds[t.bonds[1]].from].name, "b");
    // One explicit port fixes the other, even against the direction.
    let g = elab(
        "model m { Se s = 1; 1 a; 1 b; I ma = 1; I mb = 1; GY t = 2;
           a -> t.2; t -> b; s -> a; a -> ma; b -> mb; }",
    );
    let t = &g.elements[el(&g, "t")];
    assert_eq!(g.elements[g.bonds[t.bonds[0]].to].name, "b");
    assert_eq!(g.elements[g.bonds[t.bonds[1]].from].name, "a");
}

#[test]
fn names_resolve_to_the_right_quantities() {
    let g = elab(
        "model m { Se s = 1; 1 v; 0 n; I mass = 1; C spring = 1; TF t = 2; I m2 = 1;
           s -> v; v -> mass; v -> n; n -> spring; n -> t -> m2;
           b: v -> n2; 0 n2; R r = 1; n2 -> r;
           signal a = v.f + n.e + mass.p + spring.q + mass.e + t.f2 + b.e; }",
    );
    let s = &g.signals[0];
    let mut leaves = Vec::new();
    s.expr.for_each_leaf(&mut |q| leaves.push(*q));
    let bond_of = |e: &str| g.elements[el(&g, e)].bonds[0];
    let v = &g.elements[el(&g, "v")];
    let n = &g.elements[el(&g, "n")];
    match leaves[0] {
        Quantity::Flow(b) => assert!(v.bonds.contains(&b)),
        other => panic!("{other:?}"),
    }
    match leaves[1] {
        Quantity::Effort(b) => assert!(n.bonds.contains(&b)),
        other => panic!("{other:?}"),
    }
    assert_eq!(leaves[2], Quantity::State(el(&g, "mass")));
    assert_eq!(leaves[3], Quantity::State(el(&g, "spring")));
    assert_eq!(leaves[4], Quantity::Effort(bond_of("mass")));
    assert_eq!(leaves[5], Quantity::Flow(g.elements[el(&g, "t")].bonds[1]));
    let named = BondId(g.bonds.iter().position(|b| b.name == "b").unwrap());
    assert_eq!(leaves[6], Quantity::Effort(named));
}

#[test]
fn parameters_and_signals_are_in_dependency_order() {
    let g = elab(
        "model m { param a = b * c; param b = c + 1; param c = 2;
           signal x = y + z; signal y = z * 2; signal z = t;
           Se s = a; 1 v; I mass = 1; s -> v; v -> mass; output o = x; }",
    );
    let names: Vec<&str> = g.params.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["c", "b", "a"]);
    for (i, p) in g.params.iter().enumerate() {
        p.default.for_each_leaf(&mut |q| {
            if let Quantity::Param(j) = q {
                assert!(j.0 < i, "{} refers to a later parameter", p.name);
            }
        });
    }
    let names: Vec<&str> = g.signals.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["z", "y", "x"]);
    // The output still points at x after the reordering.
    assert_eq!(g.outputs[0].expr, Expr::Leaf(Quantity::Signal(SignalId(2))));
}

#[test]
fn instances_prefix_names_and_bind_parameters() {
    let g = elab(
        "submodel sd(top) { param k = 5; input u; 1 top; C s = 1 / k; top -> s; signal w = u * 2; }
         model m { param k_f = 7; Sf src = 1; 1 v; I mass = 1;
           sd front(k = k_f, u = t); sd rear(u = 0);
           src -> v; v -> mass; v -> front.top; rear.top -> v;
           output o = front.w + rear.s.q; }",
    );
    let fk = param(&g, "front.k");
    assert_eq!(
        g.params[fk].default,
        Expr::Leaf(Quantity::Param(param(&g, "k_f")))
    );
    assert_eq!(g.params[param(&g, "rear.k")].default, Expr::Num(5.0));
    let spring = &g.elements[el(&g, "front.s")];
    assert_eq!(
        spring.law,
        Law::Linear(Expr::bin(
            bgc_lang::expr::BinOp::Div,
            Expr::Num(1.0),
            Expr::Leaf(Quantity::Param(fk))
        ))
    );
    let u = g.signals.iter().position(|s| s.name == "front.u").unwrap();
    assert_eq!(g.signals[u].expr, Expr::Leaf(Quantity::Time));
    el(&g, "rear.s");
}

#[test]
fn beam_expands_to_the_agreed_names_and_counts() {
    let text = "const n = 3;
        model m { param L = 5; beam frame(L = L, rhoA = 10, EI = 1e6, modes = n, zeta = 0.01) {
            point A at 1; point B at 4; point C at 2.5; }
          1 v; frame.A -> v; frame.B -> v; frame.C -> v; I mass = 1; v -> mass; }";
    for (modes, consts) in [
        (3usize, vec![]),
        (0, vec![("n".to_string(), 0.0)]),
        (1, vec![("n".to_string(), 1.0)]),
    ] {
        let g = elab_consts(text, &consts);
        let count = |prefix: &str| {
            g.elements
                .iter()
                .filter(|e| e.name.starts_with(prefix))
                .count()
        };
        assert_eq!(count("frame.mode["), modes);
        assert_eq!(count("frame.mode_mass["), modes);
        assert_eq!(count("frame.mode_spring["), modes);
        assert_eq!(count("frame.mode_damper["), modes);
        for p in ["A", "B", "C"] {
            assert_eq!(
                g.elements[el(&g, &format!("frame.{p}"))].kind,
                ElementKind::Zero
            );
            // One external bond plus heave, pitch and one per mode.
            assert_eq!(
                g.elements[el(&g, &format!("frame.{p}"))].bonds.len(),
                3 + modes
            );
            el(&g, &format!("frame.{p}_heave"));
            el(&g, &format!("frame.{p}_pitch"));
            assert_eq!(count(&format!("frame.{p}_mode[")), modes);
        }
        let flex = g
            .groups
            .iter()
            .find(|gr| gr.name == "frame.flexible")
            .unwrap();
        assert_eq!(flex.elements.len(), modes * (4 + 3));
        // TFs: port 1 from the point junction, port 2 to the mode junction.
        for n in 1..=modes {
            let t = &g.elements[el(&g, &format!("frame.B_mode[{n}]"))];
            assert_eq!(g.elements[g.bonds[t.bonds[0]].from].name, "frame.B");
            assert_eq!(
                g.elements[g.bonds[t.bonds[1]].to].name,
                format!("frame.mode[{n}]")
            );
            match &t.law {
                Law::Linear(Expr::Call(Func::BeamShape, args)) => {
                    assert_eq!(args[0], Expr::Num(n as f64));
                    assert_eq!(args[1], Expr::Leaf(Quantity::Param(param(&g, "frame.s_B"))));
                    assert_eq!(args[2], Expr::Leaf(Quantity::Param(param(&g, "frame.L"))));
                }
                other => panic!("{other:?}"),
            }
        }
        let pitch_tf = &g.elements[el(&g, "frame.A_pitch")];
        assert_eq!(
            pitch_tf.law,
            Law::Linear(Expr::bin(
                bgc_lang::expr::BinOp::Sub,
                Expr::Leaf(Quantity::Param(param(&g, "frame.s_A"))),
                Expr::Leaf(Quantity::Param(param(&g, "frame.s_ref")))
            ))
        );
    }
}

#[test]
fn groups_list_groups_and_instances() {
    let g = elab(
        "submodel p(a) { 1 a; I m = 1; a -> m; }
         model m { Sf s = 1; 1 v; s -> v; p one; p two; v -> one.a; v -> two.a;
           group g1 = [one]; group g2 = [g1, s]; group g3 = [g2, two, g1]; }",
    );
    let names = |gr: &str| -> Vec<String> {
        let gr = g.groups.iter().find(|x| x.name == gr).unwrap();
        let mut v: Vec<String> = gr
            .elements
            .iter()
            .map(|e| g.elements[*e].name.clone())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names("g1"), ["one.a", "one.m"]);
    assert_eq!(names("g2"), ["one.a", "one.m", "s"]);
    assert_eq!(names("g3"), ["one.a", "one.m", "s", "two.a", "two.m"]);
}

#[test]
fn nonlinear_laws_use_own_variables() {
    let g = elab(
        "model m { param k = 2; param e = 100; Sf s = 1; 1 v; s -> v; v -> c; v -> r;
           C c: e = k * q ^ 3 + e0; R r: f = e / k; param e0 = 1; }",
    );
    let c = &g.elements[el(&g, "c")];
    let mut leaves = Vec::new();
    if let Law::Equation { expr, .. } = &c.law {
        expr.for_each_leaf(&mut |q| leaves.push(*q));
    }
    assert_eq!(
        leaves,
        [
            Quantity::Param(param(&g, "k")),
            Quantity::OwnState,
            Quantity::Param(param(&g, "e0"))
        ]
    );
    let r = &g.elements[el(&g, "r")];
    let mut leaves = Vec::new();
    if let Law::Equation { expr, .. } = &r.law {
        expr.for_each_leaf(&mut |q| leaves.push(*q));
    }
    // `e` in R's law is its own effort, not the parameter `e`.
    assert_eq!(
        leaves,
        [Quantity::OwnEffort(0), Quantity::Param(param(&g, "k"))]
    );
}

#[test]
fn consts_and_loops_unroll_with_overrides() {
    let text = "const n = 2; model m { Sf s = 1; 1 v; s -> v;
        for i in 1..=n { I m[i] = i; v -> m[i]; } for j in 0..n { output o[j] = m[j + 1].p; } }";
    let g = elab(text);
    assert_eq!(
        g.elements
            .iter()
            .filter(|e| e.kind == ElementKind::I)
            .count(),
        2
    );
    let g = elab_consts(text, &[("n".into(), 5.0)]);
    assert_eq!(
        g.elements
            .iter()
            .filter(|e| e.kind == ElementKind::I)
            .count(),
        5
    );
    assert_eq!(g.elements[el(&g, "m[4]")].law, Law::Linear(Expr::Num(4.0)));
    assert_eq!(g.outputs.len(), 5);
    assert_eq!(
        g.outputs[4].expr,
        Expr::Leaf(Quantity::State(el(&g, "m[5]")))
    );
}

#[test]
fn integrals_become_integrators() {
    let g = elab(
        "model m { param th0 = 0.1; Sf s = 1; 1 v; I mass = 1; s -> v; v -> mass;
           signal theta = integral(v.f, th0); signal d = 2 * integral(abs(v.f), 0); }",
    );
    assert_eq!(g.integrators.len(), 2);
    assert_eq!(g.integrators[0].name, "theta");
    assert_eq!(
        g.integrators[0].initial,
        Expr::Leaf(Quantity::Param(ParamId(0)))
    );
    assert_eq!(
        g.signals[0].expr,
        Expr::Leaf(Quantity::Integral(IntegratorId(0)))
    );
    assert_eq!(g.integrators[1].name, "d#1");
}

#[test]
fn error_messages_name_the_problem() {
    assert!(
        errors("model m { Se s = 1; 1 v; I mass = 1; s -> v; v -> mass; mass -> v; }")
            .contains("I `mass` has 2 bonds, but an I has exactly one")
    );
    assert!(errors("model m { signal theta = integral(t, 0); Sf s = 1; 1 v; TF r = theta; I i = 1; s -> v -> r -> i; }")
        .contains("use MTF"));
    assert!(
        errors("model m { Sf s = 1; 1 v; I mass = 1; s -> v; v -> mass; output o = mas.p; }")
            .contains("did you mean `mass`?")
    );
}

/// Evaluates a constant expression (numbers and operators only).
fn eval(e: &bgc_lang::elaborate::GExpr) -> f64 {
    use bgc_lang::expr::BinOp::*;
    let b = |c: bool| if c { 1.0 } else { 0.0 };
    match e {
        Expr::Num(v) => *v,
        Expr::Neg(a) => -eval(a),
        Expr::Not(a) => b(eval(a) == 0.0),
        Expr::Bin(op, x, y) => {
            let (x, y) = (eval(x), eval(y));
            match op {
                Add => x + y,
                Sub => x - y,
                Mul => x * y,
                Div => x / y,
                Pow => x.powf(y),
                Lt => b(x < y),
                Le => b(x <= y),
                Gt => b(x > y),
                Ge => b(x >= y),
                Eq => b(x == y),
                Ne => b(x != y),
                And => b(x != 0.0 && y != 0.0),
                Or => b(x != 0.0 || y != 0.0),
            }
        }
        Expr::If(c, x, y) => {
            if eval(c) != 0.0 {
                eval(x)
            } else {
                eval(y)
            }
        }
        Expr::Call(Func::Max, a) => eval(&a[0]).max(eval(&a[1])),
        other => panic!("not constant: {other:?}"),
    }
}

#[test]
fn operator_precedence_and_associativity() {
    let cases: &[(&str, f64)] = &[
        ("1 + 2 * 3", 7.0),
        ("(1 + 2) * 3", 9.0),
        ("10 - 4 - 3", 3.0),
        ("64 / 4 / 2", 8.0),
        ("2 ^ 3 ^ 2", 512.0),
        ("-2 ^ 2", -4.0),
        ("(-2) ^ 2", 4.0),
        ("2 ^ -1", 0.5),
        ("2 * -3", -6.0),
        ("- -3", 3.0),
        ("1 + 2 < 4", 1.0),
        ("1 < 2 == 1", 1.0),
        ("0 || 1 && 0", 0.0),
        ("1 || 0 && 0", 1.0),
        ("!0 + 1", 2.0),
        ("!(1 > 2) * 5", 5.0),
        ("3 >= 3 && 2 != 2", 0.0),
        ("if(2 > 1, 10, 20) + max(1, 2)", 12.0),
        ("1e3 + 2.5E-1 + 0.5e+1", 1005.25),
        ("+4 - +1", 3.0),
    ];
    for (text, want) in cases {
        let g = elab(&format!(
            "model m {{ param p = {text}; Se s = p; 1 v; I i = 1; s -> v; v -> i; }}"
        ));
        let got = eval(&g.params[0].default);
        assert_eq!(got, *want, "{text}");
    }
}

mod printer_roundtrip {
    use super::*;
    use bgc_lang::elaborate::{expr_string, GExpr};
    use bgc_lang::expr::BinOp;
    use proptest::prelude::*;

    fn tree() -> impl Strategy<Value = GExpr> {
        let leaf = prop_oneof![
            (0u32..20).prop_map(|v| Expr::Num(v as f64)),
            (-5i32..0).prop_map(|v| Expr::Num(v as f64 / 2.0))
        ];
        leaf.prop_recursive(5, 40, 3, |inner| {
            let op = prop::sample::select(vec![
                BinOp::Add,
                BinOp::Sub,
                BinOp::Mul,
                BinOp::Div,
                BinOp::Pow,
                BinOp::Lt,
                BinOp::Le,
                BinOp::Eq,
                BinOp::Ne,
                BinOp::And,
                BinOp::Or,
            ]);
            prop_oneof![
                (op, inner.clone(), inner.clone()).prop_map(|(o, a, b)| Expr::bin(o, a, b)),
                inner.clone().prop_map(|a| Expr::Neg(Box::new(a))),
                inner.clone().prop_map(|a| Expr::Not(Box::new(a))),
                (inner.clone(), inner.clone(), inner).prop_map(|(c, a, b)| Expr::If(
                    Box::new(c),
                    Box::new(a),
                    Box::new(b)
                )),
            ]
        })
    }

    fn empty() -> Graph {
        Graph {
            name: String::new(),
            params: vec![],
            elements: vec![],
            bonds: vec![],
            signals: vec![],
            integrators: vec![],
            outputs: vec![],
            groups: vec![],
            tables: vec![],
            initial_equilibrium: false,
            units_warn: false,
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

        /// What the dump prints parses back to an expression with the same value:
        /// the printer's brackets agree with the parser's precedence.
        #[test]
        fn printed_expressions_parse_back(e in tree()) {
            let text = expr_string(&empty(), &e);
            let g = elab(&format!("model m {{ param p = {text}; Se s = p; 1 v; I i = 1; s -> v; v -> i; }}"));
            let (want, got) = (eval(&e), eval(&g.params[0].default));
            prop_assert!(want == got || (want.is_nan() && got.is_nan()), "{text}: {want} vs {got}");
        }
    }
}

#[test]
fn init_equilibrium_is_a_model_declaration_and_reaches_the_model_info() {
    let text =
        "model m { param k = 10; param g = 9.81; Se w = -g; 1 v; I mass = 1; C spring = 1 / k; \
                w -> v; v -> mass; v -> spring; init equilibrium; }";
    let g = elab(text);
    assert!(g.initial_equilibrium);
    let (system, diags) = bgc_lang::equations::derive(&g);
    assert!(!has_errors(&diags));
    assert_eq!(
        system.unwrap().info.initial_condition,
        bgc_runtime::InitialCondition::Equilibrium
    );
    let plain = elab(&text.replace("init equilibrium;", ""));
    assert!(!plain.initial_equilibrium);
    // `equilibrium` is not reserved: a state called so can still be initialised.
    let named = elab(
        "model m { Se s = 1; 1 v; I equilibrium = 1; s -> v; v -> equilibrium; \
         init equilibrium.p = 2; }",
    );
    assert!(!named.initial_equilibrium);
    let e = errors(
        "submodel part(top) { 1 top; I mass = 1; top -> mass; init equilibrium; } \
         model m { Se s = 1; part p; s -> p.top; }",
    );
    assert!(e.contains("`init equilibrium` inside a submodel"), "{e}");
}
