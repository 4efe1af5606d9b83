//! An installed `bgc` works without its source tree: a copy of the binary outside
//! cargo's target directory (where `cargo install` puts it) writes out the runtime it
//! embeds and builds its simulators against that copy, never against the workspace.

mod common;
use common::text;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The simulator crate under `crates` whose `runtime` link points into `cache`, and
/// where that link points (other runs' crates may sit beside it).
fn crate_linked_into(crates: &Path, cache: &Path) -> (PathBuf, PathBuf) {
    let linked: Vec<(PathBuf, PathBuf)> = std::fs::read_dir(crates)
        .unwrap_or_else(|e| panic!("{}: {e}", crates.display()))
        .map(|e| e.unwrap().path())
        .filter_map(|dir| {
            let to = std::fs::read_link(dir.join("runtime")).ok()?;
            to.starts_with(cache).then_some((dir, to))
        })
        .collect();
    assert_eq!(linked.len(), 1, "{linked:?}");
    linked.into_iter().next().unwrap()
}

#[test]
fn a_copied_bgc_builds_simulators_from_its_embedded_runtime() {
    let root = std::env::temp_dir().join(format!("bgc-install-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let bin_dir = root.join("bin");
    std::fs::create_dir_all(&bin_dir).unwrap();
    let bgc = bin_dir.join("bgc");
    std::fs::copy(env!("CARGO_BIN_EXE_bgc"), &bgc).unwrap();
    // The model is copied too: nothing of the workspace is passed to the copy.
    let model = root.join("msd.bg");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/models/msd.bg"),
        &model,
    )
    .unwrap();
    let cache = root.join("cache");
    // The simulators are built in the test build's own target directory, so the
    // registry crates compiled there with the same features are reused; the runtime
    // crate itself is compiled from the written-out copy.
    let target = Path::new(env!("CARGO_BIN_EXE_bgc"))
        .parent()
        .and_then(Path::parent)
        .unwrap()
        .to_path_buf();
    // The copy runs from a folder of its own, with only the cache and target
    // directories given; nothing points it at the workspace's runtime.
    let run_copy = || {
        Command::new(&bgc)
            .args(["activity", "msd.bg", "--t-end", "2"])
            .current_dir(&root)
            .env("BGC_CACHE_DIR", &cache)
            .env("BGC_TARGET_DIR", &target)
            .env_remove("BGC_RUNTIME_PATH")
            .output()
            .unwrap()
    };
    let out = run_copy();
    let err = text(&out.stderr);
    assert!(out.status.success(), "{err}");
    let report = text(&out.stdout);
    assert!(report.contains("power balance residual"), "{report}");
    assert!(report.contains("v->spring"), "{report}");

    // The runtime it built against is the one written under the cache directory,
    // with the workspace's sources and the plots' font, byte for byte.
    let (crate_dir, runtime) = crate_linked_into(&target.join("bgc-models").join("crates"), &cache);
    let workspace_runtime = Path::new(env!("CARGO_MANIFEST_DIR")).join("runtime");
    for file in [
        "Cargo.toml",
        "src/lib.rs",
        "src/cli.rs",
        "assets/DejaVuSans.ttf",
    ] {
        assert_eq!(
            std::fs::read(runtime.join(file)).unwrap(),
            std::fs::read(workspace_runtime.join(file)).unwrap(),
            "{file}"
        );
    }

    // A second run reuses the built simulator and the written-out runtime.
    let again = run_copy();
    assert!(again.status.success(), "{}", text(&again.stderr));
    assert!(
        !text(&again.stderr).contains("compiling the simulator"),
        "{}",
        text(&again.stderr)
    );
    assert_eq!(text(&again.stdout), report);
    // This run's simulator is keyed by its runtime's path, so no other run reuses it.
    let bin_name = crate_dir.file_name().unwrap().to_str().unwrap().to_string();
    let _ = std::fs::remove_dir_all(&crate_dir);
    for entry in std::fs::read_dir(target.join("release")).unwrap().flatten() {
        if entry.file_name().to_string_lossy().starts_with(&bin_name) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
    let _ = std::fs::remove_dir_all(&root);
}
