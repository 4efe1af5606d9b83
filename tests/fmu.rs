//! `bgc fmu`: the exported units checked by an independent FMI implementation, fmpy
//! (driven by `tests/fmu/drive.py`): its validation, its Model Exchange solver (CVode)
//! and its Co-Simulation master, against `bgc simulate` and `bgc activity`; the
//! directional derivative against the closed form and central differences; parameters
//! set before initialisation; two instances in one process; FMU states set back and
//! serialized; the descriptions and units of modelDescription.xml.
//!
//! fmpy is found through `$BGC_FMPY_PYTHON` (`.ci/run` installs it in a virtual
//! environment). Without it the tests print why and pass, except in CI (`CI=true`),
//! where a missing fmpy fails them.
//!
//! Each FMU is exported once and shared by the tests (the export compiles a crate).

mod common;

use bgc_runtime::plot::split_unit;
use common::{bgc, text};
use std::collections::{BTreeMap, BTreeSet};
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

/// A model whose comments describe some of its declarations, with markup, a
/// bidirectional override and a control character in them.
const DESCRIBED: &str = "// A mass on a spring: this header describes no declaration.

model described {
    // the body's mass <kg> & \"its\" load,
    // on two lines
    param m = 2 [kg];
    param k = 50 [N/m];    // stiffness \u{202e}desrever and a bell \u{7}
    param g = 9.81 [m/s^2];

    I mass = m;            // the body
    C spring = 1 / k;
    Se weight = -m * g;
    1 v;
    v -> mass;
    v -> spring;
    weight -> v;
    init spring.q = 0.1;

    output x = spring.q;   // how far the spring is compressed
    output v_body = mass.f;
}
";

fn described() -> &'static Path {
    static FMU: OnceLock<PathBuf> = OnceLock::new();
    FMU.get_or_init(|| {
        let model = scratch().join("described.bg");
        std::fs::write(&model, DESCRIBED).unwrap();
        export("described", model.to_str().unwrap(), &[])
    })
}

/// The unit's `modelDescription.xml`.
fn description_xml(fmu: &Path) -> String {
    let file = std::fs::File::open(fmu).unwrap();
    let mut archive = zip::ZipArchive::new(file).unwrap();
    let mut xml = String::new();
    std::io::Read::read_to_string(
        &mut archive.by_name("modelDescription.xml").unwrap(),
        &mut xml,
    )
    .unwrap();
    xml
}

/// What the description says of a variable: its description and unit (unescaped).
#[derive(Debug, Default)]
struct Declared {
    description: Option<String>,
    unit: Option<String>,
}

/// Every `ScalarVariable` by name, and the names `UnitDefinitions` declares, read with
/// an XML parser.
fn declarations(xml: &str) -> (BTreeMap<String, Declared>, BTreeSet<String>) {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut variables = BTreeMap::new();
    let mut units = BTreeSet::new();
    let mut current: Option<String> = None;
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e) => {
                let attrs: BTreeMap<String, String> = e
                    .attributes()
                    .map(|a| {
                        let a = a.unwrap();
                        let key = String::from_utf8(a.key.as_ref().to_vec()).unwrap();
                        (key, a.unescape_value().unwrap().into_owned())
                    })
                    .collect();
                match e.name().as_ref() {
                    b"ScalarVariable" => {
                        let name = attrs["name"].clone();
                        let declared = Declared {
                            description: attrs.get("description").cloned(),
                            unit: None,
                        };
                        variables.insert(name.clone(), declared);
                        current = Some(name);
                    }
                    b"Real" => {
                        let name = current.as_ref().expect("Real inside a ScalarVariable");
                        variables.get_mut(name).unwrap().unit = attrs.get("unit").cloned();
                    }
                    b"Unit" => {
                        units.insert(attrs["name"].clone());
                    }
                    _ => {}
                }
            }
            _ => {}
        }
    }
    (variables, units)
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
    // One file per call: tests that run the same FMU with the same settings run in
    // parallel threads, and must not read each other's half-written results.
    static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let run = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let out = scratch().join(format!("{name}-{kind}-{run}.csv"));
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
    for fmu in [msd(), quarter_car(), truck(), described()] {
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

/// The states, their derivatives and the outputs of the unit carry the units the
/// dimension checker gave them, activity and work J (the truck's units check), each
/// declared in `UnitDefinitions` (fmpy's validation checks that the declarations and
/// uses agree).
#[test]
fn states_derivatives_outputs_and_activity_carry_their_checked_units() {
    let (msd, msd_units) = declarations(&description_xml(msd()));
    for (name, unit) in [
        ("mass.p", "N·s"),
        ("der(mass.p)", "N"),
        ("spring.q", "m"),
        ("der(spring.q)", "m/s"),
        ("x", "m"),
        ("velocity", "m/s"),
        ("spring_force", "N"),
        ("k", "N/m"),
    ] {
        assert_eq!(msd[name].unit.as_deref(), Some(unit), "{name}");
        assert!(msd_units.contains(unit), "{unit} not declared");
    }
    let (truck, truck_units) = declarations(&description_xml(truck()));
    let activity: Vec<&String> = truck
        .keys()
        .filter(|n| n.starts_with("activity.") || n.starts_with("work."))
        .collect();
    assert!(activity.len() > 100, "{}", activity.len());
    for name in activity {
        assert_eq!(truck[name].unit.as_deref(), Some("J"), "{name}");
        assert_eq!(
            truck[&format!("der({name})")].unit.as_deref(),
            Some("W"),
            "der({name})"
        );
    }
    assert!(truck_units.contains("J") && truck_units.contains("W"));
    // Every unit used is declared, and every declared one used.
    for (variables, units) in [(&msd, &msd_units), (&truck, &truck_units)] {
        let used: BTreeSet<String> = variables.values().filter_map(|v| v.unit.clone()).collect();
        assert_eq!(&used, units);
    }
}

/// Descriptions come from the comments (the end of the declaring line, else the
/// `//` lines directly above), in submodels of imported files too; control and
/// bidirectional characters arrive as visible escapes and the markup as text; a
/// declaration without a comment has no description attribute.
#[test]
fn descriptions_come_from_the_comments() {
    let xml = description_xml(described());
    assert!(
        !xml.contains('\u{202e}') && !xml.contains('\u{7}'),
        "raw control characters in {xml}"
    );
    let (described, _) = declarations(&xml);
    let description = |name: &str| described[name].description.as_deref();
    assert_eq!(
        description("m"),
        Some("the body's mass <kg> & \"its\" load, on two lines")
    );
    assert_eq!(
        description("k"),
        Some("stiffness \\u{202e}desrever and a bell \\u{0007}")
    );
    assert_eq!(description("g"), None);
    assert_eq!(description("mass.p"), Some("momentum of mass: the body"));
    assert_eq!(description("spring.q"), Some("displacement of spring"));
    assert_eq!(description("x"), Some("how far the spring is compressed"));
    assert_eq!(description("v_body"), None);
    // A submodel's parameter, declared in an imported file, bound by the instance.
    let (quarter_car, _) = declarations(&description_xml(quarter_car()));
    let description = |name: &str| quarter_car[name].description.as_deref();
    assert_eq!(description("tyre.k"), Some("spring rate"));
    assert_eq!(
        description("m_s"),
        Some("sprung mass: a quarter of the body")
    );
    assert_eq!(description("g"), None);
    assert_eq!(description("body_velocity"), None);
}

/// An FMU state taken at t1 and set back repeats the run from t1 exactly, parameter
/// values included; so does one serialized and deserialized; a corrupt or truncated
/// buffer is refused with a logged message and leaves the instance usable.
#[test]
fn fmu_states_set_back_and_serialized_repeat_the_run() {
    let Some(python) = python() else { return };
    // (FMU, kind, t1, t2, step, the parameter changed, the rows from t1 to t2, the
    // parameter and state counts when the size is checked)
    let cases = [
        (msd(), "me", "0.5", "1", "0.01", "k=400", 50, Some((4, 2))),
        (msd(), "cs", "0.5", "1", "0.05", "k=400", 10, Some((4, 2))),
        (truck(), "cs", "0.5", "1", "0.05", "m_L=1450", 10, None),
    ];
    for (fmu, kind, t1, t2, dt, set, expected_rows, counts) in cases {
        let out = drive(
            python,
            &["state", fmu.to_str().unwrap(), kind, t1, t2, dt, set],
        );
        let what = format!("{} {kind}", fmu.display());
        let json = out.lines().last().unwrap_or_default();
        let result: serde_json::Value =
            serde_json::from_str(json).unwrap_or_else(|e| panic!("{what}: {e}: {out}"));
        let rows = |key: &str| matrix(&result[key]);
        let a = rows("a");
        assert_eq!(a.len(), expected_rows, "{what}");
        // The run moves on, so setting the state back is seen; the changed parameter
        // changes it, so restoring the parameters is seen.
        assert_ne!(
            a[0][1..].to_vec(),
            a[a.len() - 1][1..].to_vec(),
            "{what}: the run does not move"
        );
        assert_ne!(rows("changed"), a, "{what}: {set} changes nothing");
        for key in ["restored", "deserialized", "after"] {
            assert_eq!(rows(key), a, "{what}: the run after `{key}` differs");
        }
        assert_eq!(result["corrupt_refused"], true, "{what}");
        assert_eq!(result["truncated_refused"], true, "{what}");
        assert!(
            out.contains("fmi2DeSerializeFMUstate: the state's checksum does not match")
                && out.contains("fmi2DeSerializeFMUstate: the state has"),
            "{what}: the refusals are not logged:\n{out}"
        );
        if let Some((parameters, states)) = counts {
            // The documented layout: 53 bytes of header and checksum, 9 a parameter,
            // 8 a state.
            assert_eq!(result["size"], 53 + 9 * parameters + 8 * states, "{what}");
        }
    }
}
