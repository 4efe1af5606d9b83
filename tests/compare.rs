//! `bgc compare` as a user runs it: a model against itself, an output shifted by a
//! known constant, the rigid against the flexible truck checked against the same
//! comparison of the hand-written reference trucks, the CSV, and bad input.

mod common;
use common::text;
use std::path::PathBuf;

use bgc_reference_models::truck::Truck;
use bgc_runtime::compare::{compare, Side};
use bgc_runtime::solve::{Initial, Method, Output as Sampling, SolveOptions};
use bgc_runtime::Model;
use serde_json::Value;

// `bgc` runs `compare` and `linearize` on the interpreter: the checks of the numbers,
// which do not depend on the backend, need no compiled simulator per model.
// `bgc_compiled` runs the default backend (the compiled simulator, built on first use
// into the shared target directory, then cached).
use common::{bgc as bgc_compiled, bgc_interpreted as bgc};

fn temp_file(name: &str, contents: &str) -> PathBuf {
    let path = common::temp_dir("compare", name).join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

fn json_ok(args: &[&str]) -> Vec<Value> {
    common::json_of(&bgc(args))
}

fn field(v: &Value, name: &str) -> f64 {
    v[name]
        .as_f64()
        .unwrap_or_else(|| panic!("no number `{name}` in {v}"))
}

/// A mass on a spring and damper, pushed by a force; `y` is its position plus
/// `offset` (a literal in the file, so two files differ only there).
fn oscillator(offset: &str) -> String {
    format!(
        "model oscillator {{
    param m = 1 [kg];
    param k = 100 [N/m];
    param c = 2 [N*s/m];
    param F = 1 [N];
    Se force = F * sin(7 * t);
    1 v;
    I mass = m;
    C spring = 1 / k;
    R damper = c;
    force -> v;
    v -> mass;
    v -> spring;
    v -> damper;
    output y = spring.q + {offset};
    output velocity = mass.f;
}}
"
    )
}

#[test]
fn a_model_against_itself_has_zero_residual_sums() {
    let out = json_ok(&[
        "compare",
        "tests/textbook/quarter_car.bg",
        "tests/textbook/quarter_car.bg",
        "--t-end",
        "3",
        "--json",
    ]);
    assert_eq!(out.len(), 2, "every common output: {out:?}");
    for o in &out {
        assert_eq!(field(o, "rs"), 0.0, "{o}");
        assert_eq!(field(o, "rs_normalised"), 0.0, "{o}");
        assert_eq!(field(o, "max_abs_diff"), 0.0, "{o}");
        assert!(o["t_max_diff"].is_number());
    }
}

#[test]
fn an_output_shifted_by_a_constant_gives_the_constant_times_t() {
    let a = temp_file("shift_a.bg", &oscillator("0"));
    let b = temp_file("shift_b.bg", &oscillator("0.125"));
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    let out = json_ok(&[
        "compare",
        a,
        b,
        "--outputs",
        "y,velocity",
        "--t-end",
        "2.5",
        "--json",
    ]);
    assert_eq!(out[0]["output"], "y");
    let rs = field(&out[0], "rs");
    assert!((rs - 0.125 * 2.5).abs() < 1e-12, "RS = {rs}");
    assert!((field(&out[0], "max_abs_diff") - 0.125).abs() < 1e-15);
    assert_eq!(out[1]["output"], "velocity");
    assert_eq!(field(&out[1], "rs"), 0.0);
    // The other way round, the normalisation is the shifted output's integral.
    let back = json_ok(&[
        "compare",
        b,
        a,
        "--outputs",
        "y",
        "--t-end",
        "2.5",
        "--json",
    ]);
    let norm = field(&back[0], "integral_abs_a");
    assert!(norm > 0.125 * 2.5 * 0.9, "{norm}");
    assert!((field(&back[0], "rs_normalised") - 0.125 * 2.5 / norm).abs() < 1e-12);
}

#[test]
fn csv_writes_both_trajectories_on_one_grid() {
    let a = temp_file("csv_a.bg", &oscillator("0"));
    let b = temp_file("csv_b.bg", &oscillator("0.5"));
    let csv = temp_file("both.csv", "");
    let out = bgc(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--outputs",
        "y",
        "--t-end",
        "1",
        "--dt",
        "0.1",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("RS"), "{}", text(&out.stdout));
    let mut reader = csv::Reader::from_path(&csv).unwrap();
    // Headers as `simulate` writes them: each side's checked unit.
    assert_eq!(
        reader.headers().unwrap(),
        vec!["time [s]", "A:y [m]", "B:y [m]"]
    );
    let rows: Vec<Vec<f64>> = reader
        .records()
        .map(|r| r.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 11);
    for r in &rows {
        assert!((r[2] - r[1] - 0.5).abs() < 1e-12, "{r:?}");
    }
}

/// The rigid against the flexible truck, over 20 s: `bgc compare` on `models/truck.bg`
/// gives the residual sums that the same comparison of the hand-written reference
/// trucks gives.
#[test]
fn rigid_against_flexible_truck_agrees_with_the_reference_models() {
    let (t_end, rtol) = (20.0, 1e-8);
    let out = json_ok(&[
        "compare",
        "models/truck.bg",
        "models/truck.bg",
        "--const-b",
        "n_flex=0",
        "--outputs",
        "v_x,pitch,payload_acc",
        "--t-end",
        "20",
        "--rtol",
        "1e-8",
        "--atol",
        "1e-10",
        "--json",
    ]);
    let (flexible, rigid) = (Truck::flexible(), Truck::rigid());
    let kf = flexible.prepare(&vec![None; flexible.info().parameters.len()]);
    let kr = rigid.prepare(&vec![None; rigid.info().parameters.len()]);
    let (xf, xr) = (
        flexible.static_equilibrium(&kf).unwrap(),
        rigid.static_equilibrium(&kr).unwrap(),
    );
    let (initial_f, initial_r) = (Initial::Given(xf), Initial::Given(xr));
    let outputs: Vec<(String, usize, usize)> = ["v_x", "theta", "payload_acc"]
        .iter()
        .map(|name| {
            let i = flexible.info().output_index(name).unwrap();
            let j = rigid.info().output_index(name).unwrap();
            (name.to_string(), i, j)
        })
        .collect();
    let reference = compare(
        Side {
            model: &flexible,
            k: &kf,
            initial: &initial_f,
        },
        Side {
            model: &rigid,
            k: &kr,
            initial: &initial_r,
        },
        &outputs,
        &SolveOptions {
            method: Method::Bdf,
            rtol,
            atol: 1e-10,
            t_end,
            output: Sampling::Grid(0.02),
            max_step: Some(0.02),
            ..SolveOptions::default()
        },
    )
    .unwrap();
    assert!(reference.failure.is_none());
    for (b, r) in out.iter().zip(&reference.outputs) {
        let (rs_b, rs_r) = (field(b, "rs"), r.rs);
        println!("{}: bgc RS {rs_b:.6e}, reference RS {rs_r:.6e}", r.output);
        assert!(rs_r > 0.0);
        assert!(
            (rs_b - rs_r).abs() < 1e-4 * rs_r,
            "{}: {rs_b} vs {rs_r}",
            r.output
        );
        let (n_b, n_r) = (field(b, "rs_normalised"), r.rs_normalised);
        assert!((n_b - n_r).abs() < 1e-4 * n_r);
    }
}

#[test]
fn bad_input_is_named() {
    let a = temp_file("bad_a.bg", &oscillator("0"));
    let a = a.to_str().unwrap();
    // An output missing from one model, with a suggestion.
    let out = bgc(&["compare", a, "models/msd.bg", "--outputs", "y,velocty"]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("model B (`msd`) has no output `y`"), "{err}");
    assert!(
        err.contains("no output `velocty` (did you mean `velocity`?)"),
        "{err}"
    );
    // No outputs in common.
    let out = bgc(&["compare", a, "tests/textbook/quarter_car.bg"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("no outputs in common"),
        "{}",
        text(&out.stderr)
    );
    // A parameter only one model has.
    let out = bgc(&[
        "compare",
        a,
        "models/msd.bg",
        "--outputs",
        "velocity",
        "--set",
        "m=2",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "both have m: {}",
        text(&out.stderr)
    );
    let out = bgc(&[
        "compare",
        a,
        "models/msd.bg",
        "--outputs",
        "velocity",
        "--set",
        "zz=1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("unknown parameter `zz`"));
    let b = temp_file(
        "bad_b.bg",
        &oscillator("0").replace("param F = 1 [N];", "param F = 1 [N];\n    param extra = 1;"),
    );
    let out = bgc(&["compare", a, b.to_str().unwrap(), "--set", "extra=2"]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("only model B has the parameter `extra`"),
        "{err}"
    );
    // A model that does not compile: its diagnostics, exit 1.
    let broken = temp_file("broken.bg", "model broken { I x = ; }\n");
    let out = bgc(&["compare", a, broken.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("broken.bg:1:"),
        "{}",
        text(&out.stderr)
    );
    // An equilibrium that does not exist: exit 1.
    let out = bgc(&[
        "compare",
        "tests/textbook/dc_motor.bg",
        "tests/textbook/dc_motor.bg",
        "--init",
        "equilibrium",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("static equilibrium not found"),
        "{}",
        text(&out.stderr)
    );
}

/// The default backend: `bgc compare` builds one simulator that holds both trucks and
/// runs the comparison in it. Its residual sums are the interpreter's to the solver's
/// tolerance (the generated and interpreted equations agree to 1e-12, so the two
/// solves differ only by rounding), and the compiled backend refuses bad input before
/// it builds anything, as the interpreter does.
#[test]
fn compiled_and_interpreted_give_the_same_residual_sums_on_the_truck() {
    let words = [
        "compare",
        "models/truck.bg",
        "models/truck.bg",
        "--const-b",
        "n_flex=0",
        "--outputs",
        "v_x,pitch,payload_acc",
        "--t-end",
        "10",
        "--rtol",
        "1e-8",
        "--atol",
        "1e-10",
        "--json",
    ];
    let compiled: Vec<Value> = common::json_of(&bgc_compiled(&words));
    let interpreted = json_ok(&words);
    assert_eq!(compiled.len(), 3);
    for (c, i) in compiled.iter().zip(&interpreted) {
        assert_eq!(c["output"], i["output"]);
        for name in ["rs", "rs_normalised", "max_abs_diff"] {
            let (x, y) = (field(c, name), field(i, name));
            println!(
                "{} {name}: compiled {x:.9e}, interpreted {y:.9e}",
                c["output"]
            );
            assert!(y > 0.0, "the trucks differ: {i}");
            assert!(
                (x - y).abs() <= 1e-6 * y,
                "{} {name}: {x} vs {y}",
                c["output"]
            );
        }
    }
    // The table names both variants.
    let mut table = words.to_vec();
    table.pop();
    let out = bgc_compiled(&table);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("B: models/truck.bg (n_flex=0) `truck`"),
        "{stdout}"
    );
    // An unknown output is refused before a build, with the same message.
    let out = bgc_compiled(&[
        "compare",
        "models/truck.bg",
        "models/truck.bg",
        "--const-b",
        "n_flex=0",
        "--outputs",
        "pitchh",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("did you mean `pitch`?"), "{err}");
    assert!(!err.contains("compiling"), "{err}");
}
