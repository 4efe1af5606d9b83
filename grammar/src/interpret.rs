//! The interpreter: evaluates a [`System`] directly and implements
//! [`bgc_runtime::Model`].
//!
//! Guarantees:
//! - One generic evaluator over [`Scalar`] computes values (`f64`) and the exact
//!   Jacobian (`Dual`, one forward pass per state column), so the two cannot disagree
//!   about the equations. The same pass seeded with any vector gives `J v`
//!   ([`Model::jacobian_times`]); the structural pattern
//!   ([`crate::equations::sparsity`]) lets the runtime take one such pass per group
//!   of structurally orthogonal columns.
//! - The semantics are [`crate::expr::semantics`], which generated code, `const`
//!   folding and the equations' evaluation of defaults share: comparisons and logic
//!   give 1/0, `if` takes the branch its condition's value selects, `x ^ n` with a
//!   literal integer `n` is `powi`, tables interpolate linearly and hold at the ends.
//! - [`Step::Linear`] blocks are solved by dense Gaussian elimination with partial
//!   pivoting over the same scalar type, so the Jacobian differentiates the solve.
//! - The evaluation methods allocate nothing once a thread has run them once: scratch
//!   space lives in a per-thread buffer that is reused.
//! - [`Interpreter::new`] folds fixed-value sub-expressions ([`fold`]); that changes
//!   no value, only the cost.

use crate::equations::ir::{IrExpr, Leaf, Step, System};
use crate::equations::sparsity::jacobian_pattern;
use crate::expr::semantics::{self, fold};
use bgc_runtime::sparsity::{Pattern, PatternRef};
use bgc_runtime::{Dual, Model, ModelInfo, Scalar};
use std::cell::RefCell;

/// Evaluates a [`System`] as a [`Model`].
#[derive(Clone, Debug)]
pub struct Interpreter {
    system: System,
    /// Size of the scratch buffer: variables, then room for the largest linear block
    /// (matrix and right-hand side).
    scratch_len: usize,
    /// The structural pattern of the Jacobian, from the folded steps.
    pattern: Option<Pattern>,
}

impl Interpreter {
    pub fn new(mut system: System) -> Self {
        for p in &mut system.params {
            p.default = fold(&p.default);
        }
        for c in &mut system.constants {
            c.expr = fold(&c.expr);
        }
        for s in &mut system.states {
            s.initial = fold(&s.initial);
            if let Some(e) = &mut s.energy {
                *e = fold(e);
            }
        }
        for step in system
            .steps
            .iter_mut()
            .chain(system.output_steps.iter_mut())
        {
            fold_step(step);
        }
        let largest_block = system
            .steps
            .iter()
            .chain(system.output_steps.iter())
            .map(|s| match s {
                Step::Linear { unknowns, .. } => unknowns.len() * (unknowns.len() + 1),
                Step::Assign { .. } => 0,
            })
            .max()
            .unwrap_or(0);
        let scratch_len = system.vars.len() + largest_block;
        let pattern = jacobian_pattern(&system, &system.steps);
        Interpreter {
            system,
            scratch_len,
            pattern,
        }
    }

    /// The (folded) system being interpreted.
    pub fn system(&self) -> &System {
        &self.system
    }

    fn n_params(&self) -> usize {
        self.system.params.len()
    }

    /// Runs `steps` (and `output_steps` when `outputs`), then hands the variables to
    /// `read`.
    fn run<T: ScratchScalar, R>(
        &self,
        t: T,
        x: &[T],
        k: &[f64],
        outputs: bool,
        read: impl FnOnce(&[T]) -> R,
    ) -> R {
        T::with_scratch(self.scratch_len, |scratch| {
            let (vars, block) = scratch.split_at_mut(self.system.vars.len());
            let env = Env {
                t,
                x,
                k,
                n_params: self.n_params(),
                tables: &self.system.tables,
            };
            for step in &self.system.steps {
                exec_step(&env, step, vars, block);
            }
            if outputs {
                for step in &self.system.output_steps {
                    exec_step(&env, step, vars, block);
                }
            }
            read(vars)
        })
    }
}

fn fold_step(step: &mut Step) {
    match step {
        Step::Assign { expr, .. } => *expr = fold(expr),
        Step::Linear { matrix, rhs, .. } => {
            for row in matrix.iter_mut() {
                for a in row.iter_mut() {
                    *a = fold(a);
                }
            }
            for b in rhs.iter_mut() {
                *b = fold(b);
            }
        }
    }
}

/// What the leaves of an expression read.
struct Env<'a, T> {
    t: T,
    x: &'a [T],
    k: &'a [f64],
    n_params: usize,
    tables: &'a [crate::equations::ir::TableData],
}

fn exec_step<T: Scalar>(env: &Env<'_, T>, step: &Step, vars: &mut [T], block: &mut [T]) {
    match step {
        Step::Assign { var, expr, .. } => {
            let v = eval(env, vars, expr);
            vars[var.0] = v;
        }
        Step::Linear {
            unknowns,
            matrix,
            rhs,
            ..
        } => {
            let n = unknowns.len();
            let (a, rest) = block.split_at_mut(n * n);
            let b = &mut rest[..n];
            for i in 0..n {
                for j in 0..n {
                    a[i * n + j] = eval(env, vars, &matrix[i][j]);
                }
                b[i] = eval(env, vars, &rhs[i]);
            }
            solve_dense(n, a, b);
            for (i, &u) in unknowns.iter().enumerate() {
                vars[u.0] = b[i];
            }
        }
    }
}

/// Solves `a u = b` in place (`a` row-major `n x n`, the solution left in `b`) by
/// Gaussian elimination with partial pivoting on the values. A singular block gives
/// non-finite numbers, which the solver reports as a failed step.
pub fn solve_dense<T: Scalar>(n: usize, a: &mut [T], b: &mut [T]) {
    for col in 0..n {
        // The pivot: largest magnitude in this column at or below the diagonal.
        let mut piv = col;
        for r in col + 1..n {
            if a[r * n + col].value().abs() > a[piv * n + col].value().abs() {
                piv = r;
            }
        }
        if piv != col {
            for j in 0..n {
                a.swap(col * n + j, piv * n + j);
            }
            b.swap(col, piv);
        }
        let d = a[col * n + col];
        for r in col + 1..n {
            let factor = a[r * n + col] / d;
            if factor.value() == 0.0 && factor == T::from(0.0) {
                continue;
            }
            for j in col..n {
                let v = a[r * n + j] - factor * a[col * n + j];
                a[r * n + j] = v;
            }
            let v = b[r] - factor * b[col];
            b[r] = v;
        }
    }
    for col in (0..n).rev() {
        let mut s = b[col];
        for j in col + 1..n {
            s = s - a[col * n + j] * b[j];
        }
        b[col] = s / a[col * n + col];
    }
}

fn eval<T: Scalar>(env: &Env<'_, T>, vars: &[T], e: &IrExpr) -> T {
    let leaf = |l: &Leaf| match *l {
        Leaf::Time => env.t,
        Leaf::Param(i) => T::from(env.k[i.0]),
        Leaf::Const(i) => T::from(env.k[env.n_params + i.0]),
        Leaf::State(i) => env.x[i.0],
        Leaf::Var(v) => vars[v.0],
    };
    let table = |i: usize, x: T| {
        let t = &env.tables[i];
        bgc_runtime::math::interpolate(&t.xs, &t.ys, x)
    };
    semantics::evaluate(e, &leaf, &table)
}

/// Scalars with a per-thread scratch buffer, so evaluation does not allocate.
trait ScratchScalar: Scalar {
    fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [Self]) -> R) -> R;
}

thread_local! {
    static SCRATCH_F64: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    static SCRATCH_DUAL: RefCell<Vec<Dual>> = const { RefCell::new(Vec::new()) };
}

fn borrow_scratch<T: Scalar, R>(
    cell: &RefCell<Vec<T>>,
    len: usize,
    f: impl FnOnce(&mut [T]) -> R,
) -> R {
    match cell.try_borrow_mut() {
        Ok(mut buf) => {
            if buf.len() < len {
                buf.resize(len, T::from(0.0));
            }
            f(&mut buf[..len])
        }
        // Re-entered on the same thread (a model evaluated inside another): use a
        // fresh buffer rather than fail.
        Err(_) => f(&mut vec![T::from(0.0); len]),
    }
}

impl ScratchScalar for f64 {
    fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [Self]) -> R) -> R {
        SCRATCH_F64.with(|c| borrow_scratch(c, len, f))
    }
}

impl ScratchScalar for Dual {
    fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [Self]) -> R) -> R {
        SCRATCH_DUAL.with(|c| borrow_scratch(c, len, f))
    }
}

impl Model for Interpreter {
    fn info(&self) -> &ModelInfo {
        &self.system.info
    }

    fn prepare(&self, overrides: &[Option<f64>]) -> Vec<f64> {
        let np = self.n_params();
        let mut k = Vec::with_capacity(np + self.system.constants.len());
        let no_vars: [f64; 0] = [];
        for (i, p) in self.system.params.iter().enumerate() {
            let v = match overrides.get(i).copied().flatten() {
                Some(v) => v,
                None => {
                    let env = Env {
                        t: 0.0,
                        x: &[],
                        k: &k,
                        n_params: np,
                        tables: &self.system.tables,
                    };
                    eval(&env, &no_vars, &p.default)
                }
            };
            k.push(v);
        }
        for c in &self.system.constants {
            let env = Env {
                t: 0.0,
                x: &[],
                k: &k,
                n_params: np,
                tables: &self.system.tables,
            };
            let v = eval(&env, &no_vars, &c.expr);
            k.push(v);
        }
        k
    }

    fn initial_state(&self, k: &[f64], x0: &mut [f64]) {
        let env = Env {
            t: 0.0,
            x: &[],
            k,
            n_params: self.n_params(),
            tables: &self.system.tables,
        };
        for (x, s) in x0.iter_mut().zip(&self.system.states) {
            *x = eval(&env, &[], &s.initial);
        }
    }

    fn derivatives(&self, t: f64, x: &[f64], k: &[f64], dx: &mut [f64]) {
        self.run(t, x, k, false, |vars| {
            for (d, s) in dx.iter_mut().zip(&self.system.states) {
                *d = vars[s.derivative.0];
            }
        })
    }

    fn instrumented(
        &self,
        t: f64,
        x: &[f64],
        k: &[f64],
        dx: &mut [f64],
        effort: &mut [f64],
        flow: &mut [f64],
    ) {
        self.run(t, x, k, false, |vars| {
            for (d, s) in dx.iter_mut().zip(&self.system.states) {
                *d = vars[s.derivative.0];
            }
            for (b, bv) in self.system.bonds.iter().enumerate() {
                effort[b] = vars[bv.effort.0];
                flow[b] = vars[bv.flow.0];
            }
        })
    }

    fn outputs(&self, t: f64, x: &[f64], k: &[f64], y: &mut [f64]) {
        self.run(t, x, k, true, |vars| {
            for (o, &v) in y.iter_mut().zip(&self.system.outputs) {
                *o = vars[v.0];
            }
        })
    }

    fn jacobian(&self, t: f64, x: &[f64], k: &[f64], jac: &mut [f64]) {
        let n = self.system.states.len();
        // The seeded state lives in the Dual scratch buffer's tail, after the
        // variables and the linear block, so no allocation happens here either.
        T_JAC.with(|cell| {
            borrow_scratch(cell, n, |xd: &mut [Dual]| {
                for j in 0..n {
                    for (i, xi) in xd.iter_mut().enumerate() {
                        *xi = Dual::new(x[i], if i == j { 1.0 } else { 0.0 });
                    }
                    self.run(Dual::from(t), xd, k, false, |vars| {
                        for (i, s) in self.system.states.iter().enumerate() {
                            jac[i * n + j] = vars[s.derivative.0].d;
                        }
                    });
                }
            })
        })
    }

    fn jacobian_times(&self, t: f64, x: &[f64], k: &[f64], v: &[f64], jv: &mut [f64]) {
        let n = self.system.states.len();
        T_JAC.with(|cell| {
            borrow_scratch(cell, n, |xd: &mut [Dual]| {
                for (i, xi) in xd.iter_mut().enumerate() {
                    *xi = Dual::new(x[i], v[i]);
                }
                self.run(Dual::from(t), xd, k, false, |vars| {
                    for (out, s) in jv.iter_mut().zip(&self.system.states) {
                        *out = vars[s.derivative.0].d;
                    }
                });
            })
        })
    }

    fn jacobian_pattern(&self) -> Option<PatternRef<'_>> {
        self.pattern.as_ref().map(Pattern::as_ref)
    }

    fn stored_energy(&self, x: &[f64], k: &[f64], energy: &mut [f64]) {
        let env = Env {
            t: 0.0,
            x,
            k,
            n_params: self.n_params(),
            tables: &self.system.tables,
        };
        for (e, s) in energy.iter_mut().zip(&self.system.states) {
            *e = match &s.energy {
                Some(expr) => eval(&env, &[], expr),
                None => f64::NAN,
            };
        }
    }
}

thread_local! {
    /// The seeded state of [`Interpreter::jacobian`].
    static T_JAC: RefCell<Vec<Dual>> = const { RefCell::new(Vec::new()) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::equations::ir::{Origin, ParamId, StateId, VarId, VarKind};
    use crate::expr::{BinOp, Expr, Func};

    fn origin(what: &str) -> Origin {
        Origin {
            what: what.into(),
            span: None,
        }
    }
    fn leaf(l: Leaf) -> IrExpr {
        Expr::Leaf(l)
    }
    fn bin(op: BinOp, a: IrExpr, b: IrExpr) -> IrExpr {
        Expr::bin(op, a, b)
    }

    /// The mass-spring-damper of [`crate::equations::samples::msd`]: parameters m, k,
    /// c, F (default m * 9.81), constant 1/m, initial momentum m / 2.
    fn msd() -> System {
        crate::equations::samples::msd()
    }

    #[test]
    fn msd_matches_the_state_equations() {
        let model = Interpreter::new(msd());
        let k = model.prepare(&[None, Some(40.0), None, None]);
        assert_eq!(k, vec![2.0, 40.0, 0.3, 2.0 * 9.81, 0.5]);
        // A default that reads an overridden parameter follows it.
        let k3 = model.prepare(&[Some(3.0), None, None, None]);
        assert_eq!(k3[3], 3.0 * 9.81);
        let mut x0 = [9.0; 2];
        model.initial_state(&k, &mut x0);
        assert_eq!(x0, [0.5 * 2.0, 0.0]);

        let (m, ks, c, f) = (2.0, 40.0, 0.3, 2.0 * 9.81);
        let x = [0.7, -0.2];
        let mut dx = [0.0; 2];
        model.derivatives(0.0, &x, &k, &mut dx);
        let v = x[0] / m;
        assert!((dx[0] - (f - ks * x[1] - c * v)).abs() < 1e-12);
        assert!((dx[1] - v).abs() < 1e-15);

        let (mut e, mut fl) = ([0.0; 4], [0.0; 4]);
        model.instrumented(0.0, &x, &k, &mut dx, &mut e, &mut fl);
        // Power balance at the 1-junction: source power = sum of the rest.
        let p: Vec<f64> = e.iter().zip(&fl).map(|(a, b)| a * b).collect();
        assert!((p[0] - p[1] - p[2] - p[3]).abs() < 1e-12);

        let mut jac = [0.0; 4];
        model.jacobian(0.0, &x, &k, &mut jac);
        let expect = [-c / m, -ks, 1.0 / m, 0.0];
        for (a, b) in jac.iter().zip(expect) {
            assert!((a - b).abs() < 1e-14, "{jac:?} vs {expect:?}");
        }

        let mut y = [0.0];
        model.outputs(0.0, &x, &k, &mut y);
        assert_eq!(y, [-0.2]);
        let mut en = [0.0; 2];
        model.stored_energy(&x, &k, &mut en);
        assert!((en[0] - 0.49 / 4.0).abs() < 1e-15);
        assert!((en[1] - 0.5 * 40.0 * 0.04).abs() < 1e-15);
    }

    #[test]
    fn linear_blocks_are_solved_and_differentiated() {
        // u0, u1 solve [[x0, 1], [1, 2 + x1^2]] u = [1, x0]; derivative vars are u.
        let mut s = msd();
        s.vars.truncate(2);
        s.vars[0].kind = VarKind::Derivative(StateId(0));
        s.vars[1].kind = VarKind::Derivative(StateId(1));
        let x0 = leaf(Leaf::State(StateId(0)));
        let x1 = leaf(Leaf::State(StateId(1)));
        s.steps = vec![Step::Linear {
            unknowns: vec![VarId(0), VarId(1)],
            matrix: vec![
                vec![x0.clone(), Expr::Num(1.0)],
                vec![
                    Expr::Num(1.0),
                    bin(
                        BinOp::Add,
                        Expr::Num(2.0),
                        bin(BinOp::Pow, x1, Expr::Num(2.0)),
                    ),
                ],
            ],
            rhs: vec![Expr::Num(1.0), x0],
            origin: origin("loop"),
        }];
        s.output_steps.clear();
        s.outputs.clear();
        s.info.outputs.clear();
        s.bonds.clear();
        s.states[0].derivative = VarId(0);
        s.states[1].derivative = VarId(1);
        let model = Interpreter::new(s);
        let k = model.prepare(&[]);
        let f = |x: [f64; 2]| {
            let (a, b, c, d) = (x[0], 1.0, 1.0, 2.0 + x[1] * x[1]);
            let det = a * d - b * c;
            [(d * 1.0 - b * x[0]) / det, (a * x[0] - c * 1.0) / det]
        };
        // A point where partial pivoting must swap rows (|x0| < 1).
        let x = [0.3, 0.8];
        let mut dx = [0.0; 2];
        model.derivatives(0.0, &x, &k, &mut dx);
        let expect = f(x);
        for i in 0..2 {
            assert!((dx[i] - expect[i]).abs() < 1e-14, "{dx:?} vs {expect:?}");
        }
        let mut jac = [0.0; 4];
        model.jacobian(0.0, &x, &k, &mut jac);
        for j in 0..2 {
            let h = 1e-6;
            let (mut xp, mut xm) = (x, x);
            xp[j] += h;
            xm[j] -= h;
            let (fp, fm) = (f(xp), f(xm));
            for i in 0..2 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!((jac[i * 2 + j] - fd).abs() < 1e-7, "{jac:?}");
            }
        }
    }

    #[test]
    fn folding_keeps_values_and_leaves() {
        let p = leaf(Leaf::Param(ParamId(0)));
        let e = bin(
            BinOp::Add,
            bin(
                BinOp::Mul,
                bin(BinOp::Add, Expr::Num(1.0), Expr::Num(2.0)),
                p.clone(),
            ),
            bin(
                BinOp::Mul,
                Expr::Call(Func::Sqrt, vec![Expr::Num(4.0)]),
                Expr::Num(0.5),
            ),
        );
        assert_eq!(
            fold(&e),
            bin(
                BinOp::Add,
                bin(BinOp::Mul, Expr::Num(3.0), p.clone()),
                Expr::Num(1.0)
            )
        );
        assert_eq!(fold(&bin(BinOp::Mul, p.clone(), Expr::Num(1.0))), p);
        assert_eq!(
            fold(&bin(BinOp::Mul, p.clone(), Expr::Num(0.0))),
            bin(BinOp::Mul, p.clone(), Expr::Num(0.0))
        );
        // `x - 0` is the identity, `x + 0` is not (it turns -0 into +0).
        assert_eq!(fold(&bin(BinOp::Sub, p.clone(), Expr::Num(0.0))), p);
        let plus_zero = bin(BinOp::Add, p.clone(), Expr::Num(0.0));
        assert_eq!(fold(&plus_zero), plus_zero);
        let root = fold(&Expr::<Leaf>::Call(Func::BeamRoot, vec![Expr::Num(1.0)]));
        assert!(matches!(root, Expr::Num(v) if (v - 4.730040744862704).abs() < 1e-12));
        assert!(matches!(
            fold(&Expr::<Leaf>::Call(Func::BeamRoot, vec![Expr::Num(0.0)])),
            Expr::Num(v) if v.is_nan()
        ));
    }
}
