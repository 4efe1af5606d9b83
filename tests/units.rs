//! Units on the command line: `bgc beam` numbers with units (the thesis rail's weight
//! density refused as a mass density), `bgc --unit-check warn`, and units in the outputs.

mod common;
use common::{bgc, json_of, temp_dir, text};

const RAIL: [&str; 8] = [
    "beam",
    "--length",
    "5.283",
    "--E",
    "200e9[Pa]",
    "--box",
    "0.162,0.2604,0.0508",
    "--json",
];

fn first_flexible_hz(density: &[&str]) -> f64 {
    let mut args = RAIL.to_vec();
    args.extend_from_slice(density);
    args.extend_from_slice(&["--modes", "1"]);
    let out = bgc(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    v["modes"][2]["analytic"]["hz"].as_f64().unwrap()
}

#[test]
fn the_rail_with_a_weight_density_as_mass_density_is_refused() {
    // The thesis's box-section rail: steel's weight density, 76812.3 N/m^3, is not a
    // mass density.
    let mut args = RAIL.to_vec();
    args.extend_from_slice(&["--density", "76812.3[N/m^3]"]);
    let out = bgc(&args);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("is a weight density"), "{err}");
    assert!(
        err.contains("--density is a mass density (kg/m^3)"),
        "{err}"
    );
    assert!(err.contains("divide by g = 9.81 m/s^2"), "{err}");
    assert!(err.contains("= 7830 kg/m^3"), "{err}");

    // With the mass density, in any unit of its dimension, the first bending mode is
    // 52.76 Hz; given as a weight density under its own option, the same.
    for density in [
        ["--density", "7830[kg/m^3]"],
        ["--density", "7.83[g/cm^3]"],
        ["--density", "7830"],
        ["--weight-density", "76812.3[N/m^3]"],
    ] {
        let hz = first_flexible_hz(&density);
        assert!((hz - 52.76).abs() < 0.005, "{density:?}: {hz}");
    }
    // The slip itself, a weight density typed as a bare mass density, gives the
    // thesis's frequencies, sqrt(9.81) lower: what units on the number prevent.
    let slip = first_flexible_hz(&["--density", "76812.3"]);
    assert!((slip * 9.81f64.sqrt() - 52.76).abs() < 0.01, "{slip}");

    // A unit of the wrong dimension, and an unknown unit, are refused.
    for (flag, value, says) in [
        ("--length", "5.283[kg]", "is kg, but this option is in m"),
        ("--length", "5.283[metre]", "unknown unit `metre`"),
    ] {
        let out = bgc(&["beam", flag, value, "--rhoA", "1", "--EI", "1"]);
        assert_eq!(out.status.code(), Some(2));
        assert!(text(&out.stderr).contains(says), "{}", text(&out.stderr));
    }
    let out = bgc(&[
        "beam", "--length", "5283[mm]", "--rhoA", "255.516", "--EI", "5.519e5", "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert!((v["modes"][2]["analytic"]["hz"].as_f64().unwrap() - 5.93).abs() < 0.005);
}

#[test]
fn units_warn_lets_a_model_under_construction_through() {
    let model = "grammar/tests/units/tf_mismatch.bg";
    let strict = bgc(&["check", model]);
    assert_eq!(strict.status.code(), Some(1));
    assert!(text(&strict.stderr).contains("error: `r` is m but the modulus of TF `wheel`"));
    let warn = bgc(&["--unit-check", "warn", "check", model]);
    assert!(warn.status.success(), "{}", text(&warn.stderr));
    let all = text(&warn.stderr) + &text(&warn.stdout);
    assert!(
        all.contains("warning: `r` is m but the modulus of TF `wheel`"),
        "{all}"
    );
}

/// The CSV header of `bgc simulate ARGS` and its first data row.
fn simulated_header(args: &[&str]) -> (Vec<String>, Vec<f64>) {
    let out = bgc(args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let csv = text(&out.stdout);
    let mut lines = csv.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let row = lines
        .next()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    (header, row)
}

#[test]
fn the_simulate_header_carries_the_checked_units_and_bare_names_select() {
    let run = [
        "simulate",
        "models/truck.bg",
        "--interpret",
        "--t-end",
        "0.02",
    ];
    let (header, _) = simulated_header(&[&run[..], &["--dt", "0.01"]].concat());
    assert_eq!(header[0], "time [s]");
    for expected in [
        "v_x [m/s]",
        "Fz_front [N]",
        "payload_acc [m/s^2]",
        "front.tyre.tyre.q [m]",
        "frame.pitch_inertia.p [N·m·s]",
        // Dimensionless (rad): the bare name.
        "pitch",
    ] {
        assert!(
            header.iter().any(|h| h == expected),
            "no `{expected}` in {header:?}"
        );
    }
    // `--columns` takes the bare names (or the headers as written); `--plain-header`
    // gives the bare names back, with the same numbers.
    let selected = [&run[..], &["--dt", "0.01", "--columns", "v_x,Fz_front [N]"]].concat();
    let (header, row) = simulated_header(&selected);
    assert_eq!(header, ["time [s]", "v_x [m/s]", "Fz_front [N]"]);
    let (plain, plain_row) = simulated_header(&[&selected[..], &["--plain-header"]].concat());
    assert_eq!(plain, ["time", "v_x", "Fz_front"]);
    assert_eq!(row, plain_row);
    // `bgc plot` reads the units back: bare names pick `v_x [m/s]` and `time [s]`.
    let dir = temp_dir("units", "plot");
    let (csv, svg) = (dir.join("truck.csv"), dir.join("truck.svg"));
    let written = [&selected[..], &["-o", csv.to_str().unwrap()]].concat();
    assert!(bgc(&written).status.success());
    let out = bgc(&[
        "plot",
        csv.to_str().unwrap(),
        "--columns",
        "v_x",
        "--x",
        "time",
        "-o",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let drawn = std::fs::read_to_string(&svg).unwrap();
    assert!(
        drawn.contains("v_x [m/s]") && drawn.contains("time [s]"),
        "{drawn}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A bond of an activity report: its name, effort unit and flow unit.
type BondUnits = (String, Option<String>, Option<String>);

/// `(effort unit, flow unit)` of every bond of an activity report, and its energy unit.
fn report_units(args: &[&str]) -> (Option<String>, Vec<BondUnits>) {
    let report: serde_json::Value = json_of(&bgc(args));
    let unit = |v: &serde_json::Value| v.as_str().map(String::from);
    let bonds = report["bonds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| {
            (
                b["name"].as_str().unwrap().to_string(),
                unit(&b["effort_unit"]),
                unit(&b["flow_unit"]),
            )
        })
        .collect();
    (unit(&report["energy_unit"]), bonds)
}

#[test]
fn the_activity_report_carries_energy_and_bond_units() {
    // The compiled msd (codegen's ModelInfo): forces and velocities, activities in J.
    let (energy, bonds) = report_units(&["activity", "models/msd.bg", "--json"]);
    assert_eq!(energy.as_deref(), Some("J"));
    assert_eq!(bonds.len(), 4);
    for (name, effort, flow) in &bonds {
        assert_eq!(
            (effort.as_deref(), flow.as_deref()),
            (Some("N"), Some("m/s")),
            "{name}"
        );
    }
    // The interpreted RLC circuit: volts and amperes.
    let (energy, bonds) = report_units(&["activity", "models/rlc.bg", "--interpret", "--json"]);
    assert_eq!(energy.as_deref(), Some("J"));
    assert!(!bonds.is_empty());
    for (name, effort, flow) in &bonds {
        assert_eq!(
            (effort.as_deref(), flow.as_deref()),
            (Some("V"), Some("A")),
            "{name}"
        );
    }
    // The text says it too: the summary's energies and the bonds section's columns.
    let out = bgc(&[
        "activity",
        "models/msd.bg",
        "--interpret",
        "--section",
        "bonds",
    ]);
    let report = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        report.contains("total activity") && report.contains(" J\n"),
        "{report}"
    );
    assert!(
        report.contains("activity [J]") && report.contains("effort  flow"),
        "{report}"
    );
    assert!(
        report
            .lines()
            .any(|l| l.contains("force->v") && l.ends_with("N       m/s")),
        "{report}"
    );
}

#[test]
fn equilibrium_values_carry_their_units() {
    let v: serde_json::Value = json_of(&bgc(&["equilibrium", "models/msd.bg", "--json"]));
    let unit_of = |section: &str, name: &str| {
        v[section]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["name"] == name)
            .unwrap_or_else(|| panic!("no {name} in {section}"))["unit"]
            .as_str()
            .map(String::from)
    };
    assert_eq!(unit_of("states", "spring.q").as_deref(), Some("m"));
    assert_eq!(unit_of("forces", "spring.e").as_deref(), Some("N"));
    assert_eq!(unit_of("outputs", "velocity").as_deref(), Some("m/s"));
    assert_eq!(unit_of("parameters", "k").as_deref(), Some("N/m"));
    let out = bgc(&["equilibrium", "models/msd.bg"]);
    let report = text(&out.stdout);
    assert!(
        report
            .lines()
            .any(|l| l.trim_start().starts_with("spring.e") && l.ends_with(" N")),
        "{report}"
    );
}

#[test]
fn a_sweep_records_its_columns_units_in_sweep_json_and_keeps_bare_names() {
    let dir = temp_dir("units", "sweep");
    let out = bgc(&[
        "sweep",
        "models/msd.bg",
        "--interpret",
        "--grid",
        "k=100,200",
        "--metric",
        "max_abs:x",
        "--metric",
        "rms:velocity",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let points = std::fs::read_to_string(dir.join("points.csv")).unwrap();
    assert_eq!(
        points.lines().next().unwrap(),
        "point,k,max_abs:x,rms:velocity,steps,status,error"
    );
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(
        record["units"],
        serde_json::json!({"k": "N/m", "max_abs:x": "m", "rms:velocity": "m/s"})
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
