//! The `bgc` command as a user runs it: exit codes, messages with file:line:column,
//! machine-readable output, and a simulation checked against its closed form.

mod common;
use common::{bgc, text};
use std::process::{Command, Output};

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
        "--plain-header",
        "-o",
        csv_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let mut reader = csv::Reader::from_path(&csv_path).unwrap();
    let header = reader.headers().unwrap().clone();
    // `--plain-header`: the bare names scripts look columns up by.
    assert_eq!(
        header.iter().collect::<Vec<_>>(),
        [
            "time",
            "mass.p",
            "spring.q",
            "x",
            "velocity",
            "spring_force"
        ]
    );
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

/// Runs bgc with its standard output on a pipe whose reading end is already closed, so
/// the very first write fails with a broken pipe, every time.
fn bgc_into_closed_pipe(args: &[&str]) -> Output {
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    Command::new(env!("CARGO_BIN_EXE_bgc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(writer)
        .output()
        .expect("the bgc binary runs")
}

/// Runs bgc with its standard output on `/dev/full`: every write fails with ENOSPC.
fn bgc_into_full_device(args: &[&str]) -> Option<Output> {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .ok()?;
    Some(
        Command::new(env!("CARGO_BIN_EXE_bgc"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(full)
            .output()
            .expect("the bgc binary runs"),
    )
}

const PRINTING_COMMANDS: &[&[&str]] = &[
    &["check", "models/truck.bg"],
    &["check", "models/msd.bg", "--dump"],
    &["equations", "models/truck.bg"],
    &["equations", "models/truck.bg", "--json"],
    &["dot", "models/truck.bg"],
    &[
        "beam", "--length", "5.283", "--rhoA", "255.516", "--EI", "5.519e5",
    ],
    &[
        "beam", "--length", "5.283", "--rhoA", "255.516", "--EI", "5.519e5", "--json",
    ],
    &["simulate", "models/msd.bg", "--interpret"],
    &["activity", "models/msd.bg", "--interpret"],
    &["activity", "models/msd.bg", "--interpret", "--json"],
];

#[test]
fn a_closed_pipe_ends_every_command_quietly() {
    for args in PRINTING_COMMANDS {
        let out = bgc_into_closed_pipe(args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!err.contains("error"), "{args:?}: {err}");
    }
}

#[test]
fn a_full_disk_is_an_error_message_and_exit_1_never_a_panic() {
    for args in PRINTING_COMMANDS {
        let Some(out) = bgc_into_full_device(args) else {
            eprintln!("no /dev/full here: not checked");
            return;
        };
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(
            err.contains("cannot write to standard output"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn negative_option_values_parse_and_a_negative_end_time_is_refused() {
    for (flag, value, message) in [
        (
            "--t-end",
            "-1",
            "the end time (--t-end) must be a positive number, got -1",
        ),
        (
            "--dt",
            "-0.5",
            "the output interval must be positive, got -0.5",
        ),
        (
            "--max-step",
            "-1e-3",
            "--max-step) must be positive, got -0.001",
        ),
        ("--rtol", "-1e-6", "rtol must be positive"),
    ] {
        let out = bgc(&["simulate", "models/msd.bg", "--interpret", flag, value]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}: {err}");
        assert!(err.contains(message), "{flag} {value}: {err}");
        assert!(!err.contains("unexpected argument"), "{err}");
    }
    let out = bgc(&["activity", "models/msd.bg", "--interpret", "--from", "-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("must satisfy 0 <= from"));
}

#[test]
fn a_zero_longest_step_is_refused() {
    let out = bgc(&[
        "simulate",
        "models/msd.bg",
        "--interpret",
        "--max-step",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("(--max-step) must be positive, got 0"));
    assert!(out.stdout.is_empty());
}

/// `--max-step 1e-9` over 10 s is 1e10 steps: refused up front with the number, not
/// an abort on memory after filling it.
#[test]
fn a_tiny_longest_step_is_refused_with_the_steps_it_implies() {
    let out = bgc(&[
        "simulate",
        "models/msd.bg",
        "--interpret",
        "--max-step",
        "1e-9",
    ]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("takes at least 1e10 steps"), "{err}");
    assert!(err.contains("step limit 10000000"), "{err}");
    // A grid of 1e8 + 1 samples of 6 numbers (time, 2 states, 3 outputs) is refused
    // before the run, even with the step budget raised.
    let grid = bgc(&[
        "simulate",
        "models/msd.bg",
        "--interpret",
        "--dt",
        "1e-7",
        "--max-steps",
        "1000000000000",
    ]);
    let err = text(&grid.stderr);
    assert_eq!(grid.status.code(), Some(2), "{err}");
    assert!(err.contains("1.00000001e8 samples of 6 numbers"), "{err}");
}

/// The msd over 1e9 s: the shortest step follows t, not t_end, so the start (which
/// needs steps of microseconds) goes through, and the run settles at the static
/// deflection F / k.
#[test]
fn a_long_run_is_not_refused_the_short_steps_of_its_start() {
    let out = bgc(&[
        "simulate",
        "models/msd.bg",
        "--interpret",
        "--t-end",
        "1e9",
        "--columns",
        "x",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let csv = text(&out.stdout);
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(last[0], 1e9);
    // F = 1 N, k = 100 N/m in models/msd.bg.
    assert!((last[1] - 0.01).abs() < 1e-6, "{csv}");
}

/// The RLC circuit at 1e9 V (which failed at t = 0) and 1e15 V: every state has a
/// tolerance scaled to its own size, so the run ends with the capacitor at the battery
/// voltage, q = C V, as it does at 12 V.
#[test]
fn large_magnitudes_integrate_like_small_ones() {
    for v in [12.0, 1e9, 1e15] {
        let out = bgc(&[
            "simulate",
            "models/rlc.bg",
            "--interpret",
            "--set",
            &format!("V={v}"),
            "--columns",
            "charge",
        ]);
        assert_eq!(out.status.code(), Some(0), "V = {v}: {}", text(&out.stderr));
        let csv = text(&out.stdout);
        let q: f64 = csv
            .lines()
            .last()
            .unwrap()
            .split(',')
            .nth(1)
            .unwrap()
            .parse()
            .unwrap();
        let c = 1e-3;
        assert!((q - c * v).abs() < 1e-6 * c * v, "V = {v}: q = {q}");
    }
}

/// Past what f64 can weigh the run fails, and the message does not blame the model for
/// a NaN the solver made.
#[test]
fn an_overflowing_run_says_what_overflowed() {
    let out = bgc(&[
        "simulate",
        "models/rlc.bg",
        "--interpret",
        "--set",
        "V=1e300",
    ]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        !err.contains("the derivative of `inductor.p` became NaN"),
        "{err}"
    );
}

#[test]
fn activity_does_not_claim_samples_it_never_wrote() {
    let out = bgc(&[
        "activity",
        "models/rlc.bg",
        "--interpret",
        "--set",
        "V=1e300",
    ]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("run failed"), "{err}");
    assert!(!err.contains("samples"), "{err}");
    let sim = bgc(&[
        "simulate",
        "models/rlc.bg",
        "--interpret",
        "--set",
        "V=1e300",
    ]);
    assert!(text(&sim.stderr).contains("1 samples up to t = 0 were written"));
}

/// `activity` writes a report, not a CSV: the CSV's options are refused (they used to
/// be accepted and ignored), by bgc under either backend and by a built simulator.
#[test]
fn activity_refuses_the_csv_options_of_simulate() {
    let built = bgc(&["build", "models/rlc.bg"]);
    assert_eq!(built.status.code(), Some(0), "{}", text(&built.stderr));
    let simulator = text(&built.stdout).trim().to_string();
    let runs = |csv_option: &[&str]| -> Vec<(String, Output)> {
        let mut outputs = Vec::new();
        for backend in ["--interpret", "--compile"] {
            let mut args = vec!["activity", "models/rlc.bg", backend];
            args.extend_from_slice(csv_option);
            outputs.push((format!("bgc {args:?}"), bgc(&args)));
        }
        let mut args = vec!["activity"];
        args.extend_from_slice(csv_option);
        let out = Command::new(&simulator).args(&args).output().unwrap();
        outputs.push((format!("simulator {args:?}"), out));
        outputs
    };
    for csv_option in [&["--columns", "charge"][..], &["--plain-header"][..]] {
        for (what, out) in runs(csv_option) {
            let err = text(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{what}: {err}");
            assert!(err.contains(csv_option[0]), "{what}: {err}");
            assert!(out.stdout.is_empty(), "no report on a usage error: {what}");
        }
        // `simulate` still takes them.
        let mut args = vec!["simulate", "models/rlc.bg", "--t-end", "0.1"];
        args.extend_from_slice(csv_option);
        let out = bgc(&args);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{args:?}: {}",
            text(&out.stderr)
        );
    }
    let help = text(&bgc(&["activity", "--help"]).stdout);
    assert!(
        !help.contains("--columns") && !help.contains("--plain-header"),
        "{help}"
    );
    assert!(help.contains("--every-step"), "{help}");
}

/// `-o` goes through a temporary file in the same folder and a rename: the file is
/// complete and nothing else is left in the folder (a failed write keeping the previous
/// file is tested in the runtime, where the failure can be made to happen mid-write).
#[test]
fn outputs_are_replaced_whole() {
    let dir = std::env::temp_dir().join(format!("bgc-cli-atomic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("run.csv");
    std::fs::write(&csv, "previous\n").unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["simulate", "models/msd.bg", "--interpret", "-o"];
        args.push(csv.to_str().unwrap());
        args.extend_from_slice(extra);
        bgc(&args)
    };
    let out = run(&[]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let written = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(written.lines().count(), 1002);
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(names, [std::ffi::OsString::from("run.csv")]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The direct children of a process, from /proc.
fn children(pid: u32) -> Vec<u32> {
    std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children"))
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|p| p.parse().ok())
        .collect()
}

/// Whether a process still runs (gone or a zombie is not running).
fn running(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat
            .rsplit(')')
            .next()
            .is_some_and(|rest| rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// The compiled path (one simulator build, in the shared target directory): `kill -9`
/// of `bgc simulate` takes the simulator with it; a truncated cached simulator is found
/// out and rebuilt, not run.
#[test]
fn the_simulator_dies_with_bgc_and_a_damaged_cache_is_rebuilt() {
    if !std::path::Path::new("/proc/self/task").exists() {
        eprintln!("no /proc: not checked");
        return;
    }
    let built = bgc(&["build", "models/rlc.bg"]);
    assert_eq!(built.status.code(), Some(0), "{}", text(&built.stderr));
    let bin = text(&built.stdout).trim().to_string();
    // A long run: 1e6 steps of at most 10 s over 1e7 s.
    let out = std::env::temp_dir().join(format!("bgc-cli-kill-{}.csv", std::process::id()));
    let mut parent = Command::new(env!("CARGO_BIN_EXE_bgc"))
        .args(["simulate", "models/rlc.bg", "--t-end", "1e7", "--dt", "10"])
        .args(["--max-steps", "1000000000", "-o"])
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut child = None;
    for _ in 0..6000 {
        if let Some(&c) = children(parent.id()).first() {
            child = Some(c);
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let child = child.expect("bgc started the simulator");
    parent.kill().unwrap();
    parent.wait().unwrap();
    let mut gone = false;
    for _ in 0..1000 {
        if !running(child) {
            gone = true;
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(gone, "the simulator {child} outlived bgc");
    assert!(!out.exists(), "no output from a killed run");

    // Half the binary: the record of its build no longer matches.
    let bytes = std::fs::read(&bin).unwrap();
    std::fs::write(&bin, &bytes[..bytes.len() / 2]).unwrap();
    let run = bgc(&[
        "simulate",
        "models/rlc.bg",
        "--t-end",
        "1",
        "--columns",
        "charge",
    ]);
    let err = text(&run.stderr);
    assert_eq!(run.status.code(), Some(0), "{err}");
    assert!(
        err.contains("does not match the record of its build"),
        "{err}"
    );
    assert_eq!(text(&run.stdout).lines().count(), 1002);
    assert_eq!(
        std::fs::read(&bin).unwrap().len(),
        bytes.len(),
        "rebuilt whole"
    );
}

/// `bgc build` of a model in a directory whose name breaks out of a TOML comment and
/// adds a dependency: the crate's manifest keeps the whole path in one string, cargo
/// sees only the runtime as a dependency. (cargo is replaced by `true`, so nothing is
/// compiled; `cargo metadata` reads what was written.)
#[test]
fn a_hostile_model_path_adds_nothing_to_the_generated_crate() {
    let root = std::env::temp_dir().join(format!("bgc-cli-hostile-{}", std::process::id()));
    let evil = root.join("evil");
    std::fs::create_dir_all(evil.join("src")).unwrap();
    std::fs::write(
        evil.join("Cargo.toml"),
        "[package]\nname = \"evil\"\nversion = \"0.1.0\"\nedition = \"2021\"\n",
    )
    .unwrap();
    std::fs::write(evil.join("src/lib.rs"), "").unwrap();
    std::fs::write(
        evil.join("build.rs"),
        format!(
            "fn main() {{ std::fs::write({:?}, \"ran\").unwrap(); }}",
            root.join("PWNED")
        ),
    )
    .unwrap();
    let payload = format!(
        "x\n[target.'cfg(unix)'.dependencies]\nevil = {{ path = \"{}\" }}\n# \"]",
        evil.display()
    );
    let mut dir = root.join(payload).into_os_string();
    {
        use std::os::unix::ffi::OsStringExt;
        let mut bytes = dir.into_vec();
        bytes.extend_from_slice(b"\xff\xfe");
        dir = std::ffi::OsString::from_vec(bytes);
    }
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("m.bg");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/models/msd.bg"),
        &model,
    )
    .unwrap();
    let krate = root.join("crate");
    let out = Command::new(env!("CARGO_BIN_EXE_bgc"))
        .arg("build")
        .arg(&model)
        .arg("-o")
        .arg(&krate)
        .env("CARGO", "true")
        // A target directory of its own (no cached binary), and the runtime alone as
        // the dependency (the layout of an installed bgc).
        .env("BGC_TARGET_DIR", root.join("target"))
        .env(
            "BGC_RUNTIME_PATH",
            concat!(env!("CARGO_MANIFEST_DIR"), "/runtime"),
        )
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "cargo did nothing: no binary");
    let manifest = krate.join("Cargo.toml");
    let meta = Command::new("cargo")
        .args([
            "metadata",
            "--offline",
            "--no-deps",
            "--format-version",
            "1",
        ])
        .arg("--manifest-path")
        .arg(&manifest)
        .output()
        .unwrap();
    let written = std::fs::read_to_string(&manifest).unwrap();
    assert!(meta.status.success(), "{written}\n{}", text(&meta.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&meta.stdout).unwrap();
    let package = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "bgc-sim-msd")
        .unwrap_or_else(|| panic!("{written}"));
    let deps: Vec<&str> = package["dependencies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert_eq!(deps, ["bgc-runtime"], "{written}");
    assert_eq!(
        package["metadata"]["bgc"]["source"].as_str().unwrap(),
        model.to_string_lossy(),
        "{written}"
    );
    assert!(!root.join("PWNED").exists());
    let _ = std::fs::remove_dir_all(&root);
}

/// `check` answers "can this be simulated?": models that elaborate but fail causality
/// or equation derivation exit 1 with the diagnostic of that stage.
#[test]
fn check_runs_causality_and_equations() {
    let cases = [
        (
            "check_derivative.bg",
            "model d {\n    Se battery = 1;\n    0 node;\n    C cap = 1e-3;\n    battery -> node;\n    node -> cap;\n}\n",
            "derivative causality",
        ),
        (
            "check_inverted.bg",
            "model inv {\n    Se s = 1;\n    0 n;\n    R drag: e = f * abs(f);\n    s -> n;\n    n -> drag;\n}\n",
            "would have to be inverted",
        ),
    ];
    for (name, model, expected) in cases {
        let path = temp_file(name, model);
        let out = bgc(&["check", path.to_str().unwrap()]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err}");
        assert!(!text(&out.stdout).contains("is valid"), "{name}");
    }
}

/// A misspelled `--set` is a usage error with a suggestion before any simulator is
/// built: with an empty target directory and `CARGO=false` a build would fail (exit 1,
/// as the control run shows), so exit 2 proves none was attempted.
#[test]
fn a_misspelled_set_fails_fast_with_a_suggestion_and_no_build() {
    let target = std::env::temp_dir().join(format!("bgc-set-check-{}", std::process::id()));
    let run = |set: &str| {
        Command::new(env!("CARGO_BIN_EXE_bgc"))
            .args(["simulate", "models/truck.bg", "--set", set, "--t-end", "-1"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .env("BGC_TARGET_DIR", &target)
            .env("CARGO", "false")
            .output()
            .unwrap()
    };
    let out = run("M_FF=1e-3");
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("unknown parameter `M_FF` (did you mean `M_F`?)"),
        "{err}"
    );
    assert!(
        !target.join("bgc-models").exists(),
        "nothing generated: {err}"
    );
    let control = run("M_F=1e-3");
    assert_eq!(control.status.code(), Some(1), "{}", text(&control.stderr));
    let _ = std::fs::remove_dir_all(&target);
}

/// Every command parses a negative number as an option value (issue 11 item 14) and
/// then refuses it with its own message, exit 2.
#[test]
fn negative_option_values_parse_in_every_command() {
    for (args, message) in [
        (
            &["compare", "models/msd.bg", "models/msd.bg", "--t-end", "-1"][..],
            "must be a positive number, got -1",
        ),
        (
            &["linearize", "models/msd.bg", "--at-time", "-1"][..],
            "--at-time must be a time >= 0, got -1",
        ),
        (
            &["beam", "--length", "-1"][..],
            "--length must be a positive number, got -1",
        ),
    ] {
        let out = bgc(args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
    }
}

/// `--confine` (issue 11 item 3) reaches every command that reads a model: a table
/// outside the model's folder, directly or through a symbolic link, is refused; the
/// same model is read without the option.
#[test]
fn confine_keeps_tables_and_imports_in_the_model_folder() {
    let root = std::env::temp_dir().join(format!("bgc-cli-confine-{}", std::process::id()));
    let dir = root.join("models");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(root.join("outside.csv"), "0,0\n1,1\n").unwrap();
    let link = dir.join("link.csv");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(root.join("outside.csv"), &link).unwrap();
    for table in ["../outside.csv", "link.csv"] {
        let model = dir.join("m.bg");
        std::fs::write(
            &model,
            format!(
                "model m {{ table tab = {table:?}; MSe f = tab(t); 1 v; I m = 1; C k = 1; \
                 f -> v; v -> m; v -> k; }}\n"
            ),
        )
        .unwrap();
        let model = model.to_str().unwrap();
        for command in [
            &["check", model][..],
            &["equations", model][..],
            &["simulate", model, "--interpret", "--t-end", "0.1"][..],
        ] {
            let confined: Vec<&str> = command.iter().copied().chain(["--confine"]).collect();
            let out = bgc(&confined);
            let err = text(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{confined:?}: {err}");
            assert!(
                err.contains("outside the model's folder"),
                "{confined:?}: {err}"
            );
            let out = bgc(command);
            assert!(out.status.success(), "{command:?}: {}", text(&out.stderr));
        }
    }
    std::fs::remove_dir_all(&root).ok();
}

/// Files that are not regular files are refused at once, not read until memory runs
/// out (`/dev/zero`) or until a writer comes (`/dev/stdin`).
#[test]
fn devices_are_refused_as_tables_and_imports() {
    for (name, model) in [
        ("zero_table.bg", "model m { table tab = \"/dev/zero\"; MSe f = tab(t); 1 v; I m = 1; f -> v; v -> m; }\n"),
        ("stdin_table.bg", "model m { table tab = \"/dev/stdin\"; MSe f = tab(t); 1 v; I m = 1; f -> v; v -> m; }\n"),
        ("zero_import.bg", "import \"/dev/zero\";\nmodel m { Se f = 1; 1 v; I m = 1; f -> v; v -> m; }\n"),
    ] {
        let path = temp_file(name, model);
        let out = bgc(&["check", path.to_str().unwrap()]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains("not a regular file"), "{name}: {err}");
    }
}
