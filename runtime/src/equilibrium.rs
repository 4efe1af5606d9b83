//! Static equilibrium as an initial state, for any [`Model`].
//!
//! At rest every momentum is zero; integrator states keep their initial values. What is
//! left free are the displacements (`q` of the C elements: spring preloads, tyre
//! deflections). [`equilibrium`] finds displacements that make every state derivative
//! vanish, by Levenberg-Marquardt on the model's exact Jacobian (the columns of the
//! displacements). The system is solved in the least-squares sense, so it need not be
//! square: more derivatives than displacements is the normal case (the `dq/dt` rows
//! are identically zero at rest). [`steady_state`] frees the momenta too: a steady
//! motion (a motor at speed) rather than rest.
//!
//! Guarantees:
//! - On success every derivative is small against the forces it balances: for each
//!   state `i`, `|dx_i| <= tol * scale_i`, where `scale_i` is the larger of the
//!   derivative at the starting point and `sum_j |J_ij x_j|` (the size of the terms that
//!   cancel), so the test means the same in any units.
//! - On failure (no equilibrium exists, a singular direction the residual cannot leave,
//!   a non-finite derivative) the error gives the residual norm and names the state
//!   whose derivative is furthest from zero. Never a panic.

use nalgebra::{DMatrix, DVector};

use crate::model::{Model, StateKind};

/// Tolerances of the equilibrium search.
#[derive(Clone, Debug, PartialEq)]
pub struct EquilibriumOptions {
    /// Largest accepted scaled residual (see the module documentation).
    pub tol: f64,
    /// Largest number of accepted Levenberg-Marquardt iterations.
    pub max_iterations: usize,
    /// The time at which sources are evaluated (the start of the run).
    pub t: f64,
}

impl Default for EquilibriumOptions {
    fn default() -> Self {
        EquilibriumOptions {
            tol: 1e-9,
            max_iterations: 200,
            t: 0.0,
        }
    }
}

/// A converged equilibrium.
#[derive(Clone, Debug, PartialEq)]
pub struct Equilibrium {
    /// The full state vector: momenta 0, integrators at their initial values, the
    /// displacements solved for.
    pub x: Vec<f64>,
    /// Euclidean norm of the derivatives at `x`.
    pub residual_norm: f64,
    /// Largest scaled residual at `x` (`<= tol`).
    pub scaled_residual: f64,
    pub iterations: usize,
}

/// Why no equilibrium was found.
#[derive(Clone, Debug, PartialEq)]
pub struct EquilibriumError {
    pub message: String,
    /// Euclidean norm of the derivatives at the best point found.
    pub residual_norm: f64,
    /// The state whose derivative is furthest from zero (scaled), by name.
    pub worst_state: Option<String>,
    /// That state's derivative.
    pub worst_derivative: f64,
    pub iterations: usize,
    /// The best state vector found.
    pub x: Vec<f64>,
}

impl std::fmt::Display for EquilibriumError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "static equilibrium not found: {} (after {} iterations, residual norm {:.3e}",
            self.message, self.iterations, self.residual_norm
        )?;
        if let Some(name) = &self.worst_state {
            write!(f, "; worst: d({name})/dt = {:.3e}", self.worst_derivative)?;
        }
        write!(f, ")")
    }
}

impl std::error::Error for EquilibriumError {}

/// Solves for the static equilibrium, starting from `x_start` (usually the model's
/// initial state). See the module documentation.
pub fn equilibrium(
    model: &dyn Model,
    k: &[f64],
    x_start: &[f64],
    options: &EquilibriumOptions,
) -> Result<Equilibrium, EquilibriumError> {
    solve(model, k, x_start, options, false)
}

/// A steady state: every derivative zero with the momenta free as well as the
/// displacements (a motor turning at constant speed, a current through a coil), from
/// `x_start`. Integrator states keep their values. The same search and guarantees as
/// [`equilibrium`]; it fails where no steady state exists (a force on a free mass).
pub fn steady_state(
    model: &dyn Model,
    k: &[f64],
    x_start: &[f64],
    options: &EquilibriumOptions,
) -> Result<Equilibrium, EquilibriumError> {
    solve(model, k, x_start, options, true)
}

fn solve(
    model: &dyn Model,
    k: &[f64],
    x_start: &[f64],
    options: &EquilibriumOptions,
    momenta_free: bool,
) -> Result<Equilibrium, EquilibriumError> {
    let info = model.info();
    let n = info.states.len();
    let t = options.t;
    let mut x = x_start.to_vec();
    x.resize(n, 0.0);
    for (xi, s) in x.iter_mut().zip(&info.states) {
        if s.kind == StateKind::Momentum && !momenta_free {
            *xi = 0.0;
        }
    }
    let free: Vec<usize> = (0..n)
        .filter(|&i| match info.states[i].kind {
            StateKind::Displacement => true,
            StateKind::Momentum => momenta_free,
            StateKind::Integral => false,
        })
        .collect();
    let m = free.len();

    let mut r = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    model.derivatives(t, &x, k, &mut r);
    model.jacobian(t, &x, k, &mut jac);
    let r_start: Vec<f64> = r.iter().map(|v| v.abs()).collect();
    let fail = |message: String, x: &[f64], r: &[f64], scale: &[f64], iterations: usize| {
        let worst = worst_index(r, scale);
        EquilibriumError {
            message,
            residual_norm: norm(r),
            worst_state: worst.map(|i| info.states[i].name.clone()),
            worst_derivative: worst.map_or(f64::NAN, |i| r[i]),
            iterations,
            x: x.to_vec(),
        }
    };
    let scales = |x: &[f64], jac: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|i| {
                let terms: f64 = (0..n).map(|j| (jac[i * n + j] * x[j]).abs()).sum();
                r_start[i].max(terms)
            })
            .collect()
    };
    if let Some(i) = r.iter().position(|v| !v.is_finite()) {
        return Err(EquilibriumError {
            message: format!(
                "the derivative of `{}` is not finite at the starting point",
                info.states[i].name
            ),
            residual_norm: norm(&r),
            worst_state: Some(info.states[i].name.clone()),
            worst_derivative: r[i],
            iterations: 0,
            x,
        });
    }

    let mut scale = scales(&x, &jac);
    // Marquardt's damping, relative to the diagonal of J^T J so that it has no units.
    let mut lambda = 1e-8;
    let mut iterations = 0;
    let mut r_new = vec![0.0; n];
    let mut x_new = x.clone();
    let mut jac_probe = vec![0.0; n * n];
    loop {
        let worst = scaled_max(&r, &scale);
        if worst <= options.tol {
            return Ok(Equilibrium {
                residual_norm: norm(&r),
                scaled_residual: worst,
                x,
                iterations,
            });
        }
        if m == 0 {
            let what = if momenta_free {
                "the model has no momentum or displacement states to adjust, and its \
                 integrators are not at rest"
            } else {
                "the model has no displacement states to adjust, and it is not at rest with \
                 its momenta at zero"
            };
            return Err(fail(what.into(), &x, &r, &scale, iterations));
        }
        if iterations >= options.max_iterations {
            return Err(fail(
                "the iteration limit was reached".into(),
                &x,
                &r,
                &scale,
                iterations,
            ));
        }
        if let Some(i) = jac.iter().position(|v| !v.is_finite()) {
            return Err(fail(
                format!(
                    "the Jacobian entry d(d{}/dt)/d{} is not finite",
                    info.states[i / n].name,
                    info.states[i % n].name
                ),
                &x,
                &r,
                &scale,
                iterations,
            ));
        }
        // A displacement whose Jacobian column is all zero cannot be moved by any
        // gradient step: it sits exactly on a kink of its law (a one-sided contact at
        // q = 0, `max(0, k q) * (q > 0)`). Nudge it off the kink to the side where the
        // law is alive, and carry on from there.
        let mut nudged = false;
        for &c in &free {
            if (0..n).any(|i| jac[i * n + c] != 0.0) {
                continue;
            }
            let h = 1e-9 * (1.0 + x[c].abs());
            for dir in [1.0, -1.0] {
                x_new.copy_from_slice(&x);
                x_new[c] += dir * h;
                model.jacobian(t, &x_new, k, &mut jac_probe);
                if (0..n).any(|i| jac_probe[i * n + c] != 0.0) {
                    x[c] = x_new[c];
                    nudged = true;
                    break;
                }
            }
        }
        if nudged {
            model.derivatives(t, &x, k, &mut r);
            model.jacobian(t, &x, k, &mut jac);
            scale = scales(&x, &jac);
        }
        // Rows weighted by 1/scale: every derivative counts in its own units.
        let w: Vec<f64> = scale
            .iter()
            .map(|s| if *s > 0.0 { 1.0 / s } else { 1.0 })
            .collect();
        let jd = DMatrix::from_fn(n, m, |i, c| w[i] * jac[i * n + free[c]]);
        let rd = DVector::from_fn(n, |i, _| w[i] * r[i]);
        let jtj = jd.transpose() * &jd;
        let jtr = jd.transpose() * &rd;
        let diag: Vec<f64> = (0..m)
            .map(|c| if jtj[(c, c)] > 0.0 { jtj[(c, c)] } else { 1.0 })
            .collect();
        let cost = rd.norm_squared();
        let mut accepted = false;
        while lambda < 1e20 {
            let mut a = jtj.clone();
            for (c, d) in diag.iter().enumerate() {
                a[(c, c)] += lambda * d;
            }
            let step = match a.clone().cholesky() {
                Some(ch) => ch.solve(&(-&jtr)),
                None => match a.svd(true, true).solve(&(-&jtr), 1e-14) {
                    Ok(s) => s,
                    Err(_) => {
                        lambda *= 10.0;
                        continue;
                    }
                },
            };
            x_new.copy_from_slice(&x);
            for (c, &i) in free.iter().enumerate() {
                x_new[i] += step[c];
            }
            model.derivatives(t, &x_new, k, &mut r_new);
            let cost_new: f64 = r_new
                .iter()
                .zip(&w)
                .map(|(ri, wi)| (ri * wi) * (ri * wi))
                .sum();
            if cost_new.is_finite() && cost_new < cost {
                accepted = true;
                lambda = (lambda / 10.0).max(1e-12);
                break;
            }
            // A step too small to change x cannot improve anything: stalled.
            let moved = free.iter().any(|&i| x_new[i] != x[i]);
            if !moved {
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            return Err(fail(
                "no step reduces the residual any further (no equilibrium nearby, or the \
                 springs cannot carry the load)"
                    .into(),
                &x,
                &r,
                &scale,
                iterations,
            ));
        }
        iterations += 1;
        std::mem::swap(&mut x, &mut x_new);
        std::mem::swap(&mut r, &mut r_new);
        model.jacobian(t, &x, k, &mut jac);
        scale = scales(&x, &jac);
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

fn scaled(r: f64, s: f64) -> f64 {
    if r == 0.0 {
        0.0
    } else if s > 0.0 {
        r.abs() / s
    } else {
        f64::INFINITY
    }
}

fn scaled_max(r: &[f64], scale: &[f64]) -> f64 {
    r.iter()
        .zip(scale)
        .map(|(r, s)| {
            if r.is_finite() {
                scaled(*r, *s)
            } else {
                f64::INFINITY
            }
        })
        .fold(0.0, f64::max)
}

fn worst_index(r: &[f64], scale: &[f64]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, (ri, si)) in r.iter().zip(scale).enumerate() {
        let v = if ri.is_finite() {
            scaled(*ri, *si)
        } else {
            f64::INFINITY
        };
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}
