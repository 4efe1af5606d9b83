//! Embeds the runtime's sources and assets (the plots' font), the workspace manifest and
//! its lock file in `bgc`, so
//! an installed `bgc` (no source tree) can write the runtime crate out and build
//! simulators against it (`src/cmd/build/source.rs`).

use std::path::{Path, PathBuf};

fn collect(dir: &Path, files: &mut Vec<PathBuf>) {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    for entry in entries {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            collect(&path, files);
        } else {
            files.push(path);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let runtime = root.join("runtime");
    let mut files = vec![runtime.join("Cargo.toml")];
    collect(&runtime.join("src"), &mut files);
    collect(&runtime.join("assets"), &mut files);
    files.sort();
    // `{:?}` of a str is a valid Rust string literal, whatever the path holds.
    let literal = |p: &Path| format!("{:?}", p.to_str().expect("UTF-8 source path"));
    let mut out = String::from("pub const RUNTIME_FILES: &[(&str, &[u8])] = &[\n");
    for file in &files {
        let relative = file.strip_prefix(&runtime).expect("under runtime/");
        let relative = relative
            .components()
            .map(|c| c.as_os_str().to_str().expect("UTF-8 file name"))
            .collect::<Vec<_>>()
            .join("/");
        out.push_str(&format!(
            "    ({:?}, include_bytes!({})),\n",
            relative,
            literal(file)
        ));
    }
    out.push_str("];\n");
    out.push_str(&format!(
        "pub const WORKSPACE_MANIFEST: &str = include_str!({});\n",
        literal(&root.join("Cargo.toml"))
    ));
    out.push_str(&format!(
        "pub const WORKSPACE_LOCK: &str = include_str!({});\n",
        literal(&root.join("Cargo.lock"))
    ));
    let dest = PathBuf::from(std::env::var_os("OUT_DIR").expect("set by cargo"))
        .join("runtime_sources.rs");
    std::fs::write(&dest, out).expect("write runtime_sources.rs");
    for watched in [
        "runtime/src",
        "runtime/assets",
        "runtime/Cargo.toml",
        "Cargo.toml",
        "Cargo.lock",
    ] {
        println!("cargo:rerun-if-changed={watched}");
    }
}
