//! The adapter between a [`Model`] and diffsol's equation traits.
//!
//! The right-hand side is [`Model::derivatives`]. Its Jacobian is exact, never from
//! finite differences, in one of two linear-algebra backends ([`Backend`]):
//! - [`DenseBackend`] (nalgebra, dense LU): [`Model::jacobian`] written into the dense
//!   matrix, or, for a model above [`COMPRESSED_ABOVE`] states with a sparsity
//!   pattern, the compressed Jacobian (one forward pass per group of structurally
//!   orthogonal columns, `crate::sparsity`) scattered into it;
//! - [`SparseBackend`] (faer, sparse LU): the compressed Jacobian written into a
//!   sparse matrix of the model's pattern (diffsol's `FaerSparseMat`, `FaerSparseLU`).
//!
//! For the explicit method the output function is the power on every bond,
//! `[|e_b f_b|..., e_b f_b...]` from [`Model::instrumented`]; diffsol integrates it
//! alongside the state under its own error control, which gives the activity and the
//! signed work (its stages evaluate the right-hand side instrumented, so the power
//! costs no further model evaluation). The implicit methods have no output function:
//! `solve` integrates the power over each accepted step itself (see `solve::Quadrature`).
//! The integrated outputs do not feed back into the state equations, so the state
//! Jacobian is unchanged.

use std::cell::{Cell, RefCell};

use diffsol::matrix::sparsity::MatrixSparsity;
use diffsol::{
    ConstantOp, Context, FaerContext, FaerSparseMat, FaerVec, Matrix, NalgebraContext, NalgebraMat,
    NalgebraVec, NonLinearOp, NonLinearOpJacobian, OdeEquations, OdeEquationsRef, Op, UnitCallable,
    Vector, VectorCommon,
};

use crate::model::Model;
use crate::sparsity::CompressedJacobian;

type Unused<'b, B> = diffsol::op::ParameterisedOp<'b, UnitCallable<<B as Backend>::M>>;

/// Above this many states, a model with a sparsity pattern gets its Jacobian from
/// the compressed evaluation even in the dense backend; at or below it, from
/// [`Model::jacobian`], so small models integrate exactly as before.
pub const COMPRESSED_ABOVE: usize = 64;

/// The vector, matrix and context types of one of diffsol's linear-algebra backends,
/// with how the model's Jacobian is written into its matrix.
pub(crate) trait Backend: Sized + 'static {
    type C: Context + Default;
    type V: Vector<T = f64, C = Self::C>;
    type M: Matrix<T = f64, V = Self::V, C = Self::C>;
    fn slice(v: &Self::V) -> &[f64];
    fn slice_mut(v: &mut Self::V) -> &mut [f64];
    /// The Jacobian at `(t, x)` into `y` (counted by the caller).
    fn write_jacobian(e: &ModelEqn<'_, Self>, x: &[f64], t: f64, y: &mut Self::M);
    fn sparsity(e: &ModelEqn<'_, Self>) -> Option<<Self::M as Matrix>::Sparsity>;
}

/// nalgebra: dense matrices, dense LU.
pub(crate) struct DenseBackend;
/// faer: sparse matrices of the model's pattern, sparse LU.
pub(crate) struct SparseBackend;

impl Backend for DenseBackend {
    type C = NalgebraContext;
    type V = NalgebraVec<f64>;
    type M = NalgebraMat<f64>;
    fn slice(v: &Self::V) -> &[f64] {
        v.inner().as_slice()
    }
    fn slice_mut(v: &mut Self::V) -> &mut [f64] {
        v.inner_mut().as_mut_slice()
    }
    fn write_jacobian(e: &ModelEqn<'_, Self>, x: &[f64], t: f64, y: &mut Self::M) {
        let n = e.n;
        let mut s = e.scratch.borrow_mut();
        let m = y.inner_mut();
        if let Some(c) = &mut s.compressed {
            c.evaluate(e.model, t, x, e.k);
            m.fill(0.0);
            let p = c.pattern.as_ref();
            for i in 0..n {
                for idx in p.row_starts[i]..p.row_starts[i + 1] {
                    m[(i, p.columns[idx])] = c.values[idx];
                }
            }
            return;
        }
        e.model.jacobian(t, x, e.k, &mut s.jac);
        // diffsol's dense matrix is column-major; the model's Jacobian is row-major.
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] = s.jac[i * n + j];
            }
        }
    }
    fn sparsity(_: &ModelEqn<'_, Self>) -> Option<<Self::M as Matrix>::Sparsity> {
        None
    }
}

impl Backend for SparseBackend {
    type C = FaerContext;
    type V = FaerVec<f64>;
    type M = FaerSparseMat<f64>;
    fn slice(v: &Self::V) -> &[f64] {
        v.inner()
            .col(0)
            .try_as_col_major()
            .expect("a diffsol vector is one contiguous column")
            .as_slice()
    }
    fn slice_mut(v: &mut Self::V) -> &mut [f64] {
        v.inner_mut()
            .col_mut(0)
            .try_as_col_major_mut()
            .expect("a diffsol vector is one contiguous column")
            .as_slice_mut()
    }
    fn write_jacobian(e: &ModelEqn<'_, Self>, x: &[f64], t: f64, y: &mut Self::M) {
        let mut s = e.scratch.borrow_mut();
        let Scratch {
            compressed,
            csc_position,
            ..
        } = &mut *s;
        let c = compressed
            .as_mut()
            .expect("the sparse backend is chosen only for models with a pattern");
        c.evaluate(e.model, t, x, e.k);
        let m = &mut y.inner_mut()[0];
        // Where each of the pattern's entries (row-major) sits in the matrix's
        // column-major storage; found once, for the matrix diffsol made from the
        // pattern this adapter gave it.
        if csc_position.len() != c.values.len() {
            let sym = m.symbolic();
            let (col_ptr, row_idx) = (sym.col_ptr(), sym.row_idx());
            let p = c.pattern.as_ref();
            *csc_position = (0..p.n())
                .flat_map(|i| p.row(i).iter().map(move |&j| (i, j)))
                .map(|(i, j)| {
                    (col_ptr[j]..col_ptr[j + 1])
                        .find(|&pos| row_idx[pos] == i)
                        .expect("the matrix holds the model's pattern")
                })
                .collect();
        }
        let values = m.val_mut();
        values.fill(0.0);
        for (&pos, &v) in csc_position.iter().zip(&c.values) {
            values[pos] = v;
        }
    }
    fn sparsity(e: &ModelEqn<'_, Self>) -> Option<<Self::M as Matrix>::Sparsity> {
        let s = e.scratch.borrow();
        let p = s.compressed.as_ref()?.pattern.as_ref();
        let indices = (0..p.n())
            .flat_map(|i| p.row(i).iter().map(move |&j| (i, j)))
            .collect();
        MatrixSparsity::<Self::M>::try_from_indices(e.n, e.n, indices).ok()
    }
}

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
    /// The dense Jacobian (row-major), for [`Model::jacobian`]; empty when the
    /// compressed Jacobian serves instead.
    jac: Vec<f64>,
    compressed: Option<CompressedJacobian>,
    /// [`SparseBackend`]: each pattern entry's position in the sparse matrix.
    csc_position: Vec<usize>,
    /// The point `effort` and `flow` were last evaluated at, if still valid.
    power_at: Option<(f64, Vec<f64>)>,
}

/// A model with its parameter vector, as diffsol equations.
pub(crate) struct ModelEqn<'m, B: Backend> {
    model: &'m dyn Model,
    k: &'m [f64],
    n: usize,
    nb: usize,
    x0: Vec<f64>,
    ctx: B::C,
    scratch: RefCell<Scratch>,
    pub(crate) counters: Cell<Counters>,
    pub(crate) nonfinite: Cell<Option<NonFinite>>,
    /// The bond power is diffsol's output, and the right-hand side is evaluated with
    /// [`Model::instrumented`] to keep it: explicit Runge-Kutta asks for the output at
    /// every stage right after the right-hand side at the same point, so one model
    /// evaluation serves both. False: no output (the caller integrates the power).
    rhs_instrumented: bool,
}

impl<'m, B: Backend> ModelEqn<'m, B> {
    /// `compressed`: the model's compressed Jacobian, to be used instead of the dense
    /// one (required by [`SparseBackend`]).
    pub(crate) fn new(
        model: &'m dyn Model,
        k: &'m [f64],
        x0: Vec<f64>,
        rhs_instrumented: bool,
        compressed: Option<CompressedJacobian>,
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
            ctx: B::C::default(),
            scratch: RefCell::new(Scratch {
                dx: vec![0.0; n],
                effort: vec![0.0; nb],
                flow: vec![0.0; nb],
                jac: if compressed.is_some() {
                    Vec::new()
                } else {
                    vec![0.0; n * n]
                },
                compressed,
                csc_position: Vec::new(),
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
        // On every evaluation: `first_nonfinite` decides the common case without a
        // branch per number.
        if let Some((state, in_state, value)) = super::first_nonfinite(x, dx) {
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

macro_rules! op_common {
    ($ty:ty, $nstates:expr, $nout:expr) => {
        impl<B: Backend> Op for $ty {
            type T = f64;
            type V = B::V;
            type M = B::M;
            type C = B::C;
            fn context(&self) -> &B::C {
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
pub(crate) struct Rhs<'b, 'm, B: Backend>(&'b ModelEqn<'m, B>);
/// The initial state.
pub(crate) struct Init<'b, 'm, B: Backend>(&'b ModelEqn<'m, B>);
/// Bond power: `|e f|` then `e f` for every bond.
pub(crate) struct Power<'b, 'm, B: Backend>(&'b ModelEqn<'m, B>);

op_common!(Rhs<'_, '_, B>, |e: &ModelEqn<B>| e.n, |e: &ModelEqn<B>| e.n);
op_common!(Init<'_, '_, B>, |e: &ModelEqn<B>| e.n, |e: &ModelEqn<B>| e
    .n);
op_common!(Power<'_, '_, B>, |e: &ModelEqn<B>| e.n, |e: &ModelEqn<
    B,
>| 2 * e.nb);

impl<B: Backend> NonLinearOp for Rhs<'_, '_, B> {
    fn call_inplace(&self, x: &B::V, t: f64, y: &mut B::V) {
        let e = self.0;
        e.count(|c| c.rhs += 1);
        let x = B::slice(x);
        let y = B::slice_mut(y);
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

impl<B: Backend> NonLinearOpJacobian for Rhs<'_, '_, B> {
    fn jac_mul_inplace(&self, x: &B::V, t: f64, v: &B::V, y: &mut B::V) {
        let e = self.0;
        e.count(|c| c.jacobian += 1);
        let n = e.n;
        let mut s = e.scratch.borrow_mut();
        let (x, v, y) = (B::slice(x), B::slice(v), B::slice_mut(y));
        if s.compressed.is_some() {
            // One forward pass seeded with v.
            e.model.jacobian_times(t, x, e.k, v, y);
            return;
        }
        e.model.jacobian(t, x, e.k, &mut s.jac);
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = s.jac[i * n..(i + 1) * n]
                .iter()
                .zip(v)
                .map(|(a, b)| a * b)
                .sum();
        }
    }

    fn jacobian_inplace(&self, x: &B::V, t: f64, y: &mut B::M) {
        let e = self.0;
        e.count(|c| c.jacobian += 1);
        B::write_jacobian(e, B::slice(x), t, y);
    }

    fn jacobian_sparsity(&self) -> Option<<B::M as Matrix>::Sparsity> {
        B::sparsity(self.0)
    }
}

impl<B: Backend> ConstantOp for Init<'_, '_, B> {
    fn call_inplace(&self, _t: f64, y: &mut B::V) {
        B::slice_mut(y).copy_from_slice(&self.0.x0);
    }
}

impl<B: Backend> NonLinearOp for Power<'_, '_, B> {
    fn call_inplace(&self, x: &B::V, t: f64, y: &mut B::V) {
        let e = self.0;
        let x = B::slice(x);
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
        let y = B::slice_mut(y);
        let (abs, signed) = y.split_at_mut(e.nb);
        for b in 0..e.nb {
            let p = effort[b] * flow[b];
            abs[b] = p.abs();
            signed[b] = p;
        }
    }
}

impl<B: Backend> Op for ModelEqn<'_, B> {
    type T = f64;
    type V = B::V;
    type M = B::M;
    type C = B::C;
    fn context(&self) -> &B::C {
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

impl<'b, 'm, B: Backend> OdeEquationsRef<'b> for ModelEqn<'m, B> {
    type Mass = Unused<'b, B>;
    type Rhs = Rhs<'b, 'm, B>;
    type Root = Unused<'b, B>;
    type Init = Init<'b, 'm, B>;
    type Out = Power<'b, 'm, B>;
    type Reset = Unused<'b, B>;
}

impl<'m, B: Backend> OdeEquations for ModelEqn<'m, B> {
    fn rhs(&self) -> Rhs<'_, 'm, B> {
        Rhs(self)
    }
    fn mass(&self) -> Option<Unused<'_, B>> {
        None
    }
    fn root(&self) -> Option<Unused<'_, B>> {
        None
    }
    fn out(&self) -> Option<Power<'_, 'm, B>> {
        // Without bonds there is nothing to integrate (and diffsol wants no empty
        // output); `rhs_instrumented` is false when there are none.
        self.rhs_instrumented.then_some(Power(self))
    }
    fn reset(&self) -> Option<Unused<'_, B>> {
        None
    }
    fn init(&self) -> Init<'_, 'm, B> {
        Init(self)
    }
    fn set_params(&mut self, _p: &B::V) {}
    fn get_params(&self, _p: &mut B::V) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{ModelInfo, StateInfo, StateKind};
    use crate::sparsity::{Pattern, PatternRef};

    /// `dx_i = a_i x_{i-1} - b_i x_i^2 + c_i x_{i+1}`: a nonlinear tridiagonal model
    /// with its dense Jacobian written by hand.
    struct Tridiagonal {
        info: ModelInfo,
        pattern: Pattern,
    }

    const N: usize = 7;

    fn coefficients(i: usize) -> (f64, f64, f64) {
        let i = i as f64;
        (1.0 + 0.1 * i, 0.5 + 0.03 * i, -2.0 + 0.07 * i)
    }

    impl Tridiagonal {
        fn new() -> Self {
            let info = ModelInfo {
                name: "tridiagonal".into(),
                states: (0..N)
                    .map(|i| StateInfo {
                        name: format!("x{i}"),
                        kind: StateKind::Integral,
                        element: None,
                    })
                    .collect(),
                ..ModelInfo::default()
            };
            let rows: Vec<Vec<usize>> = (0..N)
                .map(|i| (i.saturating_sub(1)..(i + 2).min(N)).collect())
                .collect();
            Tridiagonal {
                info,
                pattern: Pattern::from_rows(&rows),
            }
        }
    }

    impl Model for Tridiagonal {
        fn info(&self) -> &ModelInfo {
            &self.info
        }
        fn prepare(&self, _: &[Option<f64>]) -> Vec<f64> {
            vec![]
        }
        fn initial_state(&self, _: &[f64], x0: &mut [f64]) {
            x0.fill(1.0);
        }
        fn derivatives(&self, _: f64, x: &[f64], _: &[f64], dx: &mut [f64]) {
            for i in 0..N {
                let (a, b, c) = coefficients(i);
                let left = if i > 0 { a * x[i - 1] } else { 0.0 };
                let right = if i + 1 < N { c * x[i + 1] } else { 0.0 };
                dx[i] = left - b * x[i] * x[i] + right;
            }
        }
        fn instrumented(
            &self,
            t: f64,
            x: &[f64],
            k: &[f64],
            dx: &mut [f64],
            _: &mut [f64],
            _: &mut [f64],
        ) {
            self.derivatives(t, x, k, dx);
        }
        fn outputs(&self, _: f64, _: &[f64], _: &[f64], _: &mut [f64]) {}
        fn jacobian(&self, _: f64, x: &[f64], _: &[f64], jac: &mut [f64]) {
            jac.fill(0.0);
            for i in 0..N {
                let (a, b, c) = coefficients(i);
                if i > 0 {
                    jac[i * N + i - 1] = a;
                }
                jac[i * N + i] = -2.0 * b * x[i];
                if i + 1 < N {
                    jac[i * N + i + 1] = c;
                }
            }
        }
        fn jacobian_pattern(&self) -> Option<PatternRef<'_>> {
            Some(self.pattern.as_ref())
        }
        fn stored_energy(&self, _: &[f64], _: &[f64], e: &mut [f64]) {
            e.fill(f64::NAN);
        }
    }

    fn point() -> Vec<f64> {
        (0..N).map(|i| 0.3 + 0.2 * i as f64).collect()
    }

    fn dense_reference(model: &Tridiagonal, x: &[f64]) -> Vec<f64> {
        let mut jac = vec![0.0; N * N];
        model.jacobian(0.0, x, &[], &mut jac);
        jac
    }

    #[test]
    fn the_sparse_backend_writes_the_dense_jacobian() {
        let model = Tridiagonal::new();
        let x = point();
        let compressed = CompressedJacobian::for_model(&model);
        assert_eq!(compressed.as_ref().map(|c| c.groups.count), Some(3));
        let eqn = ModelEqn::<SparseBackend>::new(&model, &[], vec![1.0; N], false, compressed);
        let rhs = eqn.rhs();
        let sparsity = rhs.jacobian_sparsity().expect("a sparse pattern");
        let mut m = FaerSparseMat::<f64>::new_from_sparsity(N, N, Some(sparsity), eqn.ctx);
        let mut xv = FaerVec::<f64>::zeros(N, eqn.ctx);
        SparseBackend::slice_mut(&mut xv).copy_from_slice(&x);
        // Twice: the second call reuses the positions found by the first.
        for _ in 0..2 {
            rhs.jacobian_inplace(&xv, 0.0, &mut m);
            let mut written = vec![0.0; N * N];
            let (indices, values) = m.triplet_iter();
            for ((i, j), v) in indices.zip(values) {
                written[i * N + j] = v;
            }
            assert_eq!(written, dense_reference(&model, &x));
        }
    }

    #[test]
    fn the_dense_backend_scatters_the_compressed_jacobian() {
        let model = Tridiagonal::new();
        let x = point();
        let compressed = CompressedJacobian::for_model(&model);
        let eqn = ModelEqn::<DenseBackend>::new(&model, &[], vec![1.0; N], false, compressed);
        let mut m = NalgebraMat::<f64>::zeros(N, N, eqn.ctx);
        // Garbage first: every entry must be written.
        m.inner_mut().fill(f64::NAN);
        let mut xv = NalgebraVec::<f64>::zeros(N, eqn.ctx);
        DenseBackend::slice_mut(&mut xv).copy_from_slice(&x);
        eqn.rhs().jacobian_inplace(&xv, 0.0, &mut m);
        let reference = dense_reference(&model, &x);
        for i in 0..N {
            for j in 0..N {
                assert_eq!(m.inner_mut()[(i, j)], reference[i * N + j], "({i}, {j})");
            }
        }
    }
}
