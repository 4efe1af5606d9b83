//! Free-free Euler-Bernoulli beam modes: the analytic modal expansion and (in [`fe`]) a
//! finite-element model to check it against.
//!
//! Conventions (`shared/docs/models.md`, "Shared: the free-free beam modal expansion"):
//! the beam coordinate `s` runs from 0 (rear end) to `L` (front end); flexible mode
//! `n >= 1` has the root `b_n L` of `cosh x cos x = 1` ([`free_free_root`]), the natural
//! frequency `omega_n = (b_n L)^2 sqrt(EI / (rhoA L^4))` ([`natural_frequency`]) and the
//! shape `Y_n(s) = cosh(b s) + cos(b s) - sigma_n (sinh(b s) + sin(b s))` ([`mode_shape`])
//! normalised so that `Y_n(0) = 2` and `integral_0^L Y_n^2 ds = L`, hence the modal mass
//! `rhoA L` for every flexible mode. The rigid modes are heave (shape 1, mass `rhoA L`)
//! and pitch about a reference point `s_ref` (shape `s - s_ref`, mass = the inertia
//! about `s_ref`).
//!
//! Guarantees:
//! - [`free_free_root`] is accurate to a few ulp for every `n >= 1` (no table, no
//!   overflow: for large `n` the root tends to `(2n + 1) pi / 2`, which it reaches in
//!   floating point).
//! - [`mode_shape`] never forms `cosh`/`sinh` of large arguments: it is evaluated in a
//!   form whose exponentials are all `<= 1`, so it is accurate for any `n` and any `s` in
//!   `[0, L]` (absolute error a few ulp of the shape's amplitude 2), and it is generic
//!   over [`Scalar`], so `Dual` gives exact derivatives with respect to `s` or `L`.
//! - Nothing here panics for `n >= 1`; `n = 0` is a caller error (rigid modes have their
//!   own functions) and panics with a message.

#[cfg(feature = "solver")]
pub mod fe;

use crate::Scalar;
use std::f64::consts::PI;
use std::sync::OnceLock;

/// Roots of the first [`CACHED_ROOTS`] modes, computed once on first use (thread-safe).
static ROOTS: OnceLock<[f64; CACHED_ROOTS]> = OnceLock::new();

/// How many roots [`free_free_root`] keeps after computing them once.
pub const CACHED_ROOTS: usize = 64;

/// `b_n L`: the n-th positive root (`n >= 1`) of `cosh x cos x = 1`, excluding `x = 0`.
///
/// Solved by Newton's method on the well-conditioned form `cos x - 1/cosh x = 0`
/// (no overflow: `1/cosh x = 2 e^-x / (1 + e^-2x)`) from `(n + 1/2) pi`, the asymptote
/// the root approaches exponentially fast; a bisection safeguard keeps every iterate in
/// the bracket `[(n + 1/2) pi - pi/4, (n + 1/2) pi + pi/4]`, where the function has a
/// single sign change. The first [`CACHED_ROOTS`] are computed once and kept, because
/// generated code may evaluate mode shapes inside the derivative function.
pub fn free_free_root(n: usize) -> f64 {
    assert!(n >= 1, "free_free_root: flexible modes are numbered from 1");
    if n <= CACHED_ROOTS {
        let roots = ROOTS.get_or_init(|| std::array::from_fn(|i| solve_root(i + 1)));
        return roots[n - 1];
    }
    solve_root(n)
}

fn solve_root(n: usize) -> f64 {
    let guess = (n as f64 + 0.5) * PI;
    let f = |x: f64| {
        let e = (-x).exp();
        x.cos() - 2.0 * e / (1.0 + e * e)
    };
    // d/dx (cos x - sech x) = -sin x + sech x tanh x.
    let df = |x: f64| {
        let e = (-x).exp();
        let sech = 2.0 * e / (1.0 + e * e);
        let tanh = (1.0 - e * e) / (1.0 + e * e);
        -x.sin() + sech * tanh
    };
    let (mut lo, mut hi) = (guess - PI / 4.0, guess + PI / 4.0);
    let f_lo = f(lo);
    let mut x = guess;
    for _ in 0..100 {
        let fx = f(x);
        if fx == 0.0 {
            return x;
        }
        // Keep the bracket: the side whose sign matches f(lo) moves lo.
        if (fx > 0.0) == (f_lo > 0.0) {
            lo = x;
        } else {
            hi = x;
        }
        let mut next = x - fx / df(x);
        if !(next >= lo && next <= hi) {
            next = 0.5 * (lo + hi);
        }
        let step = (next - x).abs();
        x = next;
        if step <= 2.0 * f64::EPSILON * x {
            break;
        }
    }
    x
}

/// `sigma_n = (cosh β - cos β) / (sinh β - sin β)` with `β = b_n L`, evaluated without
/// overflow, and `1 - sigma_n` without cancellation.
fn sigma_parts(beta: f64) -> (f64, f64) {
    let e = (-beta).exp();
    let (s, c) = beta.sin_cos();
    // Both numerator and denominator divided by e^β / 2.
    let denominator = 1.0 - e * e - 2.0 * e * s;
    let sigma = (1.0 + e * e - 2.0 * e * c) / denominator;
    let one_minus_sigma = 2.0 * e * (c - s - e) / denominator;
    (sigma, one_minus_sigma)
}

/// `sigma_n` of the mode shape.
pub fn sigma(n: usize) -> f64 {
    sigma_parts(free_free_root(n)).0
}

/// `Y_n(s)`, the n-th flexible free-free mode shape (`n >= 1`) of a beam of length
/// `length`, normalised so that `Y_n(0) = 2` and `integral_0^L Y_n^2 ds = L`.
///
/// With `x = b s` and `β = b_n L` it is evaluated as
/// `Y = e^(x-β) (cos β - sin β - e^-β) / D + (1 + σ) e^-x / 2 + cos x - σ sin x`,
/// `D = 1 - e^-2β - 2 e^-β sin β`, which is algebraically
/// `cosh x - σ sinh x + cos x - σ sin x` but has no exponential larger than 1.
pub fn mode_shape<T: Scalar>(n: usize, s: T, length: T) -> T {
    let beta = free_free_root(n);
    let (sigma, _) = sigma_parts(beta);
    let e = (-beta).exp();
    let (sb, cb) = beta.sin_cos();
    let growing = (cb - sb - e) / (1.0 - e * e - 2.0 * e * sb);
    let x = s * beta / length;
    (x - beta).exp() * growing + (-x).exp() * (0.5 * (1.0 + sigma)) + x.cos() - x.sin() * sigma
}

/// `dY_n/ds`, the slope of the n-th flexible mode shape (for comparison with
/// rotational degrees of freedom); same stable form as [`mode_shape`].
pub fn mode_slope(n: usize, s: f64, length: f64) -> f64 {
    let beta = free_free_root(n);
    let (sigma, _) = sigma_parts(beta);
    let e = (-beta).exp();
    let (sb, cb) = beta.sin_cos();
    let growing = (cb - sb - e) / (1.0 - e * e - 2.0 * e * sb);
    let b = beta / length;
    let x = s * b;
    b * ((x - beta).exp() * growing
        - (-x).exp() * (0.5 * (1.0 + sigma))
        - x.sin()
        - sigma * x.cos())
}

/// `omega_n = (b_n L)^2 sqrt(EI / (rhoA L^4))` in rad/s, flexible mode `n >= 1`.
pub fn natural_frequency(n: usize, length: f64, rho_a: f64, ei: f64) -> f64 {
    let beta = free_free_root(n);
    beta * beta * (ei / (rho_a * length.powi(4))).sqrt()
}

/// The modal mass of every flexible mode with the normalisation of [`mode_shape`]:
/// `integral rhoA Y_n^2 ds = rhoA L`.
pub fn modal_mass(length: f64, rho_a: f64) -> f64 {
    rho_a * length
}

/// The modal stiffness `k_n = m_n omega_n^2` of flexible mode `n >= 1`.
pub fn modal_stiffness(n: usize, length: f64, rho_a: f64, ei: f64) -> f64 {
    let w = natural_frequency(n, length, rho_a, ei);
    modal_mass(length, rho_a) * w * w
}

/// The modal damping `c_n = 2 zeta m_n omega_n` of flexible mode `n >= 1`.
pub fn modal_damping(n: usize, length: f64, rho_a: f64, ei: f64, zeta: f64) -> f64 {
    2.0 * zeta * modal_mass(length, rho_a) * natural_frequency(n, length, rho_a, ei)
}

/// The rigid heave mode's shape: 1 everywhere.
pub fn heave_shape<T: Scalar>(_s: T) -> T {
    T::from(1.0)
}

/// The rigid pitch mode's shape about the reference point `s_ref`: `s - s_ref`
/// (positive nose up when the pitch velocity is positive and `s` grows to the front).
pub fn pitch_shape<T: Scalar>(s: T, s_ref: T) -> T {
    s - s_ref
}

/// The heave mode's modal mass: the beam's mass `rhoA L`.
pub fn heave_mass(length: f64, rho_a: f64) -> f64 {
    rho_a * length
}

/// The pitch mode's modal mass: the uniform beam's inertia about `s_ref`,
/// `rhoA ((L - s_ref)^3 + s_ref^3) / 3` (`rhoA L^3 / 12` about the centre).
pub fn pitch_inertia(length: f64, rho_a: f64, s_ref: f64) -> f64 {
    rho_a * ((length - s_ref).powi(3) + s_ref.powi(3)) / 3.0
}

/// A uniform free-free beam: the analytic modal data in one place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeFreeBeam {
    /// Length `L` (m).
    pub length: f64,
    /// Mass per length `rhoA` (kg/m).
    pub rho_a: f64,
    /// Bending stiffness `EI` (N m^2).
    pub ei: f64,
}

impl FreeFreeBeam {
    pub fn new(length: f64, rho_a: f64, ei: f64) -> Self {
        FreeFreeBeam { length, rho_a, ei }
    }
    /// `omega_n` (rad/s) of flexible mode `n >= 1`.
    pub fn omega(&self, n: usize) -> f64 {
        natural_frequency(n, self.length, self.rho_a, self.ei)
    }
    /// `omega_n / 2 pi` (Hz) of flexible mode `n >= 1`.
    pub fn hertz(&self, n: usize) -> f64 {
        self.omega(n) / (2.0 * PI)
    }
    /// `Y_n(s)` of flexible mode `n >= 1`.
    pub fn shape(&self, n: usize, s: f64) -> f64 {
        mode_shape(n, s, self.length)
    }
    /// `Y_n(s_i)` for flexible modes `1..=modes` (rows) at `points` (columns): the TF
    /// moduli of a beam construct with these points.
    pub fn shapes_at(&self, modes: usize, points: &[f64]) -> Vec<Vec<f64>> {
        (1..=modes)
            .map(|n| points.iter().map(|&s| self.shape(n, s)).collect())
            .collect()
    }
    pub fn mass(&self) -> f64 {
        heave_mass(self.length, self.rho_a)
    }
    pub fn modal_mass(&self) -> f64 {
        modal_mass(self.length, self.rho_a)
    }
    pub fn modal_stiffness(&self, n: usize) -> f64 {
        modal_stiffness(n, self.length, self.rho_a, self.ei)
    }
    pub fn pitch_inertia(&self, s_ref: f64) -> f64 {
        pitch_inertia(self.length, self.rho_a, s_ref)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cached_and_computed_roots_are_identical() {
        for n in 1..=CACHED_ROOTS + 3 {
            assert_eq!(
                free_free_root(n).to_bits(),
                solve_root(n).to_bits(),
                "n = {n}"
            );
        }
    }

    #[test]
    fn sigma_parts_are_consistent() {
        for n in 1..=40 {
            let (sigma, one_minus) = sigma_parts(free_free_root(n));
            assert!((1.0 - sigma - one_minus).abs() < 1e-15, "n = {n}");
        }
    }
}
