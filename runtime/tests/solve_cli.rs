//! The simulator command line: CSV output, parameter overrides, column selection,
//! failures, the activity report.

mod solve_models;

use std::path::PathBuf;
use std::process::ExitCode;

use bgc_runtime::cli::{
    main_with_args, parse_overrides, run_activity, run_simulate, solve_options, ActivityArgs,
    SimulateArgs,
};
use bgc_runtime::solve::{Initial, Method, Output};
use bgc_runtime::suggest::closest;
use bgc_runtime::Model;
use clap::Parser;
use solve_models::*;

#[derive(Parser)]
struct Sim {
    #[command(flatten)]
    args: SimulateArgs,
}

#[derive(Parser)]
struct Act {
    #[command(flatten)]
    args: ActivityArgs,
}

fn sim_args(a: &[&str]) -> SimulateArgs {
    Sim::try_parse_from(std::iter::once("sim").chain(a.iter().copied()))
        .unwrap()
        .args
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("bgc-runtime-{}-{name}", std::process::id()))
}

fn read_csv(path: &PathBuf) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn options_parse_into_solver_options() {
    let a = sim_args(&[
        "--t-end",
        "2",
        "--method",
        "esdirk",
        "--rtol",
        "1e-8",
        "--atol",
        "1e-11",
        "--dt",
        "0.5",
        "--max-steps",
        "99",
        "--init",
        "equilibrium",
    ]);
    let o = solve_options(&a.run, Some((0.5, 1.5)));
    assert_eq!(o.method, Method::Esdirk34);
    assert_eq!((o.rtol, o.atol, o.t_end), (1e-8, 1e-11, 2.0));
    assert_eq!(o.output, Output::Grid(0.5));
    assert_eq!(o.max_steps, 99);
    assert_eq!(o.initial, Initial::Equilibrium);
    assert_eq!(o.window, Some((0.5, 1.5)));
    // Defaults: BDF, a 1000-point grid, a step budget far beyond 5000.
    let d = solve_options(&sim_args(&["--t-end", "60"]).run, None);
    assert_eq!(d.method, Method::Bdf);
    assert_eq!(d.output, Output::Grid(0.06));
    assert!(d.max_steps >= 10_000_000);
    for m in ["tsit45", "bdf", "tr-bdf2", "esdirk34"] {
        sim_args(&["--method", m]);
    }
    assert_eq!(
        solve_options(&sim_args(&["--every-step"]).run, None).output,
        Output::EveryStep
    );
    assert!(Sim::try_parse_from(["sim", "--dt", "0.1", "--every-step"]).is_err());
    assert!(Sim::try_parse_from(["sim", "--method", "euler"]).is_err());
}

#[test]
fn simulate_writes_time_states_and_outputs() {
    let model = oscillator(2.0, 0.125, 0.3);
    let path = temp("osc.csv");
    let p = path.to_str().unwrap();
    let a = sim_args(&[
        "--t-end", "1", "--dt", "0.25", "--rtol", "1e-10", "--atol", "1e-13", "-o", p,
    ]);
    assert_eq!(run_simulate(&model, &a), ExitCode::SUCCESS);
    let (header, rows) = read_csv(&path);
    assert_eq!(header, ["time", "mass.p", "spring.q", "sum"]);
    assert_eq!(rows.len(), 5);
    for (i, r) in rows.iter().enumerate() {
        let t = 0.25 * i as f64;
        assert_eq!(r[0], t);
        // w = 2: q = Q cos 2t, p = -m w Q sin 2t.
        assert!(
            (r[2] - 0.3 * (2.0 * t).cos()).abs() < 1e-7,
            "row {i}: {r:?}"
        );
        assert!(
            (r[1] + 1.2 * (2.0 * t).sin()).abs() < 1e-7,
            "row {i}: {r:?}"
        );
        assert_eq!(r[3], r[1] + r[2]);
    }

    // An override and a column selection.
    let a = sim_args(&[
        "--t-end",
        "1",
        "--set",
        "Q=0.6",
        "--columns",
        "spring.q",
        "-o",
        p,
    ]);
    assert_eq!(run_simulate(&model, &a), ExitCode::SUCCESS);
    let (header, rows) = read_csv(&path);
    assert_eq!(header, ["time", "spring.q"]);
    assert_eq!(rows[0], [0.0, 0.6]);
    assert_eq!(rows.len(), 1001);
    std::fs::remove_file(&path).ok();
}

#[test]
fn unknown_names_are_usage_errors_with_suggestions() {
    let model = damped(1.0, 0.25, 0.4, 1.0);
    let info = model.info();
    let err = parse_overrides(info, &["R=3".into()]).unwrap_err();
    assert!(err.contains("unknown parameter `R`"), "{err}");
    assert!(err.contains("did you mean `r`?"), "{err}");
    assert!(err.contains("m, C, r, Q"), "{err}");
    let err = parse_overrides(info, &["m3".into(), "C=abc".into()]).unwrap_err();
    assert_eq!(err.lines().count(), 2, "every bad --set is reported: {err}");
    assert_eq!(
        parse_overrides(info, &["r=2".into(), "r=5".into()]).unwrap(),
        vec![None, None, Some(5.0), None]
    );
    assert_eq!(closest("sprng.q", ["mass.p", "spring.q"]), Some("spring.q"));

    let path = temp("never.csv");
    let p = path.to_str().unwrap();
    assert_eq!(
        run_simulate(&model, &sim_args(&["--set", "R=3", "-o", p])),
        ExitCode::from(2)
    );
    assert_eq!(
        run_simulate(&model, &sim_args(&["--columns", "sprng.q", "-o", p])),
        ExitCode::from(2)
    );
    assert!(!path.exists(), "nothing is run or written on a usage error");
    assert_eq!(
        run_simulate(&model, &sim_args(&["--t-end=-1"])),
        ExitCode::from(2)
    );
}

#[test]
fn a_failed_run_exits_1_and_keeps_what_it_computed() {
    let model = blowup();
    let path = temp("blowup.csv");
    let p = path.to_str().unwrap();
    let a = sim_args(&["--t-end", "2", "--dt", "0.1", "--method", "tsit45", "-o", p]);
    assert_eq!(run_simulate(&model, &a), ExitCode::from(1));
    let (header, rows) = read_csv(&path);
    assert_eq!(header, ["time", "calm", "x", "sum"]);
    // 0, 0.1, ..., 0.9 on the grid (1.0 too if the last good step passed it), then
    // the last good state near t = 1.
    assert!(rows.len() == 11 || rows.len() == 12, "{} rows", rows.len());
    for (i, r) in rows[..10].iter().enumerate() {
        assert!((r[0] - 0.1 * i as f64).abs() < 1e-12);
        assert!((r[2] - 1.0 / (1.0 - r[0])).abs() < 1e-4 * r[2], "{r:?}");
    }
    let last = rows.last().unwrap();
    assert!(last[0] > 0.99 && last[0] < 1.0 + 1e-6, "{last:?}");
    assert!(last[2] > 1e3, "{last:?}");
    std::fs::remove_file(&path).ok();
}

#[test]
fn activity_report_as_json_carries_the_measured_activity() {
    let model = oscillator(2.0, 0.125, 0.3);
    let path = temp("activity.json");
    let p = path.to_str().unwrap();
    // Two half periods of w = 2 from t = 0.3: activity Q^2 / C per half period.
    let half = std::f64::consts::PI / 2.0;
    let to = format!("{}", 0.3 + 2.0 * half);
    let a = Act::try_parse_from([
        "act", "--t-end", "4", "--from", "0.3", "--to", &to, "--rtol", "1e-9", "--atol", "1e-12",
        "--json", "-o", p,
    ])
    .unwrap()
    .args;
    assert_eq!(a.threshold, 0.05);
    assert_eq!(run_activity(&model, &a), ExitCode::SUCCESS);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(json["t_from"], 0.3);
    let bonds = json["bonds"].as_array().unwrap();
    let spring = bonds.iter().find(|b| b["name"] == "j->spring").unwrap();
    let a_spring = spring["activity"].as_f64().unwrap();
    let expected = 2.0 * 0.3 * 0.3 / 0.125;
    assert!(
        (a_spring - expected).abs() < 1e-6 * expected,
        "{a_spring} vs {expected}"
    );

    // The text form goes to the same place.
    let a = Act::try_parse_from(["act", "--t-end", "1", "-o", p])
        .unwrap()
        .args;
    assert_eq!(run_activity(&model, &a), ExitCode::SUCCESS);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("j->spring"), "{text}");
    // A window outside the run is a usage error.
    let a = Act::try_parse_from(["act", "--t-end", "1", "--to", "2"])
        .unwrap()
        .args;
    assert_eq!(run_activity(&model, &a), ExitCode::from(2));
    std::fs::remove_file(&path).ok();
}

#[test]
fn the_simulator_main_dispatches_subcommands() {
    let model = oscillator(2.0, 0.125, 0.3);
    let path = temp("main.csv");
    let p = path.to_str().unwrap();
    let run = |a: &[&str]| main_with_args(&model, std::iter::once("osc").chain(a.iter().copied()));
    assert_eq!(
        run(&["simulate", "--t-end", "0.5", "-o", p]),
        ExitCode::SUCCESS
    );
    assert_eq!(read_csv(&path).1.len(), 1001);
    assert_eq!(
        run(&["activity", "--t-end", "0.5", "-o", p]),
        ExitCode::SUCCESS
    );
    assert_eq!(run(&["info"]), ExitCode::SUCCESS);
    assert_eq!(run(&["simulate", "--set", "bogus=1"]), ExitCode::from(2));
    assert_eq!(run(&["frobnicate"]), ExitCode::from(2));
    assert_eq!(run(&[]), ExitCode::from(2));
    std::fs::remove_file(&path).ok();
}

#[test]
fn end_time_comes_from_the_flag_then_the_model_parameter_t_end() {
    use bgc_runtime::cli::{with_model_defaults, DEFAULT_END_TIME};
    use bgc_runtime::{ModelInfo, ParameterInfo};
    let parameter = |name: &str| ParameterInfo {
        name: name.into(),
        default: 0.0,
        unit: None,
    };
    let with_t_end = ModelInfo {
        parameters: vec![parameter("m"), parameter("t_end")],
        ..ModelInfo::default()
    };
    let without = ModelInfo {
        parameters: vec![parameter("m")],
        ..ModelInfo::default()
    };
    let k = [1.0, 60.0];
    let resolved = |args: &SimulateArgs, info: &ModelInfo| {
        solve_options(&with_model_defaults(&args.run, info, &k), None).t_end
    };
    assert_eq!(resolved(&sim_args(&[]), &with_t_end), 60.0);
    assert_eq!(resolved(&sim_args(&["--t-end", "2"]), &with_t_end), 2.0);
    assert_eq!(resolved(&sim_args(&[]), &without), DEFAULT_END_TIME);
}

#[test]
fn initial_state_comes_from_the_flag_then_the_model_declaration() {
    use bgc_runtime::cli::with_model_defaults;
    use bgc_runtime::{InitialCondition, ModelInfo};
    let at_rest = ModelInfo {
        initial_condition: InitialCondition::Equilibrium,
        ..ModelInfo::default()
    };
    let given = ModelInfo::default();
    let initial = |args: &[&str], info: &ModelInfo| {
        solve_options(&with_model_defaults(&sim_args(args).run, info, &[]), None).initial
    };
    assert_eq!(initial(&[], &at_rest), Initial::Equilibrium);
    assert_eq!(initial(&["--init", "default"], &at_rest), Initial::Default);
    assert_eq!(initial(&[], &given), Initial::Default);
    assert_eq!(
        initial(&["--init", "equilibrium"], &given),
        Initial::Equilibrium
    );
}
