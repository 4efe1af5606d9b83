//! Units on the command line: `bgc beam` numbers with units (the thesis rail's weight
//! density refused as a mass density), `bgc --unit-check warn`, and units in the outputs.

mod common;
use common::{bgc, text};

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
