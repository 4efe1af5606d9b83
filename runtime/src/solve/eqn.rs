//! The adapter between a [`Model`] and diffsol's equation traits.
//!
//! The right-hand side is [`Model::derivatives`], its Jacobian is [`Model::jacobian`]
//! written straight into diffsol's dense matrix (no finite differences, no colouring).
//! For the explicit method the output function is the power on every bond,
//! `[|e_b f_b|..., e_b f_b...]` from [`Model::instrumented`]; diffsol integrates it
//! alongside the state under its own error control, which gives the activity and the
//! signed work (its stages evaluate the right-hand side instrumented, so the power
//! costs no further model evaluation). The implicit methods have no output function:
//! `solve` integrates the power over each accepted step itself (see `solve::Quadrature`).
//! The integrated outputs do not feed back into the state equations, so the state
//! Jacobian is unchanged.

use std::cell::{Cell, RefCell};

use diffsol::{
    ConstantOp, Matrix, NalgebraContext, NalgebraMat, NalgebraVec, NonLinearOp,
    NonLinearOpJacobian, OdeEquations, OdeEquationsRef, Op, UnitCallable, Vector, VectorCommon,
};

use crate::model::Model;

pub(crate) type V = NalgebraVec<f64>;
pub(crate) type M = NalgebraMat<f64>;
type Unused<'b> = diffsol::op::ParameterisedOp<'b, UnitCallable<M>>;

/// The first non-finite number seen while evaluating the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct NonFinite {
    pub t: f64,
    pub state: usize,
    /// True when the state itself was not finite, false when its derivative was.
    pub in_state: bool,
    pub value: f64,
}

#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Counters {
    /// Right-hand side evaluations.
    pub rhs: usize,
    /// Extra [`Model::instrumented`] evaluations for the bond power (not served by the
    /// right-hand side's).
    pub instrumented: usize,
    pub jacobian: usize,
}

struct Scratch {
    dx: Vec<f64>,
    effort: Vec<f64>,
    flow: Vec<f64>,
    jac: Vec<f64>,
    /// The point `effort` and `flow` were last evaluated at, if still valid.
    power_at: Option<(f64, Vec<f64>)>,
}

/// A model with its parameter vector, as diffsol equations.
pub(crate) struct ModelEqn<'m> {
    model: &'m dyn Model,
    k: &'m [f64],
    n: usize,
    nb: usize,
    x0: Vec<f64>,
    ctx: NalgebraContext,
    scratch: RefCell<Scratch>,
    pub(crate) counters: Cell<Counters>,
    pub(crate) nonfinite: Cell<Option<NonFinite>>,
    /// The bond power is diffsol's output, and the right-hand side is evaluated with
    /// [`Model::instrumented`] to keep it: explicit Runge-Kutta asks for the output at
    /// every stage right after the right-hand side at the same point, so one model
    /// evaluation serves both. False: no output (the caller integrates the power).
    rhs_instrumented: bool,
}

impl<'m> ModelEqn<'m> {
    pub(crate) fn new(
        model: &'m dyn Model,
        k: &'m [f64],
        x0: Vec<f64>,
        rhs_instrumented: bool,
    ) -> Self {
        let info = model.info();
        let n = info.states.len();
        let nb = info.bonds.len();
        ModelEqn {
            model,
            k,
            n,
            nb,
            x0,
            ctx: NalgebraContext::default(),
            scratch: RefCell::new(Scratch {
                dx: vec![0.0; n],
                effort: vec![0.0; nb],
                flow: vec![0.0; nb],
                jac: vec![0.0; n * n],
                power_at: None,
            }),
            counters: Cell::new(Counters::default()),
            nonfinite: Cell::new(None),
            rhs_instrumented: rhs_instrumented && nb > 0,
        }
    }

    /// Whether diffsol integrates the bond power itself (its output function); otherwise
    /// the caller does.
    pub(crate) fn solver_integrates_power(&self) -> bool {
        self.rhs_instrumented
    }

    fn count(&self, f: impl FnOnce(&mut Counters)) {
        let mut c = self.counters.get();
        f(&mut c);
        self.counters.set(c);
    }

    fn note_nonfinite(&self, t: f64, x: &[f64], dx: &[f64]) {
        if self.nonfinite.get().is_some() {
            return;
        }
        let found = x
            .iter()
            .position(|v| !v.is_finite())
            .map(|i| (i, true, x[i]))
            .or_else(|| {
                dx.iter()
                    .position(|v| !v.is_finite())
                    .map(|i| (i, false, dx[i]))
            });
        if let Some((state, in_state, value)) = found {
            self.nonfinite.set(Some(NonFinite {
                t,
                state,
                in_state,
                value,
            }));
        }
    }
}

/// Records the point the bond power buffers were evaluated at, reusing the buffer.
fn remember(at: &mut Option<(f64, Vec<f64>)>, t: f64, x: &[f64]) {
    match at {
        Some((ta, xa)) => {
            *ta = t;
            xa.copy_from_slice(x);
        }
        None => *at = Some((t, x.to_vec())),
    }
}

fn slice(v: &V) -> &[f64] {
    v.inner().as_slice()
}

fn slice_mut(v: &mut V) -> &mut [f64] {
    v.inner_mut().as_mut_slice()
}

macro_rules! op_common {
    ($ty:ty, $nstates:expr, $nout:expr) => {
        impl Op for $ty {
            type T = f64;
            type V = V;
            type M = M;
            type C = NalgebraContext;
            fn context(&self) -> &NalgebraContext {
                &self.0.ctx
            }
            fn nstates(&self) -> usize {
                #[allow(clippy::redundant_closure_call)]
                ($nstates)(self.0)
            }
            fn nout(&self) -> usize {
                #[allow(clippy::redundant_closure_call)]
                ($nout)(self.0)
            }
            fn nparams(&self) -> usize {
                0
            }
        }
    };
}

/// `dx/dt = f(t, x)` and its exact Jacobian.
pub(crate) struct Rhs<'b, 'm>(&'b ModelEqn<'m>);
/// The initial state.
pub(crate) struct Init<'b, 'm>(&'b ModelEqn<'m>);
/// Bond power: `|e f|` then `e f` for every bond.
pub(crate) struct Power<'b, 'm>(&'b ModelEqn<'m>);

op_common!(Rhs<'_, '_>, |e: &ModelEqn| e.n, |e: &ModelEqn| e.n);
op_common!(Init<'_, '_>, |e: &ModelEqn| e.n, |e: &ModelEqn| e.n);
op_common!(Power<'_, '_>, |e: &ModelEqn| e.n, |e: &ModelEqn| 2 * e.nb);

impl NonLinearOp for Rhs<'_, '_> {
    fn call_inplace(&self, x: &V, t: f64, y: &mut V) {
        let e = self.0;
        e.count(|c| c.rhs += 1);
        let x = slice(x);
        let y = slice_mut(y);
        if e.rhs_instrumented {
            let mut s = e.scratch.borrow_mut();
            let Scratch {
                effort,
                flow,
                power_at,
                ..
            } = &mut *s;
            e.model.instrumented(t, x, e.k, y, effort, flow);
            remember(power_at, t, x);
        } else {
            e.model.derivatives(t, x, e.k, y);
        }
        e.note_nonfinite(t, x, y);
    }
}

impl NonLinearOpJacobian for Rhs<'_, '_> {
    fn jac_mul_inplace(&self, x: &V, t: f64, v: &V, y: &mut V) {
        let e = self.0;
        e.count(|c| c.jacobian += 1);
        let n = e.n;
        let mut s = e.scratch.borrow_mut();
        e.model.jacobian(t, slice(x), e.k, &mut s.jac);
        let v = slice(v);
        for (i, yi) in slice_mut(y).iter_mut().enumerate() {
            *yi = s.jac[i * n..(i + 1) * n]
                .iter()
                .zip(v)
                .map(|(a, b)| a * b)
                .sum();
        }
    }

    fn jacobian_inplace(&self, x: &V, t: f64, y: &mut M) {
        let e = self.0;
        e.count(|c| c.jacobian += 1);
        let n = e.n;
        let mut s = e.scratch.borrow_mut();
        e.model.jacobian(t, slice(x), e.k, &mut s.jac);
        // diffsol's dense matrix is column-major; the model's Jacobian is row-major.
        let m = y.inner_mut();
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] = s.jac[i * n + j];
            }
        }
    }

    fn jacobian_sparsity(&self) -> Option<<M as Matrix>::Sparsity> {
        None
    }
}

impl ConstantOp for Init<'_, '_> {
    fn call_inplace(&self, _t: f64, y: &mut V) {
        slice_mut(y).copy_from_slice(&self.0.x0);
    }
}

impl NonLinearOp for Power<'_, '_> {
    fn call_inplace(&self, x: &V, t: f64, y: &mut V) {
        let e = self.0;
        let x = slice(x);
        let mut s = e.scratch.borrow_mut();
        let Scratch {
            dx,
            effort,
            flow,
            power_at,
            ..
        } = &mut *s;
        let cached = matches!(power_at, Some((tp, xp)) if *tp == t && xp.as_slice() == x);
        if !cached {
            e.count(|c| c.instrumented += 1);
            e.model.instrumented(t, x, e.k, dx, effort, flow);
            // `effort` and `flow` now belong to this point.
            remember(power_at, t, x);
        }
        let y = slice_mut(y);
        let (abs, signed) = y.split_at_mut(e.nb);
        for b in 0..e.nb {
            let p = effort[b] * flow[b];
            abs[b] = p.abs();
            signed[b] = p;
        }
    }
}

impl Op for ModelEqn<'_> {
    type T = f64;
    type V = V;
    type M = M;
    type C = NalgebraContext;
    fn context(&self) -> &NalgebraContext {
        &self.ctx
    }
    fn nstates(&self) -> usize {
        self.n
    }
    fn nout(&self) -> usize {
        if self.rhs_instrumented {
            2 * self.nb
        } else {
            0
        }
    }
    fn nparams(&self) -> usize {
        0
    }
}

impl<'b, 'm> OdeEquationsRef<'b> for ModelEqn<'m> {
    type Mass = Unused<'b>;
    type Rhs = Rhs<'b, 'm>;
    type Root = Unused<'b>;
    type Init = Init<'b, 'm>;
    type Out = Power<'b, 'm>;
    type Reset = Unused<'b>;
}

impl<'m> OdeEquations for ModelEqn<'m> {
    fn rhs(&self) -> Rhs<'_, 'm> {
        Rhs(self)
    }
    fn mass(&self) -> Option<Unused<'_>> {
        None
    }
    fn root(&self) -> Option<Unused<'_>> {
        None
    }
    fn out(&self) -> Option<Power<'_, 'm>> {
        // Without bonds there is nothing to integrate (and diffsol wants no empty
        // output); `rhs_instrumented` is false when there are none.
        self.rhs_instrumented.then_some(Power(self))
    }
    fn reset(&self) -> Option<Unused<'_>> {
        None
    }
    fn init(&self) -> Init<'_, 'm> {
        Init(self)
    }
    fn set_params(&mut self, _p: &V) {}
    fn get_params(&self, _p: &mut V) {}
}

/// The values of a diffsol vector.
pub(crate) fn values(v: &V) -> &[f64] {
    slice(v)
}
