//! Linearisation of a [`Model`] about an operating point: how does it vibrate?
//!
//! [`linearize`] finds the operating point ([`OperatingPoint`]: the static equilibrium,
//! or the state a run reaches at a given time), takes the model's exact Jacobian
//! there ([`Model::jacobian`], forward-mode dual numbers in generated and interpreted
//! models), and computes its eigenvalues and modes ([`modes`]).
//!
//! Guarantees:
//! - `A` is the model's own derivative, never a finite difference. The output matrix
//!   `C` ([`output_matrix`]) is a central difference (the model trait has no output
//!   derivative); its relative error is about `1e-8` for smooth outputs.
//! - Eigenvalues: nalgebra's real Schur decomposition of `A` after a diagonal
//!   balancing (exact powers of two, so no rounding), which makes the mixed units of
//!   momenta and displacements harmless. A Schur iteration that does not converge is an
//!   error, never a hang or a panic.
//! - One [`Mode`] per real eigenvalue and per complex-conjugate pair (listed once, with
//!   `im > 0`), sorted by natural frequency `|lambda|`; damping ratio `-re / |lambda|`.
//! - Eigenvalues with `|lambda| <= ZERO_TOL * ||A_balanced||` are zero modes: a
//!   *rigid-body* mode when a momentum dominates it (a motion nothing restores), else a
//!   *zero* mode (a coordinate nothing depends on, e.g. a travelled distance).
//! - Dominant states come from participation factors `p_i = v_i w_i / (w^T v)` (right
//!   eigenvector `v` and left eigenvector `w`, each found by complex inverse iteration,
//!   as nalgebra has no general eigenvectors). They do not depend on the units of the
//!   states. Where `w^T v` vanishes (a defective eigenvalue: a Jordan block, as of a
//!   free mass and its position) the normalised magnitudes `|v_i|` are used instead.
//! - A singular `A` is not an error: its null space is the zero modes, labelled. A
//!   non-finite entry of `A` is an error naming the row and column states.

use nalgebra::{Complex, DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::model::{Model, ModelInfo, StateKind};
use crate::solve::{initial_state, simulate, Initial, Output, SolveError, SolveOptions};

/// Eigenvalues this small against the (balanced) matrix's norm are zero modes.
pub const ZERO_TOL: f64 = 1e-7;

/// States whose participation is at least this fraction of the largest dominate a mode.
pub const DOMINANT_FRACTION: f64 = 0.3;

/// Eigenvalues closer than this (relative to the balanced matrix's norm) are one
/// repeated eigenvalue, whose modes get orthogonal eigenvectors.
const CLUSTER_TOL: f64 = 1e-8;

/// Where to linearise.
#[derive(Clone, Debug, PartialEq)]
pub enum OperatingPoint {
    /// The static equilibrium ([`crate::equilibrium`]) from the model's initial state,
    /// at `t = 0`.
    Equilibrium,
    /// The state a run from the model's initial condition reaches at this time.
    AtTime(f64),
    /// This time and state.
    Given(f64, Vec<f64>),
}

/// Why a model could not be linearised.
#[derive(Clone, Debug, PartialEq)]
pub enum LinearizeError {
    /// Bad options (a negative time...): a usage error.
    InvalidOptions(String),
    /// The operating point cannot be reached: no equilibrium, or the run failed.
    OperatingPoint(String),
    /// The Jacobian or the eigen-decomposition is not usable.
    Numerical(String),
}

impl std::fmt::Display for LinearizeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinearizeError::InvalidOptions(m)
            | LinearizeError::OperatingPoint(m)
            | LinearizeError::Numerical(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for LinearizeError {}

/// `re + i im`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Eigenvalue {
    pub re: f64,
    pub im: f64,
}

/// What kind of mode an eigenvalue is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeKind {
    /// A complex pair: a vibration.
    Oscillatory,
    /// A real non-zero eigenvalue: a decay (or growth, if positive).
    Real,
    /// A zero eigenvalue dominated by a momentum: free motion.
    RigidBody,
    /// Another zero eigenvalue (a coordinate nothing depends on).
    Zero,
}

impl ModeKind {
    pub fn name(self) -> &'static str {
        match self {
            ModeKind::Oscillatory => "oscillatory",
            ModeKind::Real => "real",
            ModeKind::RigidBody => "rigid-body",
            ModeKind::Zero => "zero",
        }
    }
}

/// A state's share in a mode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Participation {
    pub state: String,
    /// `|p_i|`, normalised so that the factors of a mode sum to 1.
    pub factor: f64,
    /// The state's unit (`m`, `N·s`) where the model's dimension check fixes it: what
    /// the mode moves (the factor itself is dimensionless).
    #[serde(default)]
    pub unit: Option<String>,
}

/// One eigenvalue (or conjugate pair) of the linearised model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    pub eigenvalue: Eigenvalue,
    pub kind: ModeKind,
    /// `|lambda|`.
    pub natural_frequency_rad_s: f64,
    /// `|lambda| / 2 pi`.
    pub frequency_hz: f64,
    /// `-re / |lambda|` (`NaN` for a zero mode).
    pub damping_ratio: f64,
    /// The states with a participation of at least [`DOMINANT_FRACTION`] of the
    /// largest, largest first.
    pub dominant_states: Vec<String>,
    /// Their participation factors.
    pub participation: Vec<Participation>,
    /// The participation of every state, aligned with the model's states (for matching
    /// modes of two variants).
    #[serde(skip)]
    pub shape: Vec<f64>,
}

/// A linearised model.
#[derive(Clone, Debug, PartialEq)]
pub struct Linearization {
    /// The operating point.
    pub t: f64,
    pub x: Vec<f64>,
    /// `A = d f / d x` at the operating point.
    pub a: DMatrix<f64>,
    pub modes: Vec<Mode>,
}

/// The operating point `(t, x)` `at` describes. `options` are used for
/// [`OperatingPoint::AtTime`] (its `t_end` is replaced by the time, its `initial` is
/// the run's start).
pub fn operating_point(
    model: &dyn Model,
    k: &[f64],
    at: &OperatingPoint,
    options: &SolveOptions,
) -> Result<(f64, Vec<f64>), LinearizeError> {
    let n = model.info().states.len();
    if n == 0 {
        return Err(LinearizeError::InvalidOptions(
            "the model has no states: there is nothing to linearise".into(),
        ));
    }
    match at {
        OperatingPoint::Equilibrium => initial_state(model, k, &Initial::Equilibrium)
            .map(|x| (0.0, x))
            .map_err(|e| match e {
                SolveError::InvalidOptions(m) => LinearizeError::InvalidOptions(m),
                SolveError::Equilibrium(e) => LinearizeError::OperatingPoint(format!(
                    "cannot linearise about the equilibrium: {e}"
                )),
            }),
        OperatingPoint::Given(t, x) => {
            if x.len() != n {
                return Err(LinearizeError::InvalidOptions(format!(
                    "the operating point has {} entries, the model has {n} states",
                    x.len()
                )));
            }
            Ok((*t, x.clone()))
        }
        OperatingPoint::AtTime(t) => {
            if !(t.is_finite() && *t >= 0.0) {
                return Err(LinearizeError::InvalidOptions(format!(
                    "--at-time must be a time >= 0, got {t}"
                )));
            }
            if *t == 0.0 {
                return initial_state(model, k, &options.initial)
                    .map(|x| (0.0, x))
                    .map_err(|e| LinearizeError::OperatingPoint(e.to_string()));
            }
            let run = SolveOptions {
                t_end: *t,
                output: Output::Grid(*t),
                window: None,
                ..options.clone()
            };
            let sim = simulate(model, k, &run).map_err(|e| match e {
                SolveError::InvalidOptions(m) => LinearizeError::InvalidOptions(m),
                e => LinearizeError::OperatingPoint(e.to_string()),
            })?;
            if let Some(f) = &sim.failure {
                return Err(LinearizeError::OperatingPoint(format!(
                    "the time {t} cannot be reached: {f}"
                )));
            }
            let x = sim.states.last().cloned().unwrap_or_default();
            Ok((*t, x))
        }
    }
}

/// The model's exact Jacobian at `(t, x)`; a non-finite entry is an error.
pub fn jacobian_matrix(
    model: &dyn Model,
    k: &[f64],
    t: f64,
    x: &[f64],
) -> Result<DMatrix<f64>, LinearizeError> {
    let info = model.info();
    let n = info.states.len();
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(LinearizeError::Numerical(format!(
            "the operating point is not finite: `{}` = {}",
            info.states[i].name, x[i]
        )));
    }
    let mut jac = vec![0.0; n * n];
    model.jacobian(t, x, k, &mut jac);
    if let Some(e) = jac.iter().position(|v| !v.is_finite()) {
        return Err(LinearizeError::Numerical(format!(
            "the Jacobian is not finite at the operating point: d(d{}/dt)/d{} = {}",
            info.states[e / n].name,
            info.states[e % n].name,
            jac[e]
        )));
    }
    Ok(DMatrix::from_row_slice(n, n, &jac))
}

/// The output matrix `C = d y / d x` at `(t, x)`, by central differences with a step
/// of `1e-6 max(|x_j|, scale_j)`, where `scale_j` is the largest `|x|` of any state of
/// the same kind (or 1).
pub fn output_matrix(model: &dyn Model, k: &[f64], t: f64, x: &[f64]) -> DMatrix<f64> {
    let info = model.info();
    let (n, m) = (info.states.len(), info.outputs.len());
    let mut c = DMatrix::zeros(m, n);
    let (mut yp, mut ym) = (vec![0.0; m], vec![0.0; m]);
    let mut xs = x.to_vec();
    for j in 0..n {
        let kind_scale = info
            .states
            .iter()
            .zip(x)
            .filter(|(s, _)| s.kind == info.states[j].kind)
            .map(|(_, v)| v.abs())
            .fold(0.0, f64::max);
        let scale = x[j].abs().max(kind_scale);
        let h = 1e-6 * if scale > 0.0 { scale } else { 1.0 };
        xs[j] = x[j] + h;
        model.outputs(t, &xs, k, &mut yp);
        xs[j] = x[j] - h;
        model.outputs(t, &xs, k, &mut ym);
        xs[j] = x[j];
        for i in 0..m {
            c[(i, j)] = (yp[i] - ym[i]) / (2.0 * h);
        }
    }
    c
}

/// Linearises `model` about `at` and computes its modes.
pub fn linearize(
    model: &dyn Model,
    k: &[f64],
    at: &OperatingPoint,
    options: &SolveOptions,
) -> Result<Linearization, LinearizeError> {
    let (t, x) = operating_point(model, k, at, options)?;
    let a = jacobian_matrix(model, k, t, &x)?;
    let modes = modes(model.info(), &a)?;
    Ok(Linearization { t, x, a, modes })
}

/// Diagonal balancing (Parlett-Reinsch with powers of two): `d` such that
/// `D^-1 A D` has rows and columns of comparable norms.
fn balance(a: &DMatrix<f64>) -> (DMatrix<f64>, Vec<f64>) {
    let n = a.nrows();
    let mut b = a.clone();
    let mut d = vec![1.0; n];
    let radix = 2.0_f64;
    let mut converged = false;
    let mut sweeps = 0;
    while !converged && sweeps < 100 {
        converged = true;
        sweeps += 1;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in 0..n {
                if j != i {
                    c += b[(j, i)].abs();
                    r += b[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let (mut cc, mut rr) = (c, r);
            while cc < rr / radix {
                cc *= radix;
                rr /= radix;
                f *= radix;
            }
            while cc >= rr * radix {
                cc /= radix;
                rr *= radix;
                f /= radix;
            }
            if (cc + rr) < 0.95 * s {
                converged = false;
                d[i] *= f;
                for j in 0..n {
                    b[(i, j)] /= f;
                    b[(j, i)] *= f;
                }
            }
        }
    }
    (b, d)
}

/// The eigenvalues of `a`, balanced first. See the module documentation.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<(Vec<Complex<f64>>, f64), LinearizeError> {
    let n = a.nrows();
    let (b, _) = balance(a);
    let norm = b.norm();
    if n == 1 {
        return Ok((vec![Complex::new(b[(0, 0)], 0.0)], norm));
    }
    let schur = nalgebra::Schur::try_new(b, f64::EPSILON, 100 * n.max(10)).ok_or_else(|| {
        LinearizeError::Numerical(
            "the eigenvalue iteration (real Schur decomposition) did not converge".into(),
        )
    })?;
    let eig = schur.complex_eigenvalues();
    Ok((eig.iter().copied().collect(), norm))
}

/// Repeated solutions of `(M - sigma I) v = b`: inverse iteration towards the
/// eigenvector of the eigenvalue nearest `sigma`, kept orthogonal to `against`
/// (orthonormal vectors already found for the same eigenvalue, so a repeated
/// eigenvalue gets a basis of its eigenspace, not one vector several times).
fn inverse_iteration(
    m: &DMatrix<f64>,
    sigma: Complex<f64>,
    seed: u64,
    against: &[DVector<Complex<f64>>],
) -> Option<DVector<Complex<f64>>> {
    let n = m.nrows();
    let mut shifted: DMatrix<Complex<f64>> = m.map(|v| Complex::new(v, 0.0));
    for i in 0..n {
        shifted[(i, i)] -= sigma;
    }
    let lu = shifted.lu();
    // A deterministic start with no special structure.
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut v = DVector::from_fn(n, |_, _| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (state >> 11) as f64 / (1u64 << 53) as f64;
        Complex::new(0.5 + u, 0.25 - 0.5 * u)
    });
    let orthogonalise = |v: &mut DVector<Complex<f64>>| {
        for u in against {
            let projection = u.dotc(v);
            *v -= u * projection;
        }
    };
    orthogonalise(&mut v);
    for _ in 0..4 {
        let mut w = lu.solve(&v)?;
        orthogonalise(&mut w);
        let norm = w.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        v = w.unscale(norm);
    }
    Some(v)
}

/// Right and left eigenvectors of one eigenvalue (unit norm).
type EigenPair = (DVector<Complex<f64>>, DVector<Complex<f64>>);

/// The right and left eigenvectors of `a` for `lambda`, orthogonal to those of
/// `same` (already found for the same eigenvalue).
fn eigenvectors(
    a: &DMatrix<f64>,
    lambda: Complex<f64>,
    scale: f64,
    same: &[EigenPair],
) -> Option<EigenPair> {
    // The shift is moved off the eigenvalue, so the factorisation is not exactly
    // singular; the distance is far below any gap between distinct eigenvalues.
    let delta = 1e-10 * (scale + lambda.norm()).max(f64::MIN_POSITIVE);
    let sigma = lambda + Complex::new(delta, 0.5 * delta);
    let seed = 2 * same.len() as u64;
    let rights: Vec<_> = same.iter().map(|(v, _)| v.clone()).collect();
    let lefts: Vec<_> = same.iter().map(|(_, w)| w.clone()).collect();
    let v = inverse_iteration(a, sigma, seed + 1, &rights)?;
    let w = inverse_iteration(&a.transpose(), sigma, seed + 2, &lefts)?;
    Some((v, w))
}

/// Normalised participation of every state in a mode with eigenvectors `v`, `w`.
fn participation(pair: Option<&EigenPair>, n: usize) -> Vec<f64> {
    let Some((v, w)) = pair else {
        return vec![f64::NAN; n];
    };
    let wv: Complex<f64> = w.iter().zip(v.iter()).map(|(wi, vi)| wi * vi).sum();
    let products: Vec<f64> = w
        .iter()
        .zip(v.iter())
        .map(|(wi, vi)| (wi * vi).norm())
        .collect();
    let total: f64 = products.iter().sum();
    // A defective eigenvalue has w^T v = 0: the participation is meaningless, the
    // eigenvector's own shape is what is left.
    let raw: Vec<f64> = if total > 0.0 && wv.norm() > 1e-6 * v.norm() * w.norm() {
        products
    } else {
        v.iter().map(|vi| vi.norm()).collect()
    };
    let sum: f64 = raw.iter().sum();
    raw.iter().map(|p| p / sum).collect()
}

/// Eigenvectors of every kept eigenvalue. A repeated eigenvalue (a cluster closer than
/// [`CLUSTER_TOL`], or all the zero ones) gets an orthonormal basis of its eigenspace,
/// turned into the basis that is one on a few states and zero on the others of the
/// cluster (so each mode names its own states), with left vectors dual to it.
fn cluster_eigenvectors(
    a: &DMatrix<f64>,
    kept: &[(Complex<f64>, bool, bool)],
    norm: f64,
    zero_tol: f64,
) -> Vec<Option<EigenPair>> {
    let tol = (CLUSTER_TOL * norm).max(zero_tol);
    let mut result: Vec<Option<EigenPair>> = vec![None; kept.len()];
    let mut done = vec![false; kept.len()];
    for i in 0..kept.len() {
        if done[i] {
            continue;
        }
        let members: Vec<usize> = (i..kept.len())
            .filter(|&j| !done[j] && (kept[j].0 - kept[i].0).norm() <= tol)
            .collect();
        let mut found: Vec<EigenPair> = Vec::new();
        for _ in &members {
            match eigenvectors(a, kept[i].0, norm, &found) {
                Some(p) => found.push(p),
                None => break,
            }
        }
        let found = if found.len() == members.len() && found.len() > 1 {
            sparse_dual_basis(&found).unwrap_or(found)
        } else {
            found
        };
        for (slot, p) in members
            .iter()
            .zip(found.into_iter().map(Some).chain(std::iter::repeat(None)))
        {
            done[*slot] = true;
            result[*slot] = p;
        }
    }
    result
}

/// `V S^-1`, with `S` the rows of `V` picked by complete pivoting (so each vector is
/// one on its own pivot state and zero on the others'), and the left vectors made dual
/// to it (`W^T V = I`). `None` when either is singular (a defective eigenvalue).
fn sparse_dual_basis(pairs: &[EigenPair]) -> Option<Vec<EigenPair>> {
    let k = pairs.len();
    let n = pairs[0].0.len();
    let v = DMatrix::from_fn(n, k, |r, c| pairs[c].0[r]);
    let w = DMatrix::from_fn(n, k, |r, c| pairs[c].1[r]);
    // Complete pivoting on a copy picks k well-conditioned rows.
    let mut work = v.clone();
    let mut rows = Vec::with_capacity(k);
    let mut cols_left: Vec<usize> = (0..k).collect();
    for _ in 0..k {
        let mut best = (0.0, 0, 0);
        for r in (0..n).filter(|r| !rows.contains(r)) {
            for (ci, &c) in cols_left.iter().enumerate() {
                let m = work[(r, c)].norm();
                if m > best.0 {
                    best = (m, r, ci);
                }
            }
        }
        if best.0 == 0.0 {
            return None;
        }
        let (r, c) = (best.1, cols_left.remove(best.2));
        rows.push(r);
        let pivot = work[(r, c)];
        for &c2 in &cols_left {
            let factor = work[(r, c2)] / pivot;
            for rr in 0..n {
                let sub = work[(rr, c)] * factor;
                work[(rr, c2)] -= sub;
            }
        }
    }
    let s = DMatrix::from_fn(k, k, |r, c| v[(rows[r], c)]);
    let v2 = &v * s.try_inverse()?;
    let g = w.transpose() * &v2;
    let w2 = &w * g.try_inverse()?.transpose();
    Some(
        (0..k)
            .map(|c| (v2.column(c).into_owned(), w2.column(c).into_owned()))
            .collect(),
    )
}

/// The modes of `a` (the Jacobian of a model described by `info`).
pub fn modes(info: &ModelInfo, a: &DMatrix<f64>) -> Result<Vec<Mode>, LinearizeError> {
    let n = a.nrows();
    if n != info.states.len() || a.ncols() != n {
        return Err(LinearizeError::InvalidOptions(format!(
            "the matrix is {}x{}, the model has {} states",
            a.nrows(),
            a.ncols(),
            info.states.len()
        )));
    }
    let (eig, norm) = eigenvalues(a)?;
    let zero_tol = ZERO_TOL * norm;
    // One entry per mode: the eigenvalue (conjugates dropped, rounding residues
    // cleaned), and whether it is zero or oscillatory.
    let mut kept: Vec<(Complex<f64>, bool, bool)> = Vec::new();
    for lambda in eig {
        if !(lambda.re.is_finite() && lambda.im.is_finite()) {
            return Err(LinearizeError::Numerical(format!(
                "an eigenvalue is not finite: {lambda}"
            )));
        }
        if lambda.im < -zero_tol.max(1e-300) {
            continue; // the conjugate of a listed one
        }
        let zero = lambda.norm() <= zero_tol;
        let oscillatory = !zero && lambda.im > zero_tol.max(1e-300);
        let lambda = if zero {
            Complex::new(0.0, 0.0)
        } else if oscillatory {
            lambda
        } else {
            Complex::new(lambda.re, 0.0)
        };
        kept.push((lambda, zero, oscillatory));
    }
    let pairs = cluster_eigenvectors(a, &kept, norm, zero_tol);
    let mut modes = Vec::new();
    for (&(lambda, zero, oscillatory), pair) in kept.iter().zip(&pairs) {
        let omega = lambda.norm();
        let shape = participation(pair.as_ref(), n);
        let largest = shape
            .iter()
            .copied()
            .enumerate()
            .max_by(|x, y| x.1.total_cmp(&y.1));
        let mut order: Vec<usize> = (0..n).filter(|&i| shape[i].is_finite()).collect();
        order.sort_by(|&i, &j| shape[j].total_cmp(&shape[i]));
        let max = largest.map(|(_, p)| p).unwrap_or(0.0);
        let dominant: Vec<usize> = order
            .iter()
            .copied()
            .filter(|&i| shape[i] >= DOMINANT_FRACTION * max && shape[i] > 0.0)
            .collect();
        let kind = if zero {
            let momentum = largest
                .map(|(i, _)| info.states[i].kind == StateKind::Momentum)
                .unwrap_or(false);
            if momentum {
                ModeKind::RigidBody
            } else {
                ModeKind::Zero
            }
        } else if oscillatory {
            ModeKind::Oscillatory
        } else {
            ModeKind::Real
        };
        modes.push(Mode {
            eigenvalue: Eigenvalue {
                re: if zero { 0.0 } else { lambda.re },
                im: if zero { 0.0 } else { lambda.im },
            },
            kind,
            natural_frequency_rad_s: if zero { 0.0 } else { omega },
            frequency_hz: if zero {
                0.0
            } else {
                omega / (2.0 * std::f64::consts::PI)
            },
            // `+ 0.0` turns the `-0.0` of an undamped mode into `0.0`.
            damping_ratio: if zero {
                f64::NAN
            } else {
                -lambda.re / omega + 0.0
            },
            dominant_states: dominant
                .iter()
                .map(|&i| info.states[i].name.clone())
                .collect(),
            participation: dominant
                .iter()
                .map(|&i| Participation {
                    state: info.states[i].name.clone(),
                    factor: shape[i],
                    unit: info.units.states.get(i).cloned().flatten(),
                })
                .collect(),
            shape,
        });
    }
    modes.sort_by(|x, y| {
        x.natural_frequency_rad_s
            .total_cmp(&y.natural_frequency_rad_s)
            .then(x.eigenvalue.re.total_cmp(&y.eigenvalue.re))
    });
    Ok(modes)
}

/// Pairs the modes of two variants of a model (`a` of `info_a`, `b` of `info_b`) by
/// frequency and shape: the cost of a pair is `|ln(w_a / w_b)|` plus one minus the
/// overlap of their participation over the states both variants have (by name); the
/// cheapest pairs are taken first, and only pairs whose shapes overlap by at least
/// `min_overlap` (in [0, 1]). Returns `(index in a, index in b)`, unmatched modes with
/// `None` on the other side, in the order of the frequency of the first present.
pub fn match_modes(
    a: &[Mode],
    info_a: &ModelInfo,
    b: &[Mode],
    info_b: &ModelInfo,
    min_overlap: f64,
) -> Vec<(Option<usize>, Option<usize>)> {
    let common: Vec<(usize, usize)> = info_a
        .states
        .iter()
        .enumerate()
        .filter_map(|(i, s)| info_b.state_index(&s.name).map(|j| (i, j)))
        .collect();
    let floor = 1e-9
        * a.iter()
            .chain(b)
            .map(|m| m.natural_frequency_rad_s)
            .fold(1e-300, f64::max);
    let mut candidates = Vec::new();
    for (i, ma) in a.iter().enumerate() {
        for (j, mb) in b.iter().enumerate() {
            let overlap: f64 = common
                .iter()
                .map(|&(sa, sb)| ma.shape[sa].min(mb.shape[sb]))
                .filter(|v| v.is_finite())
                .sum();
            if overlap < min_overlap {
                continue;
            }
            let ratio = (ma.natural_frequency_rad_s + floor) / (mb.natural_frequency_rad_s + floor);
            candidates.push((ratio.ln().abs() + (1.0 - overlap), i, j));
        }
    }
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut used_a, mut used_b) = (vec![false; a.len()], vec![false; b.len()]);
    let mut pairs = Vec::new();
    for (_, i, j) in candidates {
        if !used_a[i] && !used_b[j] {
            used_a[i] = true;
            used_b[j] = true;
            pairs.push((Some(i), Some(j)));
        }
    }
    pairs.extend(
        (0..a.len())
            .filter(|&i| !used_a[i])
            .map(|i| (Some(i), None)),
    );
    pairs.extend(
        (0..b.len())
            .filter(|&j| !used_b[j])
            .map(|j| (None, Some(j))),
    );
    let freq = |p: &(Option<usize>, Option<usize>)| match p {
        (Some(i), _) => a[*i].natural_frequency_rad_s,
        (None, Some(j)) => b[*j].natural_frequency_rad_s,
        (None, None) => 0.0,
    };
    pairs.sort_by(|x, y| freq(x).total_cmp(&freq(y)));
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::StateInfo;

    fn info(states: &[(&str, StateKind)]) -> ModelInfo {
        ModelInfo {
            name: "test".into(),
            states: states
                .iter()
                .map(|(n, k)| StateInfo {
                    name: n.to_string(),
                    kind: *k,
                    element: None,
                })
                .collect(),
            ..ModelInfo::default()
        }
    }

    #[test]
    fn damped_oscillator_frequency_and_damping() {
        // x = [p, q]: dp = -k q - c p / m, dq = p / m.
        let (m, c, k) = (3.0, 1.2, 2.7e4);
        let a = DMatrix::from_row_slice(2, 2, &[-c / m, -k, 1.0 / m, 0.0]);
        let info = info(&[("p", StateKind::Momentum), ("q", StateKind::Displacement)]);
        let modes = modes(&info, &a).unwrap();
        assert_eq!(modes.len(), 1);
        let w = (k / m).sqrt();
        let zeta = c / (2.0 * (k * m).sqrt());
        let md = &modes[0];
        assert_eq!(md.kind, ModeKind::Oscillatory);
        assert!((md.natural_frequency_rad_s - w).abs() < 1e-10 * w);
        assert!((md.damping_ratio - zeta).abs() < 1e-10);
        assert!((md.eigenvalue.im - w * (1.0 - zeta * zeta).sqrt()).abs() < 1e-9 * w);
        assert!((md.frequency_hz - w / (2.0 * std::f64::consts::PI)).abs() < 1e-10 * w);
        // A lightly damped oscillator shares its energy equally: p and q participate
        // one half each, whatever the units.
        assert_eq!(md.dominant_states.len(), 2);
        for p in &md.participation {
            assert!((p.factor - 0.5).abs() < 1e-3, "{p:?}");
        }
    }

    #[test]
    fn free_mass_is_a_rigid_body_mode_and_real_modes_have_unit_damping() {
        // A free mass (momentum p, position integral s) and a first-order lag.
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, -4.0]);
        let info = info(&[
            ("p", StateKind::Momentum),
            ("s", StateKind::Integral),
            ("lag", StateKind::Integral),
        ]);
        let modes = modes(&info, &a).unwrap();
        assert_eq!(modes.len(), 3);
        // A Jordan block: the eigenvector is the position (nothing depends on it), the
        // generalised one the momentum (a free motion).
        assert!(modes[..2].iter().all(|m| m.natural_frequency_rad_s == 0.0));
        let mut kinds: Vec<(ModeKind, &str)> = modes[..2]
            .iter()
            .map(|m| (m.kind, m.dominant_states[0].as_str()))
            .collect();
        kinds.sort_by_key(|k| k.1);
        assert_eq!(kinds, [(ModeKind::RigidBody, "p"), (ModeKind::Zero, "s")]);
        let lag = &modes[2];
        assert_eq!(lag.kind, ModeKind::Real);
        assert!((lag.eigenvalue.re + 4.0).abs() < 1e-12);
        assert!((lag.damping_ratio - 1.0).abs() < 1e-12);
        assert_eq!(lag.dominant_states, vec!["lag".to_string()]);
        // Only the lag's own state participates in it.
        assert!(lag.shape[0] < 1e-9 && lag.shape[1] < 1e-9);
    }

    #[test]
    fn two_masses_on_a_spring_have_a_rigid_body_mode() {
        // p1, p2, q: dq = p1/m1 - p2/m2, dp1 = -k q, dp2 = k q. Eigenvalues 0 (free
        // translation: p1/m1 = p2/m2, q = 0) and +-i w with w^2 = k (1/m1 + 1/m2).
        let (m1, m2, k) = (2.0, 5.0, 700.0);
        let a =
            DMatrix::from_row_slice(3, 3, &[0.0, 0.0, -k, 0.0, 0.0, k, 1.0 / m1, -1.0 / m2, 0.0]);
        let info = info(&[
            ("p1", StateKind::Momentum),
            ("p2", StateKind::Momentum),
            ("q", StateKind::Displacement),
        ]);
        let modes = modes(&info, &a).unwrap();
        assert_eq!(modes.len(), 2, "{modes:?}");
        assert_eq!(modes[0].kind, ModeKind::RigidBody);
        let w = (k * (1.0 / m1 + 1.0 / m2)).sqrt();
        assert!((modes[1].natural_frequency_rad_s - w).abs() < 1e-10 * w);
        assert!(modes[1].damping_ratio.abs() < 1e-12);
    }

    #[test]
    fn repeated_eigenvalues_get_one_mode_per_eigenvector() {
        // Three coordinates nothing depends on, and two identical decoupled
        // oscillators: each mode must name its own states, not the same ones twice.
        let mut a = DMatrix::zeros(7, 7);
        for b in 0..2 {
            let (p, q) = (3 + 2 * b, 4 + 2 * b);
            a[(p, q)] = -100.0;
            a[(q, p)] = 1.0;
        }
        let info = info(&[
            ("x1", StateKind::Integral),
            ("x2", StateKind::Integral),
            ("x3", StateKind::Integral),
            ("p1", StateKind::Momentum),
            ("q1", StateKind::Displacement),
            ("p2", StateKind::Momentum),
            ("q2", StateKind::Displacement),
        ]);
        let modes = modes(&info, &a).unwrap();
        assert_eq!(modes.len(), 5, "{modes:?}");
        let mut zero: Vec<String> = modes[..3]
            .iter()
            .map(|m| {
                assert_eq!(m.kind, ModeKind::Zero);
                assert_eq!(m.dominant_states.len(), 1, "{m:?}");
                m.dominant_states[0].clone()
            })
            .collect();
        zero.sort();
        assert_eq!(zero, ["x1", "x2", "x3"]);
        for m in &modes[3..] {
            assert!((m.natural_frequency_rad_s - 10.0).abs() < 1e-9);
        }
        // The two oscillator modes span both oscillators between them.
        let share = |m: &Mode, i: usize| m.shape[i] + m.shape[i + 1];
        let (m1, m2) = (&modes[3], &modes[4]);
        assert!(
            (share(m1, 3) + share(m2, 3) - 1.0).abs() < 1e-6,
            "{m1:?} {m2:?}"
        );
        assert!(
            (share(m1, 5) + share(m2, 5) - 1.0).abs() < 1e-6,
            "{m1:?} {m2:?}"
        );
    }

    #[test]
    fn balancing_keeps_eigenvalues_of_badly_scaled_matrices() {
        // Diagonal similarity with scales 1e-6 .. 1e6 of a matrix with known spectrum:
        // upper triangular with diagonal -1, -2, -3, -4.
        let t = DMatrix::from_row_slice(
            4,
            4,
            &[
                -1.0, 2.0, 0.5, 1.0, 0.0, -2.0, 3.0, 0.1, 0.0, 0.0, -3.0, 4.0, 0.0, 0.0, 0.0, -4.0,
            ],
        );
        let q = DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0, 0.2, 0.0, 0.3, 0.1, 1.0, 0.4, 0.0, 0.0, 0.3, 1.0, 0.2, 0.5, 0.0, 0.1, 1.0,
            ],
        );
        let s = DMatrix::from_diagonal(&DVector::from_vec(vec![1e-6, 1.0, 1e3, 1e6]));
        let a = &s * &q * &t * q.try_inverse().unwrap() * s.try_inverse().unwrap();
        let (mut eig, _) = eigenvalues(&a).unwrap();
        eig.sort_by(|x, y| y.re.total_cmp(&x.re));
        for (e, want) in eig.iter().zip([-1.0, -2.0, -3.0, -4.0]) {
            assert!((e.re - want).abs() < 1e-8 && e.im.abs() < 1e-8, "{eig:?}");
        }
    }

    #[test]
    fn matching_pairs_modes_by_frequency_and_shape() {
        // Two decoupled oscillators; the variant has one of them stiffer and a third
        // state the first lacks.
        let osc = |k: f64| vec![0.0, -k, 1.0, 0.0];
        let block = |ks: &[f64]| {
            let n = 2 * ks.len();
            let mut a = DMatrix::zeros(n, n);
            for (b, &k) in ks.iter().enumerate() {
                let o = osc(k);
                for r in 0..2 {
                    for c in 0..2 {
                        a[(2 * b + r, 2 * b + c)] = o[r * 2 + c];
                    }
                }
            }
            a
        };
        let ia = info(&[
            ("p1", StateKind::Momentum),
            ("q1", StateKind::Displacement),
            ("p2", StateKind::Momentum),
            ("q2", StateKind::Displacement),
        ]);
        let mut ib = ia.clone();
        ib.states
            .extend(info(&[("p3", StateKind::Momentum), ("q3", StateKind::Displacement)]).states);
        let ma = modes(&ia, &block(&[100.0, 400.0])).unwrap();
        let mb = modes(&ib, &block(&[900.0, 500.0, 10.0])).unwrap();
        let pairs = match_modes(&ma, &ia, &mb, &ib, 0.3);
        // a: 10 (osc 1), 20 (osc 2); b: 3.2 (osc 3), 22.4 (osc 2), 30 (osc 1).
        assert_eq!(
            pairs,
            vec![(None, Some(0)), (Some(0), Some(2)), (Some(1), Some(1))]
        );
    }
}
