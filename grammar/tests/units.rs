//! Units and dimensions through the front end (`bgc_lang::units`).
//!
//! - `tests/units/*.bg`: one unit error each; the header says what it tests and the
//!   `// expect: error: ...` line it must report; the snapshot pins the rest.
//! - Every bundled model (`models/`, `codegen/example/models/`) checks clean under
//!   the strict policy, and the models in `models/` carry a unit on every parameter.
//! - The checked units reach `ModelInfo` (states, outputs, parameters).
//! - `units warn;` turns the contradictions into warnings; the dimensions then say the
//!   units do not check (`Dimensions::consistent`), as they say of a clean model that
//!   they do.

use bgc_lang::driver::{front_end, Until};
use std::path::PathBuf;

fn bg_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bg"))
        .collect();
    v.sort();
    v
}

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
        let text = std::fs::read_to_string(&path).unwrap();
        let expected: Vec<&str> = text
            .lines()
            .take_while(|l| l.starts_with("//"))
            .filter_map(|l| l.strip_prefix("// expect: "))
            .collect();
        assert!(
            !expected.is_empty(),
            "{}: no `// expect:` line",
            path.display()
        );
        for e in expected {
            assert!(
                rendered.contains(e),
                "{}: expected `{e}`, got:\n{rendered}",
                path.display()
            );
        }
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
