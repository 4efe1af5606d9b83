//! `--stats` of `simulate` and `activity`: the run's counts and the cost of one
//! right-hand side and one Jacobian, on standard error, from either backend.

mod common;

use common::{bgc, temp_dir, text};

/// The `name` line of a stats block: its words after the name.
fn field<'a>(stats: &'a str, name: &str) -> &'a str {
    stats
        .lines()
        .find_map(|l| l.trim_start().strip_prefix(name))
        .unwrap_or_else(|| panic!("no `{name}` in:\n{stats}"))
        .trim()
}

fn count(stats: &str, name: &str) -> usize {
    field(stats, name)
        .parse()
        .unwrap_or_else(|e| panic!("{name}: {e} in:\n{stats}"))
}

/// `(cpu, wall, calls)` of a `per ...` line; `cpu` where the system tells it.
fn per_call(stats: &str, name: &str) -> (Option<f64>, f64, usize) {
    let words: Vec<&str> = field(stats, name).split_whitespace().collect();
    let after = |key: &str| {
        words
            .iter()
            .position(|w| *w == key)
            .map(|i| words[i + 1].trim_end_matches(','))
    };
    let number = |w: &str| w.parse::<f64>().unwrap_or_else(|e| panic!("{w}: {e}"));
    let calls = words
        .iter()
        .position(|w| w.starts_with("calls"))
        .map(|i| words[i - 1].parse().unwrap())
        .unwrap_or_else(|| panic!("no call count in:\n{stats}"));
    (
        after("cpu").map(number),
        number(after("wall").unwrap_or_else(|| panic!("no wall time in:\n{stats}"))),
        calls,
    )
}

/// Runs `bgc ARGS` (which must succeed) and returns its standard error.
fn stats_of(args: &[&str]) -> String {
    let out = bgc(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    err
}

fn assert_plausible(stats: &str) {
    for name in [
        "accepted steps",
        "right-hand sides",
        "Jacobians",
        "LU factorisations",
        "Newton iterations",
        "bond-power evaluations",
    ] {
        assert!(count(stats, name) > 0, "{name} in:\n{stats}");
    }
    // BDF: at least one right-hand side per step.
    assert!(count(stats, "right-hand sides") >= count(stats, "accepted steps"));
    let (rhs_cpu, rhs_wall, rhs_calls) = per_call(stats, "per right-hand side");
    let (_, jac_wall, jac_calls) = per_call(stats, "per Jacobian");
    assert!(rhs_wall > 0.0 && rhs_calls > 0 && jac_calls > 0, "{stats}");
    if let Some(cpu) = rhs_cpu {
        assert!(cpu > 0.0, "{stats}");
    }
    // Times are only required to be measured, never compared with each other:
    // a generated Jacobian of a small linear model costs about one right-hand
    // side, so the order of the two depends on the machine's noise.
    assert!(jac_wall > 0.0, "{stats}");
}

#[test]
fn the_interpreter_prints_the_run_and_the_cost_of_its_evaluations() {
    let dir = temp_dir("stats", "interpreted");
    let csv = dir.join("out.csv");
    let stats = stats_of(&[
        "simulate",
        "models/beam.bg",
        "--interpret",
        "--t-end",
        "0.5",
        "--stats",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert!(
        stats.contains("stats: bdf, dense LU, dense Jacobian, 12 states"),
        "{stats}"
    );
    assert_plausible(&stats);
    // The CSV is written as without `--stats`.
    assert!(std::fs::read_to_string(&csv)
        .unwrap()
        .starts_with("time [s],"));
}

#[test]
fn the_compiled_simulator_prints_them_too_under_activity() {
    let stats = stats_of(&["activity", "models/msd.bg", "--t-end", "1", "--stats"]);
    assert!(
        stats.contains("stats: bdf, dense LU, dense Jacobian, 2 states"),
        "{stats}"
    );
    assert_plausible(&stats);
}

#[test]
fn a_large_model_names_the_compressed_jacobian_and_the_sparse_lu_the_run_used() {
    let dir = temp_dir("stats", "chain");
    let stats = stats_of(&[
        "simulate",
        "models/chain.bg",
        "--interpret",
        "--const",
        "n=150",
        "--t-end",
        "0.1",
        "--stats",
        "-o",
        dir.join("out.csv").to_str().unwrap(),
    ]);
    let header = stats.lines().find(|l| l.starts_with("stats:")).unwrap();
    assert!(
        header.starts_with("stats: bdf, sparse LU, compressed Jacobian (")
            && header.ends_with(" passes), 300 states"),
        "{stats}"
    );
    assert!(count(&stats, "Jacobians") > 0, "{stats}");
    per_call(&stats, "per Jacobian");
}

#[test]
fn the_explicit_method_has_no_jacobian_to_time() {
    let stats = stats_of(&[
        "simulate",
        "models/msd.bg",
        "--interpret",
        "--method",
        "tsit45",
        "--t-end",
        "1",
        "--stats",
        "-o",
        temp_dir("stats", "tsit45")
            .join("out.csv")
            .to_str()
            .unwrap(),
    ]);
    assert!(stats.contains("stats: tsit45, 2 states"), "{stats}");
    assert_eq!(count(&stats, "Jacobians"), 0);
    assert_eq!(count(&stats, "LU factorisations"), 0);
    assert!(count(&stats, "right-hand sides") > count(&stats, "accepted steps"));
    assert_eq!(field(&stats, "per Jacobian"), "- (tsit45 uses none)");
    per_call(&stats, "per right-hand side");
}
