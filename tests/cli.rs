//! The `bgc` command as a user runs it: exit codes, messages with file:line:column,
//! machine-readable output, and a simulation checked against its closed form.

use std::process::{Command, Output};

fn bgc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bgc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the bgc binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn temp_file(name: &str, contents: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("bgc-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

#[test]
fn check_exits_0_on_every_bundled_model() {
    for model in ["msd", "rlc", "quarter_car", "beam", "truck"] {
        let path = format!("models/{model}.bg");
        let out = bgc(&["check", &path]);
        assert_eq!(out.status.code(), Some(0), "{path}: {}", text(&out.stderr));
        assert!(text(&out.stdout).contains("is valid"), "{path}");
    }
    let rigid = bgc(&["check", "models/truck.bg", "--const", "n_flex=0"]);
    assert_eq!(rigid.status.code(), Some(0), "{}", text(&rigid.stderr));
}

#[test]
fn check_reports_errors_with_file_line_and_column_and_exits_1() {
    let path = temp_file(
        "broken.bg",
        "model broken {\n    param k = 100;\n    C spring = 1 / kk;\n    1 v;\n    v -> spring;\n}\n",
    );
    let out = bgc(&["check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("unknown name `kk`"), "{err}");
    assert!(err.contains("broken.bg:3:20"), "{err}");
    assert!(err.contains("did you mean `k`?"), "{err}");
}

#[test]
fn usage_errors_exit_2_and_unreadable_files_exit_1() {
    assert_eq!(bgc(&["check"]).status.code(), Some(2));
    assert_eq!(bgc(&["frobnicate"]).status.code(), Some(2));
    let missing = bgc(&["check", "models/no_such_model.bg"]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(text(&missing.stderr).contains("cannot read"));
}

#[test]
fn equations_print_readably_and_as_json() {
    let out = bgc(&["equations", "models/msd.bg"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let printed = text(&out.stdout);
    assert!(printed.contains("spring.q"), "{printed}");
    let json = bgc(&["equations", "models/msd.bg", "--json"]);
    assert_eq!(json.status.code(), Some(0));
    let system: serde_json::Value = serde_json::from_slice(&json.stdout).expect("valid JSON");
    let states: Vec<&str> = system["info"]["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["mass.p", "spring.q"]);
}

#[test]
fn causality_problems_are_reported_by_equations_with_exit_1() {
    let out = bgc(&["equations", "tests/textbook/rigid_lever.bg"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("derivative causality"), "{err}");
    assert!(err.contains("rigid_lever.bg:"), "{err}");
}

#[test]
fn dot_draws_one_edge_per_bond() {
    let out = bgc(&["dot", "models/quarter_car.bg"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let dot = text(&out.stdout);
    assert!(dot.starts_with("digraph"));
    let json = bgc(&["equations", "models/quarter_car.bg", "--json"]);
    let system: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let bonds = system["info"]["bonds"].as_array().unwrap().len();
    assert_eq!(dot.matches(" -> ").count(), bonds);
}

/// The step response of the mass-spring-damper through the whole command line:
/// `x(t) = F/k (1 - e^(-z w t) (cos(wd t) + z / sqrt(1 - z^2) sin(wd t)))`.
#[test]
fn simulate_writes_the_closed_form_step_response() {
    let csv_path = std::env::temp_dir().join(format!("bgc-cli-msd-{}.csv", std::process::id()));
    let out = bgc(&[
        "simulate",
        "models/msd.bg",
        "--interpret",
        "--t-end",
        "2",
        "--dt",
        "0.05",
        "--rtol",
        "1e-10",
        "--atol",
        "1e-13",
        "--set",
        "k=400",
        "-o",
        csv_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let mut reader = csv::Reader::from_path(&csv_path).unwrap();
    let header = reader.headers().unwrap().clone();
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (t_col, x_col) = (column("time"), column("x"));
    let (m, k, c, f) = (1.0_f64, 400.0_f64, 2.0_f64, 1.0_f64);
    let w = (k / m).sqrt();
    let z = c / (2.0 * (k * m).sqrt());
    let wd = w * (1.0 - z * z).sqrt();
    let mut rows = 0;
    for record in reader.records() {
        let record = record.unwrap();
        let t: f64 = record[t_col].parse().unwrap();
        let x: f64 = record[x_col].parse().unwrap();
        let exact = f / k
            * (1.0
                - (-z * w * t).exp()
                    * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin()));
        assert!(
            (x - exact).abs() < 1e-8 * f / k,
            "t = {t}: x = {x}, exact {exact}"
        );
        rows += 1;
    }
    assert_eq!(rows, 41);
}

#[test]
fn unknown_parameters_on_the_command_line_are_usage_errors_with_a_suggestion() {
    let out = bgc(&["simulate", "models/msd.bg", "--interpret", "--set", "kk=3"]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("kk"), "{err}");
    assert!(err.contains("did you mean `k`"), "{err}");
}

#[test]
fn beam_prints_analytic_and_finite_element_frequencies() {
    let out = bgc(&[
        "beam", "--length", "5.283", "--rhoA", "255.516", "--EI", "5.519e5", "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    // The spec's flexible frequencies of Model 1's rail: 5.93, 16.34, 32.04 Hz.
    let flexible: Vec<&serde_json::Value> = report["modes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["kind"] == "flexible")
        .collect();
    for (mode, spec_hz) in flexible.iter().zip([5.93, 16.34, 32.04]) {
        let analytic = mode["analytic"]["hz"].as_f64().unwrap();
        let fe = mode["fe"]["hz"].as_f64().unwrap();
        assert!(
            (analytic - spec_hz).abs() < 0.005,
            "{analytic} vs {spec_hz}"
        );
        assert!(
            (fe - analytic).abs() < 1e-3 * analytic,
            "FE {fe} vs {analytic}"
        );
    }
    assert!(flexible.len() >= 3);
}

/// `init equilibrium;` in the truck: with no `--init` flag the run starts at rest with
/// the tyres carrying the whole weight (the spec's check: the normal forces add up to
/// the total weight), and `--init default` starts from the unloaded springs instead.
#[test]
fn the_truck_starts_in_static_equilibrium_by_its_own_declaration() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "models/truck.bg",
            "--interpret",
            "--t-end",
            "0.01",
            "--dt",
            "0.01",
            "--columns",
            "Fz_front,Fz_rear",
        ];
        args.extend_from_slice(extra);
        let out = bgc(&args);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let csv = text(&out.stdout);
        let first: Vec<f64> = csv
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        first[1] + first[2]
    };
    // M_F + M_E + m_L + m_uf + m_ur = 5080 + 2177 + 1000 + 500 + 900 kg.
    let weight = (5080.0 + 2177.0 + 1000.0 + 500.0 + 900.0) * 9.81;
    let at_rest = run(&[]);
    assert!(
        (at_rest - weight).abs() < 1e-6 * weight,
        "{at_rest} vs {weight}"
    );
    let unloaded = run(&["--init", "default"]);
    assert!(unloaded.abs() < 1e-9 * weight, "{unloaded}");
}
