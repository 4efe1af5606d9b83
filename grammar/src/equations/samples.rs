//! Small systems built by hand (not by the front end), with known state equations, for
//! tests of the consumers of the IR: the interpreter, the generator (`bgc_codegen`
//! re-exports this module) and the build-script API.
//!
//! Each function documents the equations its system encodes, so a test can check both
//! the generated code and the interpreter against the closed form.

use crate::equations::ir::{
    BondId, BondVars, ConstDef, ConstId, IrExpr, Leaf, Origin, ParamDef, ParamId, StateDef,
    StateId, Step, System, TableData, VarDef, VarId, VarKind,
};
use crate::expr::{BinOp, Expr, Func};
use bgc_runtime::{
    BondInfo, ElementInfo, ElementKind, ModelInfo, ParameterInfo, SignalSource, StateInfo,
    StateKind,
};

fn origin(what: &str) -> Origin {
    Origin {
        what: what.into(),
        span: None,
    }
}
fn var(i: usize) -> IrExpr {
    Expr::Leaf(Leaf::Var(VarId(i)))
}
fn par(i: usize) -> IrExpr {
    Expr::Leaf(Leaf::Param(ParamId(i)))
}
fn cst(i: usize) -> IrExpr {
    Expr::Leaf(Leaf::Const(ConstId(i)))
}
fn st(i: usize) -> IrExpr {
    Expr::Leaf(Leaf::State(StateId(i)))
}
fn bin(op: BinOp, a: IrExpr, b: IrExpr) -> IrExpr {
    Expr::bin(op, a, b)
}
fn mul(a: IrExpr, b: IrExpr) -> IrExpr {
    bin(BinOp::Mul, a, b)
}
fn sub(a: IrExpr, b: IrExpr) -> IrExpr {
    bin(BinOp::Sub, a, b)
}
fn add(a: IrExpr, b: IrExpr) -> IrExpr {
    bin(BinOp::Add, a, b)
}
fn div(a: IrExpr, b: IrExpr) -> IrExpr {
    bin(BinOp::Div, a, b)
}
fn assign(var: usize, expr: IrExpr, what: &str) -> Step {
    Step::Assign {
        var: VarId(var),
        expr,
        origin: origin(what),
    }
}
fn vdef(name: &str, kind: VarKind) -> VarDef {
    VarDef {
        name: name.into(),
        kind,
    }
}
fn element(name: &str, kind: ElementKind, bonds: Vec<usize>) -> ElementInfo {
    ElementInfo {
        name: name.into(),
        kind,
        bonds,
        modulated_by: vec![],
    }
}
fn bond(name: &str, from: usize, to: usize) -> BondInfo {
    BondInfo {
        name: name.into(),
        from,
        to,
    }
}
fn param(name: &str, default: f64, unit: Option<&str>) -> ParameterInfo {
    ParameterInfo {
        name: name.into(),
        default,
        unit: unit.map(str::to_string),
    }
}
/// `x^2 / (2 c)` with `c` a leaf.
fn quadratic(x: IrExpr, c: IrExpr) -> IrExpr {
    div(bin(BinOp::Pow, x, Expr::Num(2.0)), mul(Expr::Num(2.0), c))
}

/// Mass-spring-damper driven by a constant force:
/// `Se force -> 1 v; v -> I mass (m); v -> C spring (1/k); v -> R damper (c)`.
///
/// Parameters `m = 2 [kg]`, `k = 50 [N/m]`, `c = 0.3 [N*s/m]`, `F = m * 9.81 [N]`;
/// constant `1/m`. States `mass.p`, `spring.q` (initially `p = 0.5 m`, `q = 0`):
/// `dp = F - k q - c p / m`, `dq = p / m`. Output `x = q`.
pub fn msd() -> System {
    let vars = vec![
        vdef("f_mass", VarKind::Flow(BondId(1))),
        vdef("f_force", VarKind::Flow(BondId(0))),
        vdef("f_spring", VarKind::Flow(BondId(2))),
        vdef("f_damper", VarKind::Flow(BondId(3))),
        vdef("e_force", VarKind::Effort(BondId(0))),
        vdef("e_spring", VarKind::Effort(BondId(2))),
        vdef("e_damper", VarKind::Effort(BondId(3))),
        vdef("e_mass", VarKind::Effort(BondId(1))),
        vdef("dp_mass", VarKind::Derivative(StateId(0))),
        vdef("dq_spring", VarKind::Derivative(StateId(1))),
        vdef("out_x", VarKind::Output(0)),
    ];
    let steps = vec![
        assign(0, mul(st(0), cst(0)), "I mass"),
        assign(1, var(0), "1-junction v"),
        assign(2, var(0), "1-junction v"),
        assign(3, var(0), "1-junction v"),
        assign(4, par(3), "Se force"),
        assign(5, mul(st(1), par(1)), "C spring"),
        assign(6, mul(par(2), var(3)), "R damper"),
        assign(7, sub(sub(var(4), var(5)), var(6)), "1-junction v"),
        assign(8, var(7), "I mass"),
        assign(9, var(2), "C spring"),
    ];
    let info = ModelInfo {
        name: "msd".into(),
        initial_condition: bgc_runtime::InitialCondition::Given,
        units: Default::default(),
        states: vec![
            StateInfo {
                name: "mass.p".into(),
                kind: StateKind::Momentum,
                element: Some(2),
            },
            StateInfo {
                name: "spring.q".into(),
                kind: StateKind::Displacement,
                element: Some(3),
            },
        ],
        parameters: vec![
            param("m", 2.0, Some("kg")),
            param("k", 50.0, Some("N/m")),
            param("c", 0.3, Some("N*s/m")),
            param("F", 2.0 * 9.81, Some("N")),
        ],
        elements: vec![
            element("force", ElementKind::Se, vec![0]),
            element("v", ElementKind::One, vec![0, 1, 2, 3]),
            element("mass", ElementKind::I, vec![1]),
            element("spring", ElementKind::C, vec![2]),
            element("damper", ElementKind::R, vec![3]),
        ],
        bonds: vec![
            bond("force->v", 0, 1),
            bond("v->mass", 1, 2),
            bond("v->spring", 1, 3),
            bond("v->damper", 1, 4),
        ],
        groups: vec![],
        outputs: vec!["x".into()],
    };
    System {
        info,
        params: vec![
            ParamDef {
                default: Expr::Num(2.0),
            },
            ParamDef {
                default: Expr::Num(50.0),
            },
            ParamDef {
                default: Expr::Num(0.3),
            },
            ParamDef {
                default: mul(par(0), Expr::Num(9.81)),
            },
        ],
        constants: vec![ConstDef {
            name: "c_mass_inv".into(),
            expr: div(Expr::Num(1.0), par(0)),
        }],
        states: vec![
            StateDef {
                initial: mul(par(0), Expr::Num(0.5)),
                derivative: VarId(8),
                energy: Some(quadratic(st(0), par(0))),
                origin: origin("I mass"),
            },
            StateDef {
                initial: Expr::Num(0.0),
                derivative: VarId(9),
                energy: Some(mul(
                    mul(Expr::Num(0.5), par(1)),
                    bin(BinOp::Pow, st(1), Expr::Num(2.0)),
                )),
                origin: origin("C spring"),
            },
        ],
        vars,
        steps,
        output_steps: vec![assign(10, st(1), "output x")],
        bonds: vec![
            BondVars {
                effort: VarId(4),
                flow: VarId(1),
            },
            BondVars {
                effort: VarId(7),
                flow: VarId(0),
            },
            BondVars {
                effort: VarId(5),
                flow: VarId(2),
            },
            BondVars {
                effort: VarId(6),
                flow: VarId(3),
            },
        ],
        outputs: vec![VarId(10)],
        tables: vec![],
    }
}

/// A lever between two masses' worth of dynamics, with a switched sinusoidal drive
/// and tabulated friction:
/// `MSe drive -> 1 j1; j1 -> I mass (m); j1 -> TF lever (n) -> 1 j2;
///  j2 -> C spring (1/k); j2 -> R friction (e = fric(f) + c f)`.
///
/// Parameters `m = 1.5`, `n = 2.5`, `k = 80`, `c = 0.4`, `F0 = 3`, `w = 7`,
/// `t_off = 2`; constant `1/n`; table `fric = [(-1, -0.2), (0, 0), (1, 0.2), (2, 0.25)]`.
/// With `v = p / m`, `v2 = v / n`: `dp = F(t) - (k q + fric(v2) + c v2) / n`,
/// `dq = v2`, `F(t) = if t < t_off { F0 sin(w t) } else { 0 }`. Outputs `v2` and the
/// drive power `F v`.
pub fn lever() -> System {
    let vars = vec![
        vdef("f_mass", VarKind::Flow(BondId(1))),           // 0
        vdef("f_drive", VarKind::Flow(BondId(0))),          // 1
        vdef("f_lever_1", VarKind::Flow(BondId(2))),        // 2
        vdef("f_lever_2", VarKind::Flow(BondId(3))),        // 3
        vdef("f_spring", VarKind::Flow(BondId(4))),         // 4
        vdef("f_friction", VarKind::Flow(BondId(5))),       // 5
        vdef("e_drive", VarKind::Effort(BondId(0))),        // 6
        vdef("e_spring", VarKind::Effort(BondId(4))),       // 7
        vdef("e_friction", VarKind::Effort(BondId(5))),     // 8
        vdef("e_lever_2", VarKind::Effort(BondId(3))),      // 9
        vdef("e_lever_1", VarKind::Effort(BondId(2))),      // 10
        vdef("e_mass", VarKind::Effort(BondId(1))),         // 11
        vdef("dp_mass", VarKind::Derivative(StateId(0))),   // 12
        vdef("dq_spring", VarKind::Derivative(StateId(1))), // 13
        vdef("out_v2", VarKind::Output(0)),                 // 14
        vdef("out_drive_power", VarKind::Output(1)),        // 15
    ];
    let t = Expr::Leaf(Leaf::Time);
    let drive = Expr::If(
        Box::new(bin(BinOp::Lt, t.clone(), par(6))),
        Box::new(mul(
            par(4),
            Expr::Call(Func::Sin, vec![mul(par(5), t.clone())]),
        )),
        Box::new(Expr::Num(0.0)),
    );
    let steps = vec![
        assign(0, div(st(0), par(0)), "I mass"),
        assign(1, var(0), "1-junction j1"),
        assign(2, var(0), "1-junction j1"),
        assign(3, mul(var(2), cst(0)), "TF lever"),
        assign(4, var(3), "1-junction j2"),
        assign(5, var(3), "1-junction j2"),
        assign(6, drive, "MSe drive"),
        assign(7, mul(par(2), st(1)), "C spring"),
        assign(
            8,
            add(Expr::Table(0, Box::new(var(5))), mul(par(3), var(5))),
            "R friction",
        ),
        assign(9, add(var(7), var(8)), "1-junction j2"),
        assign(10, mul(var(9), cst(0)), "TF lever"),
        assign(11, sub(var(6), var(10)), "1-junction j1"),
        assign(12, var(11), "I mass"),
        assign(13, var(4), "C spring"),
    ];
    let info = ModelInfo {
        name: "lever".into(),
        initial_condition: bgc_runtime::InitialCondition::Given,
        units: Default::default(),
        states: vec![
            StateInfo {
                name: "mass.p".into(),
                kind: StateKind::Momentum,
                element: Some(2),
            },
            StateInfo {
                name: "spring.q".into(),
                kind: StateKind::Displacement,
                element: Some(5),
            },
        ],
        parameters: vec![
            param("m", 1.5, Some("kg")),
            param("n", 2.5, None),
            param("k", 80.0, Some("N/m")),
            param("c", 0.4, Some("N*s/m")),
            param("F0", 3.0, Some("N")),
            param("w", 7.0, Some("rad/s")),
            param("t_off", 2.0, Some("s")),
        ],
        elements: vec![
            ElementInfo {
                modulated_by: vec![],
                ..element("drive", ElementKind::MSe, vec![0])
            },
            element("j1", ElementKind::One, vec![0, 1, 2]),
            element("mass", ElementKind::I, vec![1]),
            element("lever", ElementKind::TF, vec![2, 3]),
            element("j2", ElementKind::One, vec![3, 4, 5]),
            element("spring", ElementKind::C, vec![4]),
            ElementInfo {
                modulated_by: vec![SignalSource::Flow(5)],
                ..element("friction", ElementKind::R, vec![5])
            },
        ],
        bonds: vec![
            bond("drive->j1", 0, 1),
            bond("j1->mass", 1, 2),
            bond("j1->lever", 1, 3),
            bond("lever->j2", 3, 4),
            bond("j2->spring", 4, 5),
            bond("j2->friction", 4, 6),
        ],
        groups: vec![group("load", &[4, 5, 6])],
        outputs: vec!["v2".into(), "drive_power".into()],
    };
    let params: Vec<ParamDef> = [1.5, 2.5, 80.0, 0.4, 3.0, 7.0, 2.0]
        .iter()
        .map(|&v| ParamDef {
            default: Expr::Num(v),
        })
        .collect();
    System {
        info,
        params,
        constants: vec![ConstDef {
            name: "c_lever_inv_n".into(),
            expr: div(Expr::Num(1.0), par(1)),
        }],
        states: vec![
            StateDef {
                initial: Expr::Num(0.0),
                derivative: VarId(12),
                energy: Some(quadratic(st(0), par(0))),
                origin: origin("I mass"),
            },
            StateDef {
                initial: Expr::Num(0.01),
                derivative: VarId(13),
                energy: Some(mul(
                    mul(Expr::Num(0.5), par(2)),
                    bin(BinOp::Pow, st(1), Expr::Num(2.0)),
                )),
                origin: origin("C spring"),
            },
        ],
        vars,
        steps,
        output_steps: vec![
            assign(14, var(3), "output v2"),
            assign(15, mul(var(6), var(1)), "output drive_power"),
        ],
        bonds: [(6, 1), (11, 0), (10, 2), (9, 3), (7, 4), (8, 5)]
            .iter()
            .map(|&(effort, flow)| BondVars {
                effort: VarId(effort),
                flow: VarId(flow),
            })
            .collect(),
        outputs: vec![VarId(14), VarId(15)],
        tables: vec![TableData {
            name: "fric".into(),
            xs: vec![-1.0, 0.0, 1.0, 2.0],
            ys: vec![-0.2, 0.0, 0.2, 0.25],
        }],
    }
}

fn group(name: &str, elements: &[usize]) -> bgc_runtime::GroupInfo {
    bgc_runtime::GroupInfo {
        name: name.into(),
        elements: elements.to_vec(),
    }
}

/// An algebraic loop solved as one `Step::Linear`: `u` solves
/// `[[p, 1], [1, 2 + q^2]] u = [1, p]`, `dp = u0 - 0.1 p`,
/// `dq = u1 - 0.1 q + (0.3 - q) 0.5 + 0.2 / (1 + p^2)`
/// (states `a.p`, `b.q`, no bonds). Exercises pivoting (|p| < 1 swaps rows) and the
/// differentiation of the solve.
pub fn linear_loop() -> System {
    let mut s = msd();
    s.info.name = "linear_loop".into();
    s.info.bonds.clear();
    s.info.elements.clear();
    s.info.outputs = vec!["u0".into()];
    s.info.states[0].name = "a.p".into();
    s.info.states[1].name = "b.q".into();
    s.info.states[0].element = None;
    s.info.states[1].element = None;
    s.info.states[0].kind = StateKind::Integral;
    s.info.states[1].kind = StateKind::Integral;
    s.vars = vec![
        vdef("u0", VarKind::Temp),
        vdef("u1", VarKind::Temp),
        vdef("dp_a", VarKind::Derivative(StateId(0))),
        vdef("dq_b", VarKind::Derivative(StateId(1))),
        vdef("out_u0", VarKind::Output(0)),
    ];
    s.steps = vec![
        Step::Linear {
            unknowns: vec![VarId(0), VarId(1)],
            matrix: vec![
                vec![st(0), Expr::Num(1.0)],
                vec![
                    Expr::Num(1.0),
                    add(Expr::Num(2.0), bin(BinOp::Pow, st(1), Expr::Num(2.0))),
                ],
            ],
            rhs: vec![Expr::Num(1.0), st(0)],
            origin: origin("algebraic loop u0, u1"),
        },
        assign(2, sub(var(0), mul(Expr::Num(0.1), st(0))), "a"),
        // Number-first operands (`0.3 - q`, `0.2 / (1 + p^2)`): the generator reorders
        // or converts these, so they must keep their values and derivatives.
        assign(
            3,
            add(
                add(
                    sub(var(1), mul(Expr::Num(0.1), st(1))),
                    mul(sub(Expr::Num(0.3), st(1)), Expr::Num(0.5)),
                ),
                div(
                    Expr::Num(0.2),
                    add(Expr::Num(1.0), bin(BinOp::Pow, st(0), Expr::Num(2.0))),
                ),
            ),
            "b",
        ),
    ];
    s.output_steps = vec![assign(4, var(0), "output u0")];
    s.outputs = vec![VarId(4)];
    s.bonds.clear();
    s.states[0].derivative = VarId(2);
    s.states[1].derivative = VarId(3);
    s.states[0].energy = None;
    s.states[1].energy = None;
    s
}

/// Every sample.
pub fn all() -> Vec<System> {
    vec![msd(), lever(), linear_loop()]
}
