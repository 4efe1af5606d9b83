//! `bgc simulate` and `bgc activity` compile a model's simulator up to a size in
//! equations and interpret larger models (rustc would take minutes), saying so on stderr;
//! `--compile` and `--interpret` choose for themselves.

mod common;
use common::{bgc, bgc_env, temp_dir, text, usage_error};

const NOTE: &str = "running it with the interpreter; pass --compile";

#[test]
fn a_large_model_is_interpreted_with_a_note() {
    // 2,000 masses: 24,000 equations, above the default 20,000.
    let out = bgc(&[
        "simulate",
        "models/chain.bg",
        "--const",
        "n=2000",
        "--t-end",
        "0.001",
    ]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("`chain` has 2") && err.contains(NOTE), "{err}");
    assert!(
        text(&out.stdout).starts_with("time [s],"),
        "{}",
        text(&out.stdout)
    );
    // Asked for the interpreter, no note.
    let out = bgc(&[
        "activity",
        "models/chain.bg",
        "--const",
        "n=2000",
        "--t-end",
        "0.001",
        "--interpret",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        !text(&out.stderr).contains("note:"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn a_small_model_compiles_unless_the_limit_says_otherwise_and_the_flag_overrides_it() {
    let run = ["simulate", "models/msd.bg", "--t-end", "0.5"];
    let compiled = bgc(&run);
    assert_eq!(
        compiled.status.code(),
        Some(0),
        "{}",
        text(&compiled.stderr)
    );
    assert!(!text(&compiled.stderr).contains("note:"));
    // The mass-spring-damper has more than 5 equations: above a limit of 5 it is
    // interpreted, and gives the compiled simulator's numbers.
    let limited = bgc_env(&run, &[("BGC_COMPILE_UP_TO", "5")]);
    let err = text(&limited.stderr);
    assert_eq!(limited.status.code(), Some(0), "{err}");
    assert!(err.contains("`msd` has") && err.contains(NOTE), "{err}");
    let (a, b) = (csv_rows(&compiled), csv_rows(&limited));
    assert_eq!(a.len(), b.len());
    for (ra, rb) in a.iter().zip(&b) {
        for (x, y) in ra.iter().zip(rb) {
            assert!((x - y).abs() <= 1e-9 * (1.0 + x.abs()), "{x} vs {y}");
        }
    }
    // `--compile` overrides the limit.
    let mut forced = run.to_vec();
    forced.push("--compile");
    let out = bgc_env(&forced, &[("BGC_COMPILE_UP_TO", "5")]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        !text(&out.stderr).contains("note:"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(out.stdout, compiled.stdout);
}

#[test]
fn contradictory_or_malformed_choices_are_usage_errors() {
    usage_error(
        &["activity", "models/msd.bg", "--compile", "--interpret"],
        &["--compile", "--interpret", "cannot be used with"],
    );
    let out = bgc_env(
        &["simulate", "models/msd.bg"],
        &[("BGC_COMPILE_UP_TO", "lots")],
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("BGC_COMPILE_UP_TO is `lots`"), "{err}");
}

/// The rows of a `simulate` CSV, header skipped.
fn csv_rows(out: &std::process::Output) -> Vec<Vec<f64>> {
    text(&out.stdout)
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn a_large_simulator_is_built_lightly_optimised_and_agrees_with_the_interpreter() {
    // 450 masses: about 5,400 generated statements, above the light-profile limit
    // (5,000), so its crate gets `opt-level = 1` and one codegen unit; the 10-mass
    // chain keeps bgc's release profile.
    let dir = temp_dir("backend", "light-profile");
    for (n, light) in [("450", true), ("10", false)] {
        let crate_dir = dir.join(format!("chain-{n}"));
        let out = bgc(&[
            "build",
            "models/chain.bg",
            "--const",
            &format!("n={n}"),
            "-o",
            crate_dir.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let manifest = std::fs::read_to_string(crate_dir.join("Cargo.toml")).unwrap();
        assert_eq!(
            manifest.contains(
                "[profile.release.package.\"bgc-sim-chain\"]\nopt-level = 1\ncodegen-units = 1\n"
            ),
            light,
            "n = {n}:\n{manifest}"
        );
    }
    // The lightly optimised simulator computes what the interpreter does.
    let run = |backend: &str| {
        let out = bgc(&[
            "simulate",
            "models/chain.bg",
            "--const",
            "n=450",
            "--t-end",
            "2",
            "--dt",
            "0.1",
            "--plain-header",
            backend,
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        csv_rows(&out)
    };
    let (compiled, interpreted) = (run("--compile"), run("--interpret"));
    assert_eq!(compiled.len(), 21);
    assert_eq!(compiled.len(), interpreted.len());
    let moved = compiled.last().unwrap()[1..].iter().any(|v| v.abs() > 1e-6);
    assert!(
        moved,
        "the chain must move for the comparison to mean anything"
    );
    for (a, b) in compiled.iter().zip(&interpreted) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-9 * (1.0 + x.abs()), "{x} vs {y}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
