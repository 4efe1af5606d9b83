//! One compiled dependency graph for every cargo command: the features of each crate
//! `bgc` links are the same whether cargo builds `bgc` alone (`cargo build`, `cargo
//! run`, and the simulator crates, which mirror `bgc`'s dependencies), its tests, or the
//! whole workspace with every target. A crate whose features differ between these gets
//! a second build, and so does everything above it (a feature of `bitflags` turned on
//! by a test dependency rebuilt pulp, gemm, faer, diffsol and the runtime for the first
//! simulator).

use std::collections::BTreeMap;
use std::process::Command;

/// `package version -> features` of `cargo tree`'s resolution for `selection`.
fn features(selection: &[&str]) -> BTreeMap<String, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let out = Command::new(cargo)
        .arg("tree")
        .args(selection)
        .args(["--offline", "--locked", "--prefix", "none", "-f", "{p}|{f}"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "cargo tree {selection:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    text.lines()
        .filter_map(|line| {
            let line = line.trim_end_matches(" (*)");
            let (package, features) = line.split_once('|')?;
            // Path packages print their directory, which is not part of the identity.
            let package = package.split(" (").next().unwrap_or(package);
            Some((package.to_string(), features.to_string()))
        })
        .collect()
}

#[test]
fn bgc_and_the_workspace_with_every_target_compile_its_dependencies_alike() {
    let alone = features(&["-p", "bgc", "-e", "normal,build"]);
    assert!(alone.keys().any(|p| p.starts_with("diffsol ")), "{alone:?}");
    for selection in [
        &["-p", "bgc", "-e", "normal,build,dev"][..],
        &["--workspace", "-e", "normal,build,dev"][..],
    ] {
        let wider = features(selection);
        let differing: Vec<String> = alone
            .iter()
            .filter_map(|(package, f)| {
                let w = wider.get(package)?;
                (w != f).then(|| format!("{package}: [{f}] alone, [{w}] with {selection:?}"))
            })
            .collect();
        assert!(
            differing.is_empty(),
            "declare these features in bgc's [dependencies] too:\n{}",
            differing.join("\n")
        );
    }
}
