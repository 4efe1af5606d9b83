//! The solver against closed forms: trajectories, bond activity and work, power
//! balance, stiffness, failures.

mod solve_models;

use std::f64::consts::PI;

use bgc_runtime::solve::{simulate, Initial, Method, Output, Simulation, SolveError, SolveOptions};
use bgc_runtime::Model;
use solve_models::*;

const METHODS: [Method; 4] = [
    Method::Tsit45,
    Method::Bdf,
    Method::Esdirk34,
    Method::TrBdf2,
];

fn run(model: &dyn Model, o: &SolveOptions) -> Simulation {
    let k = model.prepare(&[]);
    let sim = simulate(model, &k, o).expect("valid options");
    assert!(
        sim.failure.is_none(),
        "{} with {:?}: {}",
        model.info().name,
        o.method,
        sim.failure.as_ref().unwrap()
    );
    sim
}

fn opts(method: Method, rtol: f64, t_end: f64) -> SolveOptions {
    SolveOptions {
        method,
        rtol,
        atol: rtol * 1e-3,
        t_end,
        output: Output::Grid(t_end / 200.0),
        ..SolveOptions::default()
    }
}

#[test]
fn hand_written_jacobians_are_exact() {
    let models: Vec<(TestModel, Vec<f64>)> = vec![
        (oscillator(2.0, 0.125, 0.3), vec![0.2, -0.1]),
        (damped(1.0, 0.25, 0.4, 1.0), vec![0.3, 0.7]),
        (driven(1.5, 0.2, 2.0, 3.0), vec![-0.4, 0.2]),
        (stiff(1e3), vec![0.6, -0.2]),
        (blowup(), vec![0.4, 1.7]),
        (hanging(250.0, 1e-5, 9.81), vec![1.0, 0.02]),
        (chain(2.0, 3.0, 0.1, 0.2, 9.81), vec![0.1, -0.3, 4.0, 6.0]),
        (saturating(1.0, 5.0, 0.1, 9.81), vec![0.2, 0.05]),
    ];
    for (m, x) in &models {
        let k = m.prepare(&[]);
        check_jacobian(m, &k, 0.7, x);
    }
}

/// Largest error of a run against `exact(t) -> state`, per state scaled by `scale`.
fn max_error(sim: &Simulation, exact: impl Fn(f64) -> Vec<f64>, scale: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for (t, x) in sim.times.iter().zip(&sim.states) {
        let e = exact(*t);
        for i in 0..x.len() {
            worst = worst.max((x[i] - e[i]).abs() / scale[i]);
        }
    }
    worst
}

/// The global error a method may make over a few periods at tolerance `rtol`. With
/// per-step error control a method of order `p` makes a global error of order
/// `rtol^(p/(p+1))`; the explicit 5(4) pair and variable-order BDF stay near `rtol`
/// itself, the low-order SDIRKs do not (ESDIRK34 p = 3, TR-BDF2 p = 2).
fn error_bound(method: Method, rtol: f64) -> f64 {
    match method {
        Method::Tsit45 => 10.0 * rtol,
        Method::Bdf => 100.0 * rtol,
        Method::Esdirk34 => 10.0 * rtol.powf(0.75),
        Method::TrBdf2 => 10.0 * rtol.powf(2.0 / 3.0),
    }
}

#[test]
fn harmonic_oscillator_matches_the_closed_form_with_every_method() {
    let (m, c, q): (f64, f64, f64) = (2.0, 0.125, 0.3);
    let w = 1.0 / (m * c).sqrt();
    let model = oscillator(m, c, q);
    let exact = |t: f64| vec![-m * w * q * (w * t).sin(), q * (w * t).cos()];
    let t_end = 3.0 * 2.0 * PI / w;
    for method in METHODS {
        let mut previous = f64::INFINITY;
        for rtol in [1e-6, 1e-9] {
            let sim = run(&model, &opts(method, rtol, t_end));
            let err = max_error(&sim, exact, &[m * w * q, q]);
            eprintln!(
                "oscillator {method:?} rtol {rtol:e}: error {err:.3e}, {:?}",
                sim.stats
            );
            let bound = error_bound(method, rtol);
            assert!(err < bound, "{method:?} rtol {rtol}: error {err} > {bound}");
            // Tighter tolerance, smaller error: the error is the solver's, not a model's.
            assert!(err < previous, "{method:?}: error did not fall with rtol");
            previous = err;
            assert_eq!(*sim.times.last().unwrap(), t_end);
            for (x, y) in sim.states.iter().zip(&sim.outputs) {
                assert_eq!(y[0], x[0] + x[1], "outputs belong to their sample");
            }
        }
    }
}

#[test]
fn damped_oscillator_matches_the_closed_form_and_dissipates_its_energy() {
    let (m, c, r, q): (f64, f64, f64, f64) = (1.0, 0.25, 0.4, 1.0);
    let w0 = 1.0 / (m * c).sqrt();
    let alpha = r / (2.0 * m);
    let wd = (w0 * w0 - alpha * alpha).sqrt();
    let exact = |t: f64| {
        let decay = (-alpha * t).exp();
        vec![
            -m * q * w0 * w0 / wd * decay * (wd * t).sin(),
            q * decay * ((wd * t).cos() + alpha / wd * (wd * t).sin()),
        ]
    };
    let model = damped(m, c, r, q);
    let energy = |x: &[f64]| x[0] * x[0] / (2.0 * m) + x[1] * x[1] / (2.0 * c);
    for method in METHODS {
        let rtol = 1e-9;
        let sim = run(&model, &opts(method, rtol, 10.0));
        let err = max_error(&sim, exact, &[m * q * w0, q]);
        eprintln!("damped {method:?}: error {err:.3e}, {:?}", sim.stats);
        assert!(err < error_bound(method, rtol), "{method:?}: error {err}");
        // What the damper took is what the mass and spring lost.
        let lost = energy(&exact(0.0)) - energy(&exact(10.0));
        let dissipated = sim.measurement.work[2];
        assert!(
            (dissipated - lost).abs() < 1e-6 * lost,
            "{method:?}: damper work {dissipated} vs energy lost {lost}"
        );
        // Into a resistor power only ever flows one way: activity = work.
        assert!((sim.measurement.activity[2] - dissipated).abs() < 1e-6 * lost);
    }
}

#[test]
fn activity_of_the_spring_bond_is_the_closed_form_integral() {
    // Power on the spring bond: e f = (q/C)(p/m) = -(w Q^2 / C) sin(wt) cos(wt), so over
    // any window of k half periods the activity is k Q^2 / C, and the work is the change
    // of the spring's energy.
    let (m, c, q): (f64, f64, f64) = (2.0, 0.125, 0.3);
    let w = 1.0 / (m * c).sqrt();
    let half = PI / w;
    let from = 0.3;
    let to = from + 3.0 * half;
    let model = oscillator(m, c, q);
    let expected = 3.0 * q * q / c;
    let spring = |t: f64| (q * (w * t).cos()).powi(2) / (2.0 * c);
    for method in METHODS {
        let o = SolveOptions {
            window: Some((from, to)),
            t_end: to + 0.5,
            // Deliberately coarse samples: activity must not come from them.
            output: Output::Grid(0.7),
            ..opts(method, 1e-9, 1.0)
        };
        let sim = run(&model, &o);
        let me = &sim.measurement;
        assert_eq!((me.t_from, me.t_to), (from, to));
        let a = me.activity[1];
        eprintln!("activity {method:?}: {a} vs {expected}");
        assert!(
            (a - expected).abs() < 1e-6 * expected,
            "{method:?}: {a} vs {expected}"
        );
        // The mass bond carries the same power with the opposite sign.
        assert!((me.activity[0] - expected).abs() < 1e-6 * expected);
        let dw = spring(to) - spring(from);
        assert!(
            (me.work[1] - dw).abs() < 1e-6 * expected,
            "{method:?}: work {}",
            me.work[1]
        );
        assert!((me.work[0] + me.work[1]).abs() < 1e-6 * expected);
        assert!((me.stored_energy_change[1] - dw).abs() < 1e-6 * expected);
    }
    // The whole run: two periods are four half periods.
    let sim = run(&model, &opts(Method::Bdf, 1e-9, 4.0 * half));
    let a = sim.measurement.activity[1];
    assert!((a - 4.0 * q * q / c).abs() < 1e-6 * a, "whole run: {a}");
    assert_eq!(
        (sim.measurement.t_from, sim.measurement.t_to),
        (0.0, 4.0 * half)
    );
}

#[test]
fn power_balance_of_a_lossless_model_closes_to_solver_tolerance() {
    let model = driven(1.5, 0.2, 2.0, 3.0);
    for method in METHODS {
        for rtol in [1e-6, 1e-9] {
            let o = SolveOptions {
                window: Some((1.0, 7.0)),
                ..opts(method, rtol, 8.0)
            };
            let sim = run(&model, &o);
            let me = &sim.measurement;
            let stored: f64 = me.stored_energy_change.iter().sum();
            let source = me.work[0];
            let scale = me.activity.iter().cloned().fold(0.0, f64::max);
            let residual = (source - stored).abs() / scale;
            eprintln!("balance {method:?} rtol {rtol:e}: residual {residual:.3e}");
            assert!(
                residual < 100.0 * rtol,
                "{method:?} rtol {rtol}: residual {residual}"
            );
            // Each storage bond's work is its own element's energy change.
            for (bond, state) in [(1, 0), (2, 1)] {
                let d = (me.work[bond] - me.stored_energy_change[state]).abs() / scale;
                assert!(d < 100.0 * rtol, "{method:?}: bond {bond} off by {d}");
            }
        }
    }
}

#[test]
fn stiff_linear_system_takes_few_steps_with_the_implicit_methods() {
    let lambda = 1e6;
    let model = stiff(lambda);
    let exact = |t: f64| {
        let (a, b) = ((-t).exp(), (-lambda * t).exp());
        vec![0.5 * (a + b), 0.5 * (a - b)]
    };
    // An explicit method needs ~3e6 steps here (stability bound h < 3.3 / 1e6 over 10 s).
    for (method, budget) in [
        (Method::Bdf, 600),
        (Method::Esdirk34, 600),
        (Method::TrBdf2, 3000),
    ] {
        let o = SolveOptions {
            atol: 1e-10,
            ..opts(method, 1e-7, 10.0)
        };
        let sim = run(&model, &o);
        let err = max_error(&sim, exact, &[1.0, 1.0]);
        eprintln!("stiff {method:?}: error {err:.3e}, {:?}", sim.stats);
        assert!(
            sim.stats.steps < budget,
            "{method:?}: {} steps",
            sim.stats.steps
        );
        assert!(
            sim.stats.jacobian_evals > 0,
            "{method:?} used the exact Jacobian"
        );
        assert!(err < 1e-4, "{method:?}: error {err}");
    }
    // The explicit method is held back by the fast eigenvalue: it runs out of steps,
    // and says so with what it computed so far.
    let o = SolveOptions {
        max_steps: 20_000,
        ..opts(Method::Tsit45, 1e-7, 10.0)
    };
    let k = model.prepare(&[]);
    let sim = simulate(&model, &k, &o).unwrap();
    let failure = sim
        .failure
        .as_ref()
        .expect("the explicit method must give up");
    assert!(
        failure.message.contains("20000 steps"),
        "{}",
        failure.message
    );
    assert!(failure.time > 0.0 && failure.time < 10.0);
    assert!(matches!(
        failure.state_name.as_deref(),
        Some("a") | Some("b")
    ));
    assert_eq!(*sim.times.last().unwrap(), failure.time);
    assert!(sim.times.len() > 2);
    assert!(max_error(&sim, exact, &[1.0, 1.0]) < 1e-4);
}

#[test]
fn blow_up_in_finite_time_reports_the_time_and_the_state_and_keeps_the_samples() {
    let model = blowup();
    let k = model.prepare(&[]);
    for method in METHODS {
        let o = SolveOptions {
            output: Output::Grid(0.01),
            ..opts(method, 1e-8, 10.0)
        };
        let sim = simulate(&model, &k, &o).unwrap();
        let f = sim
            .failure
            .as_ref()
            .expect("x' = x^2 from 1 cannot pass t = 1");
        eprintln!("blowup {method:?}: {f} after {:?}", sim.stats);
        assert_eq!(f.state_name.as_deref(), Some("x"));
        assert_eq!(f.state, Some(1));
        // The numerical solution may outlive the exact one by its own error.
        assert!(
            f.time > 0.99 && f.time < 1.0 + 1e-6,
            "{method:?}: {}",
            f.time
        );
        // Everything up to the failure is there, and right.
        assert!(
            sim.times.len() >= 100,
            "{method:?}: {} samples",
            sim.times.len()
        );
        assert_eq!(*sim.times.last().unwrap(), f.time);
        for (t, x) in sim.times.iter().zip(&sim.states) {
            assert!(*t <= f.time);
            if *t <= 0.9 {
                let exact = 1.0 / (1.0 - t);
                assert!(
                    (x[1] - exact).abs() < 1e-4 * exact,
                    "{method:?} t {t}: {}",
                    x[1]
                );
                assert!(
                    (x[0] - (-t).exp()).abs() < 1e-6,
                    "{method:?} t {t}: {}",
                    x[0]
                );
            }
        }
    }
}

#[test]
fn samples_every_step_or_on_the_grid() {
    let model = oscillator(2.0, 0.125, 0.3);
    let o = SolveOptions {
        output: Output::EveryStep,
        ..opts(Method::Tsit45, 1e-6, 2.0)
    };
    let sim = run(&model, &o);
    assert_eq!(sim.times.len(), sim.stats.steps + 1);
    assert!(sim.times.windows(2).all(|w| w[0] < w[1]));
    assert_eq!((sim.times[0], *sim.times.last().unwrap()), (0.0, 2.0));

    let o = SolveOptions {
        output: Output::Grid(0.3),
        ..opts(Method::Bdf, 1e-6, 2.0)
    };
    let sim = run(&model, &o);
    let expected: Vec<f64> = (0..7).map(|i| i as f64 * 0.3).chain([2.0]).collect();
    assert_eq!(sim.times, expected);
    assert_eq!(sim.states.len(), 8);
    assert!(sim.stats.rhs_evals > 0 && sim.stats.power_evals > 0);
}

#[test]
fn equilibrium_start_stays_at_rest() {
    let (m, c, g) = (250.0, 1e-5, 9.81);
    let model = hanging(m, c, g);
    let o = SolveOptions {
        initial: Initial::Equilibrium,
        ..opts(Method::Bdf, 1e-8, 1.0)
    };
    let sim = run(&model, &o);
    for x in &sim.states {
        assert!(x[0].abs() < 1e-9 * m, "p = {}", x[0]);
        assert!((x[1] - m * g * c).abs() < 1e-8 * m * g * c, "q = {}", x[1]);
    }
    // From the unloaded spring instead, it oscillates about the same point.
    let sim = run(&model, &opts(Method::Bdf, 1e-8, 1.0));
    let qmax = sim.states.iter().map(|x| x[1]).fold(0.0, f64::max);
    assert!((qmax - 2.0 * m * g * c).abs() < 1e-4 * m * g * c, "{qmax}");
}

#[test]
fn invalid_options_are_errors_not_runs() {
    let model = oscillator(2.0, 0.125, 0.3);
    let k = model.prepare(&[]);
    let bad = [
        SolveOptions {
            t_end: 0.0,
            ..SolveOptions::default()
        },
        SolveOptions {
            rtol: -1.0,
            ..SolveOptions::default()
        },
        SolveOptions {
            output: Output::Grid(0.0),
            ..SolveOptions::default()
        },
        SolveOptions {
            window: Some((0.5, 0.2)),
            ..SolveOptions::default()
        },
        SolveOptions {
            window: Some((0.0, 2.0)),
            t_end: 1.0,
            ..SolveOptions::default()
        },
        SolveOptions {
            initial: Initial::Given(vec![1.0]),
            ..SolveOptions::default()
        },
    ];
    for o in &bad {
        match simulate(&model, &k, o) {
            Err(SolveError::InvalidOptions(m)) => assert!(!m.is_empty()),
            other => panic!("{o:?} gave {other:?}"),
        }
    }
    let given = SolveOptions {
        initial: Initial::Given(vec![0.0, 0.1]),
        ..opts(Method::Tsit45, 1e-6, 0.5)
    };
    let sim = run(&model, &given);
    assert_eq!(sim.states[0], vec![0.0, 0.1]);
}

#[test]
fn a_step_limit_keeps_the_solver_from_stepping_over_a_short_input() {
    let model = pulse();
    let k = model.prepare(&[]);
    let exact = (-(10.0_f64 - 5.1)).exp() * (1.0 - (-0.1_f64).exp());
    for method in [
        Method::Bdf,
        Method::Esdirk34,
        Method::TrBdf2,
        Method::Tsit45,
    ] {
        let limited = SolveOptions {
            max_step: Some(0.02),
            ..opts(method, 1e-8, 10.0)
        };
        let sim = simulate(&model, &k, &limited).unwrap();
        assert!(sim.failure.is_none(), "{method:?}: {:?}", sim.failure);
        let end = sim.states.last().unwrap()[0];
        assert!(
            (end - exact).abs() < 1e-5 * exact.max(1e-3) + 1e-7,
            "{method:?} with a step limit: x(10) = {end}, exact {exact}"
        );
    }
    // Without the limit BDF's steps grow over the resting start past the pulse: this is
    // what the limit is for (if this ever starts to see the pulse, the test above still
    // guards the limit itself).
    let unlimited = SolveOptions {
        max_step: None,
        ..opts(Method::Bdf, 1e-8, 10.0)
    };
    let sim = simulate(&model, &k, &unlimited).unwrap();
    let end = sim.states.last().unwrap()[0];
    eprintln!("BDF without a step limit: x(10) = {end}, exact {exact}");
}
