//! Static equilibrium against closed forms, and the error when there is none.

mod solve_models;

use bgc_runtime::equilibrium::{equilibrium, EquilibriumOptions};
use bgc_runtime::solve::{initial_state, Initial, SolveError};
use bgc_runtime::Model;
use solve_models::*;

#[test]
fn mass_on_a_spring_under_gravity_rests_at_m_g_c() {
    let (m, c, g) = (250.0, 1e-5, 9.81);
    let model = hanging(m, c, g);
    let k = model.prepare(&[]);
    // Start from a moving, unloaded state: the momentum must come out 0.
    let eq = equilibrium(&model, &k, &[3.0, 0.0], &EquilibriumOptions::default()).unwrap();
    assert_eq!(eq.x[0], 0.0);
    let q = m * g * c;
    assert!((eq.x[1] - q).abs() < 1e-12 * q, "q = {} vs {q}", eq.x[1]);
    // Linear: Levenberg-Marquardt with small damping is Newton, one or two steps.
    assert!(eq.iterations <= 3, "{} iterations", eq.iterations);
    assert!(eq.scaled_residual <= 1e-9);
    // A parameter override moves it (nothing is baked in).
    let k2 = model.prepare(&[Some(2.0 * m), None, None]);
    let eq2 = equilibrium(&model, &k2, &[0.0, 0.0], &EquilibriumOptions::default()).unwrap();
    assert!((eq2.x[1] - 2.0 * q).abs() < 1e-12 * q);
}

#[test]
fn two_masses_in_series_least_squares_over_all_derivatives() {
    let (m1, m2, c1, c2, g) = (2.0, 3.0, 0.01, 0.02, 9.81);
    let model = chain(m1, m2, c1, c2, g);
    let k = model.prepare(&[]);
    let eq = equilibrium(&model, &k, &[0.0; 4], &EquilibriumOptions::default()).unwrap();
    let q1 = (m1 + m2) * g * c1;
    let q2 = m2 * g * c2;
    assert_eq!(&eq.x[..2], &[0.0, 0.0]);
    assert!((eq.x[2] - q1).abs() < 1e-12 * q1, "{} vs {q1}", eq.x[2]);
    assert!((eq.x[3] - q2).abs() < 1e-12 * q2, "{} vs {q2}", eq.x[3]);
    let mut dx = [0.0; 4];
    model.derivatives(0.0, &eq.x, &k, &mut dx);
    assert!(dx.iter().all(|d| d.abs() < 1e-9 * (m1 + m2) * g), "{dx:?}");
}

#[test]
fn a_spring_that_cannot_carry_the_weight_is_a_clear_error() {
    // The spring force saturates at 5 N, the weight is 9.81 N.
    let (m, fmax, q0, g) = (1.0, 5.0, 0.1, 9.81);
    let model = saturating(m, fmax, q0, g);
    let k = model.prepare(&[]);
    let err = equilibrium(&model, &k, &[0.0, 0.0], &EquilibriumOptions::default()).unwrap_err();
    assert_eq!(err.worst_state.as_deref(), Some("mass.p"));
    // What is left unbalanced is at least the weight minus the strongest spring force.
    assert!(
        err.residual_norm >= 0.99 * (m * g - fmax),
        "{}",
        err.residual_norm
    );
    let text = err.to_string();
    eprintln!("{text}");
    assert!(
        text.contains("mass.p") && text.contains("residual norm"),
        "{text}"
    );
    // Through the run options it is an error before any integration.
    match initial_state(&model, &k, &Initial::Equilibrium) {
        Err(SolveError::Equilibrium(e)) => assert_eq!(e.worst_state, err.worst_state),
        other => panic!("expected an equilibrium error, got {other:?}"),
    }
    // With a spring strong enough, the same model has its equilibrium at
    // q = q0 atanh(m g / Fmax).
    let k = model.prepare(&[None, Some(20.0), None, None]);
    let eq = equilibrium(&model, &k, &[0.0, 0.0], &EquilibriumOptions::default()).unwrap();
    let q = q0 * (m * g / 20.0_f64).atanh();
    assert!((eq.x[1] - q).abs() < 1e-9 * q, "{} vs {q}", eq.x[1]);
}

#[test]
fn a_contact_starting_exactly_on_its_kink_still_finds_the_rest_point() {
    // At q = 0 the contact force and its derivative are zero: a pure gradient method
    // would never move q.
    let (m, c, g) = (1000.0, 1e-6, 9.81);
    let model = contact(m, c, g);
    let k = model.prepare(&[]);
    check_jacobian(&model, &k, 0.0, &[0.0, 1e-3]);
    let eq = equilibrium(&model, &k, &[0.0, 0.0], &EquilibriumOptions::default()).unwrap();
    let q = m * g * c;
    assert!((eq.x[1] - q).abs() < 1e-9 * q, "{} vs {q}", eq.x[1]);
}

#[test]
fn no_displacements_and_not_at_rest_is_an_error_naming_the_state() {
    // x' = x^2 at x = 1 has nothing to adjust (both states are integrators).
    let model = blowup();
    let k = model.prepare(&[]);
    let err = equilibrium(&model, &k, &[1.0, 1.0], &EquilibriumOptions::default()).unwrap_err();
    assert!(err.message.contains("no displacement"), "{}", err.message);
    assert!(err.worst_state.is_some());
}
