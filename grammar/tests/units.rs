//! Units and dimensions through the front end (`bgc_lang::units`).
//!
//! - `tests/units/*.bg`: one unit error each; the header says what it tests and the
//!   `// expect: error: ...` line it must report; the snapshot pins the rest.
//! - Every bundled model (`models/`, `codegen/example/models/`) checks clean under
//!   the strict policy, and the models in `models/` carry a unit on every parameter.
//! - The checked units reach `ModelInfo` (states, outputs, parameters, bonds).
//! - A table file's header units (`t [s], v [m/s]`) are checked against the
//!   declaration, or declare the columns' units.
//! - `units warn;` turns the contradictions into warnings; the dimensions then say the
//!   units do not check (`Dimensions::consistent`), as they say of a clean model that
//!   they do.

use bgc_lang::driver::{front_end, Until};

mod common;
use common::{bg_files, check_expectations};

#[test]
fn unit_errors_are_reported_at_the_expression() {
    let files = bg_files("tests/units");
    assert!(files.len() >= 6, "unit corpus missing");
    for path in files {
        let out = front_end(&path, &[], Until::System);
        let rendered = out.rendered();
        assert!(out.has_errors(), "{} has no errors", path.display());
        assert!(
            out.system.is_none(),
            "{}: a system despite errors",
            path.display()
        );
        check_expectations(&path, &rendered);
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        insta::assert_snapshot!(format!("units_{name}"), rendered);
    }
}

#[test]
fn every_bundled_model_checks_clean() {
    let mut files = bg_files("../models");
    files.extend(bg_files("../codegen/example/models"));
    assert!(files.len() >= 10);
    for path in &files {
        let out = front_end(path, &[], Until::System);
        assert!(!out.has_errors(), "{}:\n{}", path.display(), out.rendered());
        let text = std::fs::read_to_string(path).unwrap();
        if !text.contains("units warn;") {
            let rendered = out.rendered();
            assert!(
                !rendered.contains("dimensions do not match") && !rendered.contains("has no unit"),
                "{}:\n{rendered}",
                path.display()
            );
        }
    }
    // The models a user starts from carry a unit on every parameter they declare.
    let mut declared = bg_files("../models");
    declared.extend(bg_files("../models/lib"));
    for path in declared {
        let text = std::fs::read_to_string(&path).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            if code.trim_start().starts_with("param ") {
                assert!(
                    code.contains(" ["),
                    "{}:{}: a parameter without a unit: {line}",
                    path.display(),
                    n + 1
                );
            }
        }
        let out = front_end(&path, &[], Until::Graph);
        if let (Some(g), Some(d)) = (&out.graph, &out.dimensions) {
            for (p, dim) in g.params.iter().zip(&d.params) {
                assert!(
                    dim.is_some(),
                    "{}: `{}` has no checked dimension",
                    path.display(),
                    p.name
                );
            }
        }
    }
}

#[test]
fn checked_units_reach_the_model_info() {
    let out = front_end(std::path::Path::new("../models/msd.bg"), &[], Until::System);
    let info = &out.system.expect("msd compiles").info;
    let state = |name: &str| {
        let i = info.states.iter().position(|s| s.name == name).unwrap();
        info.units.states[i].clone()
    };
    assert_eq!(state("spring.q").as_deref(), Some("m"));
    assert_eq!(state("mass.p").as_deref(), Some("N·s"));
    let outputs: Vec<_> = info
        .outputs
        .iter()
        .cloned()
        .zip(info.units.outputs.iter().cloned())
        .collect();
    assert_eq!(
        outputs,
        vec![
            ("x".to_string(), Some("m".to_string())),
            ("velocity".to_string(), Some("m/s".to_string())),
            ("spring_force".to_string(), Some("N".to_string())),
        ]
    );
    assert_eq!(info.units.parameters[1].as_deref(), Some("N/m"));
    // Every bond's effort and flow: a force and a velocity in the mechanical msd.
    assert_eq!(info.units.bonds.len(), info.bonds.len());
    for (bond, units) in info.bonds.iter().zip(&info.units.bonds) {
        assert_eq!(
            (units.effort.as_deref(), units.flow.as_deref()),
            (Some("N"), Some("m/s")),
            "bond {}",
            bond.name
        );
    }
    // The domains fall out: electrical (V, A) in the RLC circuit.
    let out = front_end(std::path::Path::new("../models/rlc.bg"), &[], Until::System);
    let info = &out.system.expect("rlc compiles").info;
    let units: Vec<_> = info
        .units
        .outputs
        .iter()
        .map(|u| u.clone().unwrap_or_default())
        .collect();
    assert_eq!(units, ["A", "V", "C"]);
    let bonds: Vec<_> = info
        .units
        .bonds
        .iter()
        .map(|b| (b.effort.clone(), b.flow.clone()))
        .collect();
    assert!(
        bonds
            .iter()
            .all(|b| *b == (Some("V".into()), Some("A".into()))),
        "{bonds:?}"
    );
}

/// A table file whose header carries the declared units passes (after a comment
/// line); an undeclared table takes its columns' units from the header, so the
/// checker then refuses a use of the wrong dimension.
#[test]
fn a_table_file_header_declares_or_confirms_its_units() {
    let dir = std::env::temp_dir().join(format!("bgc-units-header-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("speed.csv"),
        "# measured\ntime [s], v [m/s]\n0, 0\n10, 5\n",
    )
    .unwrap();
    // The table drives a damper (N·s/m) through `source`, or an inertia (kg).
    let model = |declaration: &str, source: &str, load: &str| {
        let path = dir.join("cart.bg");
        std::fs::write(
            &path,
            format!(
                "model cart {{\n    param m = 100 [kg];\n    param c = 10 [N*s/m];\n    \
                 table speed = \"speed.csv\"{declaration};\n    {source} drive = speed(t);\n    \
                 1 v;\n    {load};\n    drive -> v;\n    v -> load;\n}}\n"
            ),
        )
        .unwrap();
        front_end(&path, &[], Until::System)
    };
    // Declared as the header says: clean.
    let out = model(" [s, m/s]", "MSf", "R load = c");
    assert!(!out.has_errors(), "{}", out.rendered());
    // Undeclared: the header's units are the table's; a flow source takes m/s ...
    let out = model("", "MSf", "R load = c");
    assert!(!out.has_errors(), "{}", out.rendered());
    // ... and as an effort pushing an inertia it is refused: with an effort in m/s the
    // inertance would be m/N, not the kg of `m` (without the header's units the table
    // would take any dimension, and this model would pass).
    let out = model("", "MSe", "I load = m");
    let rendered = out.rendered();
    assert!(out.has_errors(), "{rendered}");
    assert!(
        rendered.contains("`m` is kg but the inertance of I `load` (effort·time/flow) is m/N"),
        "{rendered}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn units_warn_makes_contradictions_warnings() {
    let dir = std::env::temp_dir().join(format!("bgc-units-warn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string("tests/units/tf_mismatch.bg").unwrap();
    let path = dir.join("tf_mismatch_warn.bg");
    std::fs::write(
        &path,
        text.replace(
            "model wheel_drive {",
            "model wheel_drive {\n    units warn;",
        ),
    )
    .unwrap();
    let out = front_end(&path, &[], Until::System);
    assert!(!out.has_errors(), "{}", out.rendered());
    assert!(out.system.is_some());
    assert!(!out.dimensions.as_ref().unwrap().consistent);
    let clean = front_end(std::path::Path::new("../models/msd.bg"), &[], Until::Graph);
    assert!(clean.dimensions.unwrap().consistent);
    assert!(
        out.rendered()
            .contains("warning: `r` is m but the modulus of TF `wheel`"),
        "{}",
        out.rendered()
    );
    std::fs::remove_dir_all(&dir).ok();
}
