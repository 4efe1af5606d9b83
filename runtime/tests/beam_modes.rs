//! The analytic free-free beam modes: roots, shapes, normalisation, orthogonality and
//! exact derivatives. Reference values were computed independently with mpmath at 60
//! (roots) and 400 (shapes) significant digits from the textbook formulas.

// The reference values are kept as mpmath printed them.
#![allow(clippy::excessive_precision)]

use bgc_runtime::beam::{
    free_free_root, heave_mass, modal_stiffness, mode_shape, mode_slope, natural_frequency,
    pitch_inertia, pitch_shape, FreeFreeBeam,
};
use bgc_runtime::Dual;
use std::f64::consts::PI;

/// Composite Simpson on `[0, L]` with `m` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, length: f64, m: usize) -> f64 {
    let h = length / m as f64;
    let mut sum = f(0.0) + f(length);
    for i in 1..m {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * f(i as f64 * h);
    }
    sum * h / 3.0
}

#[test]
fn roots_match_the_spec_and_high_precision_values() {
    // The spec's 10-digit values.
    let spec = [4.730040745, 7.853204624, 10.995607838, 14.137165491];
    for (i, &v) in spec.iter().enumerate() {
        assert!((free_free_root(i + 1) - v).abs() < 6e-10, "n = {}", i + 1);
    }
    // mpmath, 60 digits, rounded to 25.
    let exact = [
        (1, 4.730040744862704026024048),
        (2, 7.853204624095837556477067),
        (3, 10.99560783800167090666903),
        (4, 14.13716549125746417710592),
        (5, 17.27875965739948143809107),
        (6, 20.42035224562606109093641),
        (10, 32.9867228626928195615472),
        (20, 64.40264939859076138848419),
        (50, 158.6504290062845585423635),
        (100, 315.7300616857742204654957),
        (250, 786.9689597242432062348922),
        (1000, 3143.163449916588135081875),
    ];
    for (n, v) in exact {
        let x = free_free_root(n);
        let rel = (x - v).abs() / v;
        assert!(
            rel <= 2.0 * f64::EPSILON,
            "n = {n}: {x} vs {v} (rel {rel:e})"
        );
    }
}

#[test]
fn roots_approach_the_asymptote() {
    // |b_n L - (2n+1) pi/2| ~ 2 e^-(b_n L): exponentially small, alternating in sign.
    for n in 1..=12 {
        let x = free_free_root(n);
        let asymptote = (2 * n + 1) as f64 * PI / 2.0;
        let gap = x - asymptote;
        let predicted = 2.0 * (-asymptote).exp();
        assert!(
            (gap.abs() - predicted).abs() <= 0.05 * predicted + 4.0 * f64::EPSILON * x,
            "n = {n}: gap {gap:e}, predicted {predicted:e}"
        );
        let expected_sign = if n % 2 == 1 { 1.0 } else { -1.0 };
        if predicted > 1e-13 * x {
            assert_eq!(gap.signum(), expected_sign, "n = {n}");
        }
    }
    for n in [200, 1000, 100_000] {
        let asymptote = (2 * n + 1) as f64 * PI / 2.0;
        assert!((free_free_root(n) - asymptote).abs() <= 2.0 * f64::EPSILON * asymptote);
    }
}

#[test]
fn shapes_match_high_precision_values() {
    let length = 5.283;
    let exact = [
        (1, 0.3, -0.54400875429164147515),
        (1, 0.77, -0.045883359840752552977),
        (2, 0.3, -1.3240237741005542157),
        (2, 0.77, 1.0444700573902690683),
        (3, 0.3, -0.79386221556904037999),
        (3, 0.77, -1.3131852357378901508),
        (30, 0.3, -0.43701602444849300847),
        (30, 0.77, 0.95178342398385476793),
        (100, 0.3, 0.4370160244488210708),
        (100, 0.77, 0.58196918705061020046),
    ];
    for (n, r, v) in exact {
        let y = mode_shape(n, r * length, length);
        // Absolute error relative to the amplitude 2; the argument b s carries the
        // rounding of r * length and of b_n L, i.e. ~ b_n L * eps.
        let tol = 8.0 * f64::EPSILON * free_free_root(n);
        assert!((y - v).abs() < tol, "n = {n}, s/L = {r}: {y} vs {v}");
    }
}

#[test]
fn shapes_are_two_at_the_ends() {
    let length = 2.5;
    for n in 1..=300 {
        let y0 = mode_shape(n, 0.0, length);
        let y_l = mode_shape(n, length, length);
        let sign = if n % 2 == 1 { 1.0 } else { -1.0 };
        assert!((y0 - 2.0).abs() < 1e-13, "n = {n}: Y(0) = {y0}");
        assert!((y_l - 2.0 * sign).abs() < 1e-12, "n = {n}: Y(L) = {y_l}");
        assert!(y0.is_finite() && y_l.is_finite());
    }
}

#[test]
fn shapes_are_orthonormal_and_orthogonal_to_the_rigid_modes() {
    let length = 5.283;
    let m = 20_000;
    let modes = 8;
    for i in 1..=modes {
        for j in i..=modes {
            let g = simpson(
                |s| mode_shape(i, s, length) * mode_shape(j, s, length),
                length,
                m,
            ) / length;
            let expected = if i == j { 1.0 } else { 0.0 };
            assert!((g - expected).abs() < 1e-9, "<Y{i}, Y{j}>/L = {g}");
        }
        // Free-free modes carry no net force and no net moment about any point.
        let heave = simpson(|s| mode_shape(i, s, length), length, m) / length;
        let pitch = simpson(
            |s| mode_shape(i, s, length) * pitch_shape(s, 0.3 * length),
            length,
            m,
        ) / length;
        assert!(heave.abs() < 1e-9, "<Y{i}, 1>/L = {heave}");
        assert!(pitch.abs() < 1e-9, "<Y{i}, s - s_ref>/L = {pitch}");
    }
}

#[test]
fn shapes_satisfy_the_beam_equation_weakly() {
    // Rayleigh quotient: EI integral Y''^2 / (rhoA integral Y^2) = omega_n^2 for an
    // exact mode. Y'' is a central difference of the analytic slope, so this also
    // checks mode_slope against mode_shape's frequency.
    let (length, rho_a, ei) = (5.283, 255.516, 5.519e5);
    for n in 1..=4 {
        let h = 1e-5 * length;
        let curvature = |s: f64| {
            let a = (s - h).max(0.0);
            let b = (s + h).min(length);
            (mode_slope(n, b, length) - mode_slope(n, a, length)) / (b - a)
        };
        let num = ei * simpson(|s| curvature(s).powi(2), length, 4000);
        let den = rho_a * simpson(|s| mode_shape(n, s, length).powi(2), length, 4000);
        let w = natural_frequency(n, length, rho_a, ei);
        assert!(
            ((num / den).sqrt() / w - 1.0).abs() < 1e-6,
            "n = {n}: Rayleigh {} vs {w}",
            (num / den).sqrt()
        );
    }
}

#[test]
fn dual_derivatives_match_finite_differences() {
    let length = 5.283;
    for n in 1..=5 {
        for &s in &[0.0, 0.7, 2.0, 3.9, 5.283] {
            // d/ds
            let d = mode_shape(n, Dual::variable(s), Dual::from(length)).d;
            let h = 1e-6;
            let fd = (mode_shape(n, s + h, length) - mode_shape(n, s - h, length)) / (2.0 * h);
            assert!(
                (d - fd).abs() < 1e-6 * fd.abs().max(1.0),
                "n={n} s={s}: {d} vs {fd}"
            );
            assert!((d - mode_slope(n, s, length)).abs() < 1e-12 * d.abs().max(1.0));
            // d/dL
            let d = mode_shape(n, Dual::from(s), Dual::variable(length)).d;
            let fd = (mode_shape(n, s, length + h) - mode_shape(n, s, length - h)) / (2.0 * h);
            assert!(
                (d - fd).abs() < 1e-6 * fd.abs().max(1.0),
                "n={n} s={s}: {d} vs {fd}"
            );
        }
    }
}

#[test]
fn model_one_frequencies_and_rigid_properties() {
    // Model 1 of the spec: 5.93, 16.34, 32.04 Hz; rigid 1349.9 kg and 3139.6 kg m^2.
    let beam = FreeFreeBeam::new(5.283, 255.516, 5.519e5);
    let hz = [5.93, 16.34, 32.04];
    for (i, &f) in hz.iter().enumerate() {
        assert!(
            (beam.hertz(i + 1) - f).abs() < 0.005,
            "mode {}: {}",
            i + 1,
            beam.hertz(i + 1)
        );
    }
    assert!((heave_mass(5.283, 255.516) - 1349.9).abs() < 0.05);
    assert!((pitch_inertia(5.283, 255.516, 5.283 / 2.0) - 3139.6).abs() < 0.05);
    // Inertia about an end: rhoA L^3 / 3.
    let end = pitch_inertia(5.283, 255.516, 0.0);
    assert!((end - 255.516 * 5.283f64.powi(3) / 3.0).abs() < 1e-9 * end);
    let table = beam.shapes_at(3, &[0.0, 1.0265, 5.283]);
    assert_eq!(table.len(), 3);
    assert_eq!(table[1][1], mode_shape(2, 1.0265, 5.283));
    assert!((table[2][2] - 2.0).abs() < 1e-12 && (table[1][2] + 2.0).abs() < 1e-12);
    let k = modal_stiffness(2, 5.283, 255.516, 5.519e5);
    assert!((k - beam.modal_mass() * beam.omega(2).powi(2)).abs() < 1e-9 * k);
}
