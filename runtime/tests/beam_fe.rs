//! The finite-element free-free beam against the analytic modal expansion: rigid modes
//! at zero, frequencies converging at the h^4 rate of cubic Hermite elements with a
//! consistent mass matrix, shapes agreeing pointwise; and section properties.

use bgc_runtime::beam::fe::{assemble, free_free_modes, Density, Section, G};
use bgc_runtime::beam::{mode_shape, natural_frequency, pitch_shape};

const L: f64 = 5.283;
const RHO_A: f64 = 255.516;
const EI: f64 = 5.519e5;

#[test]
fn element_mass_and_stiffness_are_exact_for_rigid_motion() {
    let (k, m) = assemble(7, L, RHO_A, EI);
    let n = k.nrows();
    // Heave: w = 1, theta = 0; pitch about s = 0: w = s, theta = 1.
    let heave = nalgebra::DVector::from_fn(n, |i, _| if i % 2 == 0 { 1.0 } else { 0.0 });
    let h = L / 7.0;
    let pitch =
        nalgebra::DVector::from_fn(n, |i, _| if i % 2 == 0 { (i / 2) as f64 * h } else { 1.0 });
    assert!((&k * &heave).norm() < 1e-9 * EI);
    assert!((&k * &pitch).norm() < 1e-9 * EI);
    // Total mass and inertia about the rear end.
    let mass = heave.dot(&(&m * &heave));
    let inertia = pitch.dot(&(&m * &pitch));
    assert!((mass - RHO_A * L).abs() < 1e-10 * mass);
    assert!((inertia - RHO_A * L.powi(3) / 3.0).abs() < 1e-10 * inertia);
}

#[test]
fn rigid_modes_come_out_near_zero_and_span_heave_and_pitch() {
    let fe = free_free_modes(L, RHO_A, EI, 40).unwrap();
    let w1 = natural_frequency(1, L, RHO_A, EI);
    for i in 0..2 {
        assert!(
            fe.omega(i).abs() < 1e-4 * w1,
            "rigid mode {i}: {}",
            fe.omega(i)
        );
        // Displacement affine in s: interior points on the line through the ends.
        let a = fe.displacement(i, 0.0);
        let b = fe.displacement(i, L);
        for j in 1..10 {
            let s = j as f64 * L / 10.0;
            let line = a + (b - a) * s / L;
            assert!(
                (fe.displacement(i, s) - line).abs() < 1e-6,
                "rigid mode {i} not affine"
            );
        }
    }
    assert!(fe.omega(2) > 0.9 * w1);
}

#[test]
fn frequencies_converge_at_the_fourth_order() {
    // Relative frequency errors for 8, 16, 32, 64 elements; the observed order
    // log2(e_h / e_{h/2}) must be ~4 (measured 16->32->64: 3.98/3.99, 3.97/3.99, 3.96/3.99 for modes 1-3 once the mode
    // is resolved by a few elements).
    let counts = [8usize, 16, 32, 64];
    for n in 1..=3 {
        let exact = natural_frequency(n, L, RHO_A, EI);
        let errors: Vec<f64> = counts
            .iter()
            .map(|&ne| {
                let fe = free_free_modes(L, RHO_A, EI, ne).unwrap();
                (fe.flexible_omega(n) - exact) / exact
            })
            .collect();
        // Consistent mass: FE frequencies are upper bounds (Rayleigh-Ritz).
        assert!(errors.iter().all(|&e| e > 0.0), "mode {n}: {errors:?}");
        for w in errors.windows(2).skip(1) {
            let rate = (w[0] / w[1]).log2();
            eprintln!("mode {n}: rate {rate:.4}, errors {errors:?}");
            assert!(
                (rate - 4.0).abs() < 0.15,
                "mode {n}: rate {rate}, errors {errors:?}"
            );
        }
        assert!(errors[3] < 1e-6, "mode {n}: {errors:?}");
    }
}

#[test]
fn shapes_agree_with_the_analytic_ones_at_points() {
    let fe = free_free_modes(L, RHO_A, EI, 48).unwrap();
    for n in 1..=4 {
        let mut worst: f64 = 0.0;
        for j in 0..=37 {
            let s = j as f64 * L / 37.0;
            worst = worst.max((fe.flexible_shape(n, s) - mode_shape(n, s, L)).abs());
        }
        assert!(worst < 1e-4, "mode {n}: max |Y_fe - Y| = {worst}");
    }
    // Normalisation carried through: Y(0) = 2.
    assert!((fe.flexible_shape(1, 0.0) - 2.0).abs() < 1e-5);
    // A deliberately wrong comparison must fail: mode 2 is not mode 1.
    assert!((fe.flexible_shape(2, 1.0) - mode_shape(1, 1.0, L)).abs() > 0.1);
    let _ = pitch_shape(0.0, 0.0);
}

#[test]
fn sections_and_densities() {
    // The thesis's Sterling rail: 0.162 x 0.2604 box, 0.0508 wall.
    let p = Section::Box {
        width: 0.162,
        height: 0.2604,
        wall: 0.0508,
    }
    .properties()
    .unwrap();
    let inner = (0.162 - 0.1016) * (0.2604 - 0.1016);
    assert!((p.area - (0.162 * 0.2604 - inner)).abs() < 1e-15);
    assert!(
        (p.i_about_horizontal - 2.18e-4).abs() < 0.005e-4,
        "{}",
        p.i_about_horizontal
    );
    let iv = (0.2604 * 0.162f64.powi(3) - 0.1588 * 0.0604f64.powi(3)) / 12.0;
    assert!((p.i_about_vertical.unwrap() - iv).abs() < 1e-15);
    // A box whose wall meets in the middle is the solid rectangle.
    let solid = Section::Rectangle {
        width: 0.1,
        height: 0.3,
    }
    .properties()
    .unwrap();
    assert!((solid.i_about_horizontal - 0.1 * 0.027 / 12.0).abs() < 1e-15);
    assert!((solid.i_about_vertical.unwrap() - 0.3 * 0.001 / 12.0).abs() < 1e-15);
    assert!(Section::Box {
        width: 0.1,
        height: 0.3,
        wall: 0.05
    }
    .properties()
    .is_err());
    assert!(Section::Rectangle {
        width: -1.0,
        height: 0.3
    }
    .properties()
    .is_err());
    let given = Section::Given {
        area: 0.03,
        inertia: 2e-4,
    }
    .properties()
    .unwrap();
    assert_eq!(given.i_about_vertical, None);
    // Weight density 76812.3 N/m^3 is 7830 kg/m^3.
    assert!((Density::Weight(76812.3).mass_density() - 7830.0).abs() < 0.01);
    assert_eq!(Density::Mass(7830.0).mass_density(), 7830.0);
    assert_eq!(G, 9.81);
}

#[test]
fn bad_inputs_are_errors() {
    assert!(free_free_modes(L, RHO_A, EI, 0).is_err());
    assert!(free_free_modes(-1.0, RHO_A, EI, 4).is_err());
    assert!(free_free_modes(L, f64::NAN, EI, 4).is_err());
}
