//! `bgc fmu`: the exported units checked by an independent FMI implementation, fmpy
//! (driven by `tests/fmu/drive.py`): its validation, its Model Exchange solver (CVode)
//! and its Co-Simulation master, against `bgc simulate` and `bgc activity`; the
//! directional derivative against the closed form and central differences; parameters
//! set before initialisation; two instances in one process.
//!
//! fmpy is found through `$BGC_FMPY_PYTHON` (`.ci/run` installs it in a virtual
//! environment). Without it the tests print why and pass, except in CI (`CI=true`),
//! where a missing fmpy fails them.
//!
//! Each FMU is exported once and shared by the tests (the export compiles a crate).

mod common;

use bgc_runtime::plot::split_unit;
use common::{bgc, text};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Tight tolerances on both sides: the runs must agree to 1e-6 relative.
const RTOL: &str = "1e-10";
const ATOL: &str = "1e-13";

fn python() -> Option<&'static Path> {
    static PYTHON: OnceLock<Option<PathBuf>> = OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let found = std::env::var_os("BGC_FMPY_PYTHON")
                .filter(|p| !p.is_empty())
                .map(PathBuf::from)
                .filter(|p| {
                    Command::new(p)
                        .args(["-c", "import fmpy"])
                        .output()
                        .is_ok_and(|o| o.status.success())
                });
            if found.is_none() {
                let reason = "no fmpy: set BGC_FMPY_PYTHON to a Python with fmpy installed \
                              (python3 -m venv v && v/bin/pip install fmpy)";
                if std::env::var("CI").is_ok_and(|v| v == "true") {
                    panic!("{reason}");
                }
                eprintln!("skipped: {reason}");
            }
            found
        })
        .as_deref()
}

fn scratch() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fmu-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `bgc fmu MODEL ARGS -o <scratch>/NAME.fmu`, once per name.
fn export(name: &str, model: &str, args: &[&str]) -> PathBuf {
    let out = scratch().join(format!("{name}.fmu"));
    let mut all = vec!["fmu", model];
    all.extend_from_slice(args);
    all.extend_from_slice(&["-o", out.to_str().unwrap()]);
    let run = bgc(&all);
    assert!(run.status.success(), "{}", text(&run.stderr));
    out
}

fn msd() -> &'static Path {
    static FMU: OnceLock<PathBuf> = OnceLock::new();
    FMU.get_or_init(|| export("msd", "models/msd.bg", &[]))
}
fn quarter_car() -> &'static Path {
    static FMU: OnceLock<PathBuf> = OnceLock::new();
    FMU.get_or_init(|| export("quarter_car", "models/quarter_car.bg", &[]))
}
fn truck() -> &'static Path {
    static FMU: OnceLock<PathBuf> = OnceLock::new();
    FMU.get_or_init(|| export("truck", "models/truck.bg", &["--activity"]))
}

fn drive(python: &Path, args: &[&str]) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmu/drive.py");
    let out = Command::new(python)
        .arg(script)
        .args(args)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "drive.py {args:?}:\n{}",
        text(&out.stderr)
    );
    text(&out.stdout)
}

struct Table {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Table {
    fn parse(csv: &str) -> Table {
        let mut lines = csv.lines();
        let columns = lines
            .next()
            .unwrap()
            .split(',')
            .map(|c| split_unit(c.trim_matches('"')).0)
            .collect();
        let rows = lines
            .filter(|l| !l.is_empty())
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        Table { columns, rows }
    }
    fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

/// fmpy's run (`me` or `cs`) of an FMU, with start values.
fn fmpy_run(fmu: &Path, kind: &str, t_end: &str, dt: &str, set: &[&str]) -> Table {
    let python = python().unwrap();
    let name = fmu.file_stem().unwrap().to_string_lossy();
    let out = scratch().join(format!("{name}-{kind}-{}.csv", set.join("_")));
    let mut args = vec![
        "simulate",
        fmu.to_str().unwrap(),
        kind,
        t_end,
        dt,
        RTOL,
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(set);
    drive(python, &args);
    Table::parse(&std::fs::read_to_string(out).unwrap())
}

/// `bgc simulate MODEL` at the same tolerances and output times.
fn bgc_run(model: &str, t_end: &str, dt: &str, set: &[&str]) -> Table {
    let mut args = vec![
        "simulate", model, "--t-end", t_end, "--dt", dt, "--rtol", RTOL, "--atol", ATOL,
    ];
    for s in set {
        args.extend_from_slice(&["--set", s]);
    }
    let out = bgc(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    Table::parse(&text(&out.stdout))
}

/// Every column of `fmu` that `reference` has agrees to 1e-6 relative to the column's
/// largest magnitude, at the same times; returns how many columns were compared.
fn assert_matches(fmu: &Table, reference: &Table, what: &str) -> usize {
    let times = fmu.column("time").unwrap();
    let reference_times = reference.column("time").unwrap();
    assert_eq!(times.len(), reference_times.len(), "{what}: sample count");
    for (a, b) in times.iter().zip(&reference_times) {
        assert!((a - b).abs() < 1e-9, "{what}: times {a} and {b}");
    }
    let mut compared = 0;
    for name in fmu.columns.iter().filter(|c| *c != "time") {
        let Some(expected) = reference.column(name) else {
            continue;
        };
        let got = fmu.column(name).unwrap();
        let scale = expected.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for ((t, g), e) in times.iter().zip(&got).zip(&expected) {
            assert!(
                (g - e).abs() <= 1e-6 * scale + 1e-12,
                "{what}: `{name}` at t = {t}: FMU {g}, bgc simulate {e} (scale {scale})"
            );
        }
        compared += 1;
    }
    compared
}

#[test]
fn fmpy_validates_every_export() {
    let Some(python) = python() else { return };
    for fmu in [msd(), quarter_car(), truck()] {
        let problems = drive(python, &["validate", fmu.to_str().unwrap()]);
        assert!(problems.trim().is_empty(), "{}: {problems}", fmu.display());
    }
}

#[test]
fn model_exchange_and_co_simulation_match_bgc_simulate() {
    if python().is_none() {
        return;
    }
    for (fmu, model, t_end, dt) in [
        (msd(), "models/msd.bg", "2", "0.05"),
        (quarter_car(), "models/quarter_car.bg", "2", "0.01"),
        (truck(), "models/truck.bg", "5", "0.01"),
    ] {
        let reference = bgc_run(model, t_end, dt, &[]);
        for kind in ["me", "cs"] {
            let run = fmpy_run(fmu, kind, t_end, dt, &[]);
            let compared = assert_matches(&run, &reference, &format!("{model} {kind}"));
            assert!(compared > 0, "{model}: no output compared");
        }
    }
}

#[test]
fn truck_activity_outputs_match_bgc_activity() {
    if python().is_none() {
        return;
    }
    let out = bgc(&[
        "activity",
        "models/truck.bg",
        "--t-end",
        "5",
        "--rtol",
        RTOL,
        "--atol",
        ATOL,
        "--json",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let bonds = report["bonds"].as_array().unwrap();
    let total = report["total_activity"].as_f64().unwrap();
    assert!(bonds.len() > 50 && total > 0.0);
    for kind in ["me", "cs"] {
        let run = fmpy_run(truck(), kind, "5", "0.01", &[]);
        for bond in bonds {
            let name = bond["name"].as_str().unwrap();
            for (column, key) in [("activity", "activity"), ("work", "work")] {
                let got = *run
                    .column(&format!("{column}.{name}"))
                    .unwrap_or_else(|| panic!("no column {column}.{name}"))
                    .last()
                    .unwrap();
                let expected = bond[key].as_f64().unwrap();
                // Relative to the bond's own activity, with a floor of the solver's
                // error on the total (rtol 1e-10 of it).
                let scale = bond["activity"].as_f64().unwrap().max(1e-4 * total);
                assert!(
                    (got - expected).abs() <= 1e-6 * scale,
                    "{kind}: {column} of `{name}`: FMU {got}, bgc activity {expected}"
                );
            }
        }
    }
}

#[test]
fn a_parameter_set_before_initialisation_takes_effect() {
    if python().is_none() {
        return;
    }
    let default = bgc_run("models/msd.bg", "1", "0.05", &[]);
    let stiff = bgc_run("models/msd.bg", "1", "0.05", &["k=400"]);
    let x_default = default.column("x").unwrap();
    let x_stiff = stiff.column("x").unwrap();
    assert!(
        (x_default[10] - x_stiff[10]).abs() > 1e-3,
        "k must change the run for this test to mean anything"
    );
    for kind in ["me", "cs"] {
        let run = fmpy_run(msd(), kind, "1", "0.05", &["k=400"]);
        assert_matches(&run, &stiff, &format!("msd {kind} k=400"));
        // A derived quantity follows too: the static deflection F / k.
        let x = run.column("x").unwrap();
        assert!((x[x.len() - 1] - 1.0 / 400.0).abs() < 1e-3, "{x:?}");
    }
}

fn jacobian(fmu: &Path, at: &str, set: &[&str]) -> serde_json::Value {
    let mut args = vec!["jacobian", fmu.to_str().unwrap(), at];
    args.extend_from_slice(set);
    serde_json::from_str(&drive(python().unwrap(), &args)).unwrap()
}

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn the_directional_derivative_is_the_exact_jacobian() {
    if python().is_none() {
        return;
    }
    // The mass-spring-damper in closed form: states (p, q), dp/dt = F - k q - c p / m,
    // dq/dt = p / m; with m = 1, c = 2 and k set to 400 before initialisation.
    let msd = jacobian(msd(), "0.3,-0.2", &["k=400"]);
    let exact = [[-2.0, -400.0], [1.0, 0.0]];
    let directional = matrix(&msd["directional"]);
    for (i, row) in exact.iter().enumerate() {
        for (j, e) in row.iter().enumerate() {
            assert!(
                (directional[i][j] - e).abs() < 1e-12,
                "msd J[{i}][{j}] = {}, closed form {e}",
                directional[i][j]
            );
        }
    }
    // The truck, every state, against central differences of fmi2GetDerivatives; and
    // every nonzero entry is among the ModelStructure's dependencies.
    let truck = jacobian(truck(), "all", &[]);
    let directional = matrix(&truck["directional"]);
    let differences = matrix(&truck["differences"]);
    let dependencies = matrix(&truck["dependencies"]);
    assert!(directional.len() > 10);
    for (i, (d, f)) in directional.iter().zip(&differences).enumerate() {
        let scale = f.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for (j, (a, b)) in d.iter().zip(f).enumerate() {
            assert!(
                (a - b).abs() <= 1e-5 * scale,
                "truck J[{i}][{j}]: directional {a}, differences {b}"
            );
            if *a != 0.0 {
                assert!(
                    dependencies[i].contains(&(j as f64)),
                    "truck J[{i}][{j}] = {a} but state {j} is not among the dependencies {:?}",
                    dependencies[i]
                );
            }
        }
    }
}

#[test]
fn two_instances_in_one_process_are_independent() {
    let Some(python) = python() else { return };
    let a = scratch().join("pair-a.csv");
    let b = scratch().join("pair-b.csv");
    drive(
        python,
        &[
            "pair",
            msd().to_str().unwrap(),
            "1",
            "0.05",
            "k=400",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
        ],
    );
    let read = |p: &Path| Table::parse(&std::fs::read_to_string(p).unwrap());
    assert_matches(
        &read(&a),
        &bgc_run("models/msd.bg", "1", "0.05", &[]),
        "instance A",
    );
    assert_matches(
        &read(&b),
        &bgc_run("models/msd.bg", "1", "0.05", &["k=400"]),
        "instance B (k=400)",
    );
}

#[test]
fn usage_and_export_errors() {
    // No output file: a usage error.
    let out = bgc(&["fmu", "models/msd.bg"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let out = bgc(&["fmu", "models/msd.bg", "--kind", "xx", "-o", "x.fmu"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    // A model without states has nothing for fmi2DoStep to integrate: refused by name
    // before anything is built, and no file written.
    let dir = scratch();
    let model = dir.join("still.bg");
    std::fs::write(
        &model,
        "model still {\n    Se s = 1;\n    R d = 2;\n    s -> d;\n    output e = d.e;\n}\n",
    )
    .unwrap();
    let fmu = dir.join("still.fmu");
    let out = bgc(&["fmu", model.to_str().unwrap(), "-o", fmu.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains("has no states") && stderr.contains("--kind me"),
        "{stderr}"
    );
    assert!(!fmu.exists());
}

/// The states and outputs of the unit carry the units the dimension checker gave
/// them, each declared in `UnitDefinitions` (fmpy's validation checks that the
/// declarations and uses agree).
#[test]
fn states_and_outputs_carry_their_checked_units() {
    let file = std::fs::File::open(msd()).unwrap();
    let mut archive = zip::ZipArchive::new(file).unwrap();
    let mut xml = String::new();
    std::io::Read::read_to_string(
        &mut archive.by_name("modelDescription.xml").unwrap(),
        &mut xml,
    )
    .unwrap();
    let unit_of = |name: &str| -> Option<String> {
        let at = xml.find(&format!("name=\"{name}\""))?;
        let element = &xml[at..at + xml[at..].find("</ScalarVariable>")?];
        let u = element.find("unit=\"")? + 6;
        Some(element[u..u + element[u..].find('"')?].to_string())
    };
    for (name, unit) in [
        ("mass.p", "N·s"),
        ("spring.q", "m"),
        ("x", "m"),
        ("velocity", "m/s"),
        ("spring_force", "N"),
        ("k", "N/m"),
    ] {
        assert_eq!(unit_of(name).as_deref(), Some(unit), "{name}");
        assert!(xml.contains(&format!("<Unit name=\"{unit}\"")), "{unit}");
    }
}
