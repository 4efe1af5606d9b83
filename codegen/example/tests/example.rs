//! The example crate's model, compiled by `build.rs` through the build-script API, run
//! by the runtime's solver and checked against the closed form of a damped oscillator.

use bgc_codegen_example::msd::MODEL;
use bgc_runtime::solve::{simulate, SolveOptions};
use bgc_runtime::Model;

#[test]
fn the_included_model_is_the_msd_of_the_model_file() {
    let info = MODEL.info();
    assert_eq!(info.name, "msd");
    let names: Vec<&str> = info.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["mass.p", "spring.q"]);
    let params: Vec<&str> = info.parameters.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(params, ["m", "k", "c", "g"]);
    assert_eq!(info.outputs, ["x", "v_mass"]);
}

#[test]
fn simulated_response_matches_the_closed_form() {
    // m x'' + c x' + k x = -m g, x(0) = 0, x'(0) = 0.5 (p(0) = m / 2).
    let k = MODEL.prepare(&[None, Some(80.0), None, None]);
    let (m, ks, c, g) = (k[0], k[1], k[2], k[3]);
    let options = SolveOptions {
        t_end: 2.0,
        rtol: 1e-10,
        atol: 1e-12,
        ..SolveOptions::default()
    };
    let sim = simulate(&MODEL, &k, &options).expect("the run starts");
    assert!(sim.failure.is_none(), "{:?}", sim.failure);
    let (wn, zeta) = ((ks / m).sqrt(), c / (2.0 * (ks * m).sqrt()));
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let x_inf = -m * g / ks;
    let (x0, v0) = (0.0 - x_inf, 0.5);
    let x = |t: f64| {
        let a = x0;
        let b = (v0 + zeta * wn * x0) / wd;
        x_inf + (-zeta * wn * t).exp() * (a * (wd * t).cos() + b * (wd * t).sin())
    };
    let mut worst: f64 = 0.0;
    for (t, y) in sim.times.iter().zip(&sim.outputs) {
        worst = worst.max((y[0] - x(*t)).abs());
    }
    assert!(
        worst < 1e-6,
        "largest deviation from the closed form: {worst}"
    );
    assert!(sim.times.len() > 100);
}
