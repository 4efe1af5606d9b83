//! Test support for the causality and equation tests: a small builder of [`Graph`]
//! values (so that the stages are tested without the parser), expression operators,
//! a deterministic random generator, and evaluation of a derived system through the
//! interpreter.

#![allow(dead_code)]

use bgc_lang::diagnostic::{FileId, Span};
use bgc_lang::elaborate::*;
use bgc_lang::equations::System;
use bgc_lang::expr::{BinOp, Expr, Func};
use bgc_lang::interpret::Interpreter;
use bgc_runtime::Model;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A graph expression with arithmetic operators.
#[derive(Clone, Debug)]
pub struct X(pub GExpr);

impl X {
    pub fn num(v: f64) -> X {
        X(Expr::Num(v))
    }
    pub fn t() -> X {
        X(Expr::Leaf(Quantity::Time))
    }
    pub fn q(q: Quantity) -> X {
        X(Expr::Leaf(q))
    }
    pub fn call(f: Func, args: Vec<X>) -> X {
        X(Expr::Call(f, args.into_iter().map(|a| a.0).collect()))
    }
    pub fn pow(self, n: f64) -> X {
        X(Expr::bin(BinOp::Pow, self.0, Expr::Num(n)))
    }
    pub fn gt(self, o: X) -> X {
        X(Expr::bin(BinOp::Gt, self.0, o.0))
    }
}

macro_rules! binop {
    ($tr:ident, $m:ident, $op:expr) => {
        impl $tr for X {
            type Output = X;
            fn $m(self, o: X) -> X {
                X(Expr::bin($op, self.0, o.0))
            }
        }
        impl $tr<f64> for X {
            type Output = X;
            fn $m(self, o: f64) -> X {
                X(Expr::bin($op, self.0, Expr::Num(o)))
            }
        }
    };
}
binop!(Add, add, BinOp::Add);
binop!(Sub, sub, BinOp::Sub);
binop!(Mul, mul, BinOp::Mul);
binop!(Div, div, BinOp::Div);

impl Neg for X {
    type Output = X;
    fn neg(self) -> X {
        X(Expr::Neg(Box::new(self.0)))
    }
}

/// Builds a [`Graph`] with distinct fake spans (one per declaration), so that
/// diagnostics can be checked for pointing at the right declaration.
pub struct Builder {
    pub g: Graph,
    next: u32,
}

impl Builder {
    pub fn new(name: &str) -> Self {
        Builder {
            g: Graph {
                name: name.into(),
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
            },
            next: 0,
        }
    }
    fn span(&mut self) -> Span {
        self.next += 10;
        Span::new(FileId(0), self.next as usize, self.next as usize + 5)
    }
    pub fn param(&mut self, name: &str, default: f64) -> X {
        self.param_expr(name, X::num(default))
    }
    pub fn param_expr(&mut self, name: &str, default: X) -> X {
        let span = self.span();
        self.g.params.push(Param {
            name: name.into(),
            default: default.0,
            unit: None,
            span,
            description: None,
        });
        X::q(Quantity::Param(ParamId(self.g.params.len() - 1)))
    }
    pub fn element(&mut self, kind: ElementKind, name: &str, law: Law) -> ElementId {
        let span = self.span();
        self.g.elements.push(Element {
            name: name.into(),
            kind,
            law,
            bonds: vec![],
            initial: None,
            span,
            description: None,
        });
        ElementId(self.g.elements.len() - 1)
    }
    /// An element with a linear law.
    pub fn lin(&mut self, kind: ElementKind, name: &str, value: X) -> ElementId {
        self.element(kind, name, Law::Linear(value.0))
    }
    pub fn junction(&mut self, kind: ElementKind, name: &str) -> ElementId {
        self.element(kind, name, Law::None)
    }
    /// An element with a nonlinear law `output = expr`.
    pub fn law(
        &mut self,
        kind: ElementKind,
        name: &str,
        output: PortVariable,
        expr: X,
    ) -> ElementId {
        self.element(
            kind,
            name,
            Law::Equation {
                output,
                expr: expr.0,
            },
        )
    }
    /// A bond from -> to; 2-port bonds must be added in port order.
    pub fn bond(&mut self, from: ElementId, to: ElementId) -> BondId {
        let span = self.span();
        let name = format!(
            "{}->{}",
            self.g.elements[from].name, self.g.elements[to].name
        );
        self.g.bonds.push(Bond {
            name,
            from,
            to,
            span,
        });
        let b = BondId(self.g.bonds.len() - 1);
        self.g.elements[from].bonds.push(b);
        self.g.elements[to].bonds.push(b);
        b
    }
    pub fn chain(&mut self, els: &[ElementId]) {
        for w in els.windows(2) {
            self.bond(w[0], w[1]);
        }
    }
    pub fn signal(&mut self, name: &str, e: X) -> X {
        let span = self.span();
        self.g.signals.push(Signal {
            name: name.into(),
            expr: e.0,
            span,
        });
        X::q(Quantity::Signal(SignalId(self.g.signals.len() - 1)))
    }
    pub fn integrator(&mut self, name: &str, rate: X, initial: X) -> X {
        let span = self.span();
        self.g.integrators.push(Integrator {
            name: name.into(),
            rate: rate.0,
            initial: initial.0,
            span,
        });
        X::q(Quantity::Integral(IntegratorId(
            self.g.integrators.len() - 1,
        )))
    }
    pub fn output(&mut self, name: &str, e: X) {
        let span = self.span();
        self.g.outputs.push(Output {
            name: name.into(),
            expr: e.0,
            span,
            description: None,
        });
    }
    pub fn table(&mut self, name: &str, points: &[(f64, f64)]) -> usize {
        let span = self.span();
        self.g.tables.push(Table {
            name: name.into(),
            xs: points.iter().map(|p| p.0).collect(),
            ys: points.iter().map(|p| p.1).collect(),
            unit: None,
            header: Vec::new(),
            span,
        });
        self.g.tables.len() - 1
    }
    pub fn group(&mut self, name: &str, elements: Vec<ElementId>) {
        let span = self.span();
        self.g.groups.push(Group {
            name: name.into(),
            elements,
            span,
        });
    }
    pub fn init(&mut self, el: ElementId, e: X) {
        self.g.elements[el].initial = Some(e.0);
    }
    /// The effort of the (single) bond of a 1-port.
    pub fn e(&self, el: ElementId) -> X {
        X::q(Quantity::Effort(self.g.elements[el].bonds[0]))
    }
    pub fn f(&self, el: ElementId) -> X {
        X::q(Quantity::Flow(self.g.elements[el].bonds[0]))
    }
    pub fn state(&self, el: ElementId) -> X {
        X::q(Quantity::State(el))
    }
}

pub fn own_e() -> X {
    X::q(Quantity::OwnEffort(0))
}
pub fn own_f() -> X {
    X::q(Quantity::OwnFlow(0))
}
pub fn own_state() -> X {
    X::q(Quantity::OwnState)
}

/// xorshift64*: deterministic pseudo-random numbers for the derivative checks.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// Evaluates the derived derivatives at `t`, `x` with parameter values `params`
/// (every parameter overridden), through the interpreter.
pub fn derivatives(system: &System, t: f64, x: &[f64], params: &[f64]) -> Vec<f64> {
    let model = Interpreter::new(system.clone());
    let overrides: Vec<Option<f64>> = params.iter().map(|&p| Some(p)).collect();
    let k = model.prepare(&overrides);
    let mut dx = vec![0.0; x.len()];
    model.derivatives(t, x, &k, &mut dx);
    dx
}

/// Hand-written state equations: `(t, x, params) -> dx`.
pub type HandEquations<'a> = dyn Fn(f64, &[f64], &[f64]) -> Vec<f64> + 'a;

/// Compares derived derivatives with hand-written state equations at `n` random
/// points (states in [-2, 2], parameters in their given ranges, t in [0, 3]).
pub fn check_against(
    system: &System,
    param_ranges: &[(f64, f64)],
    n: usize,
    hand: &HandEquations<'_>,
) {
    assert_eq!(system.params.len(), param_ranges.len(), "parameter count");
    let mut rng = Rng::new(17);
    let ns = system.states.len();
    for _ in 0..n {
        let t = rng.uniform(0.0, 3.0);
        let x: Vec<f64> = (0..ns).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let p: Vec<f64> = param_ranges
            .iter()
            .map(|&(lo, hi)| rng.uniform(lo, hi))
            .collect();
        let got = derivatives(system, t, &x, &p);
        let want = hand(t, &x, &p);
        assert_eq!(got.len(), want.len());
        for i in 0..ns {
            let scale = want[i].abs().max(1.0);
            assert!(
                (got[i] - want[i]).abs() <= 1e-12 * scale,
                "state {} ({}): derived {} hand {} at t={t} x={x:?} p={p:?}\n{}",
                i,
                system.info.states[i].name,
                got[i],
                want[i],
                system.display()
            );
        }
    }
}

/// The index of a state by name (panics in tests when absent).
pub fn state(system: &System, name: &str) -> usize {
    system
        .info
        .state_index(name)
        .unwrap_or_else(|| panic!("no state {name}: {:?}", system.info.states))
}
pub mod textbook;

/// What [`derive_file`] gives: the system, the rendered diagnostics, the graph and
/// the diagnostics.
pub type FileResult = (
    Option<System>,
    String,
    Option<Graph>,
    Vec<bgc_lang::diagnostic::Diagnostic>,
);

/// Elaborates a `.bg` file (path relative to the workspace root) and derives its
/// equations; returns the system (if any), the diagnostics rendered with their source,
/// and the graph.
pub fn derive_file(
    relative: &str,
) -> (
    Option<System>,
    String,
    Option<Graph>,
    Vec<bgc_lang::diagnostic::Diagnostic>,
) {
    let path = std::path::Path::new("..").join(relative);
    let mut sources = bgc_lang::diagnostic::Sources::default();
    let (graph, mut diags) = bgc_lang::elaborate::elaborate_file(&mut sources, &path, &[]);
    let system = match &graph {
        Some(g) if !bgc_lang::diagnostic::has_errors(&diags) => {
            let (s, more) = bgc_lang::equations::derive(g);
            diags.extend(more);
            s
        }
        _ => None,
    };
    let text = bgc_lang::render_diagnostics(&sources, &diags);
    (system, text, graph, diags)
}

/// At random states and times (parameters at their defaults): every junction has a
/// common effort (0) or flow (1) and a signed sum of zero, and every junction and
/// 2-port conserves power.
pub fn check_power_structure(s: &System, overrides: &[Option<f64>], seed: u64) {
    use bgc_runtime::ElementKind;
    let model = Interpreter::new(s.clone());
    let info = model.info().clone();
    let mut rng = Rng::new(seed);
    let k = model.prepare(overrides);
    for _ in 0..20 {
        let x: Vec<f64> = (0..info.states.len())
            .map(|_| rng.uniform(-2.0, 2.0))
            .collect();
        let nb = info.bonds.len();
        let (mut dx, mut e, mut f) = (vec![0.0; x.len()], vec![0.0; nb], vec![0.0; nb]);
        model.instrumented(rng.uniform(0.0, 3.0), &x, &k, &mut dx, &mut e, &mut f);
        for (j, el) in info.elements.iter().enumerate() {
            let sign = |b: usize| if info.bonds[b].to == j { 1.0 } else { -1.0 };
            let power: f64 = el.bonds.iter().map(|&b| sign(b) * e[b] * f[b]).sum();
            let scale: f64 = el
                .bonds
                .iter()
                .map(|&b| (e[b] * f[b]).abs())
                .sum::<f64>()
                .max(1.0);
            let tol = 1e-12 * scale;
            match el.kind {
                ElementKind::Zero | ElementKind::One => {
                    let zero = el.kind == ElementKind::Zero;
                    let common = if zero { &e } else { &f };
                    let c0 = common[el.bonds[0]];
                    for &b in &el.bonds {
                        assert!(
                            (common[b] - c0).abs() <= 1e-12 * c0.abs().max(1.0),
                            "{}: {} vs {c0}",
                            el.name,
                            common[b]
                        );
                    }
                    let terms: Vec<f64> = el
                        .bonds
                        .iter()
                        .map(|&b| sign(b) * if zero { f[b] } else { e[b] })
                        .collect();
                    let sum: f64 = terms.iter().sum();
                    let mag: f64 = terms.iter().map(|v| v.abs()).sum::<f64>().max(1.0);
                    assert!(sum.abs() <= 1e-12 * mag, "{} sum {sum}", el.name);
                    assert!(power.abs() <= tol, "{} power {power}", el.name);
                }
                kind if kind.is_two_port() => {
                    assert!(power.abs() <= tol, "{} power {power}", el.name);
                }
                _ => {}
            }
        }
    }
}

/// Checks the guarantees of the equation IR with the library's validator
/// ([`System::validate`]), failing with every broken one.
pub fn check_ir(s: &System) {
    if let Err(errs) = s.validate() {
        panic!(
            "{}: broken IR guarantees:\n{}",
            s.info.name,
            errs.join("\n")
        );
    }
}
