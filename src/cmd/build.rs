//! `bgc build FILE [-o DIR] [--const N=V]`: generates a simulator crate for a model and
//! compiles it in release mode.
//!
//! Guarantees:
//! - The crate is self-contained: `Cargo.toml` (a path dependency on `bgc-runtime`,
//!   its own `[workspace]`, the workspace's `Cargo.lock` when there is one, so the
//!   versions are the ones bgc was tested with), `src/model.rs` (the generated model)
//!   and `src/main.rs` (`bgc_runtime::cli::main(&model::MODEL)`), so the binary speaks
//!   the same `simulate` / `activity` flags as `bgc`.
//! - Every model is compiled with one shared target directory (`$BGC_TARGET_DIR`, else
//!   `target/bgc-models` of the bgc workspace), so the runtime is compiled once.
//! - The binary is named `<model>-<hash>` after a content hash of the generated code,
//!   bgc's version and the runtime's sources, so [`simulator`] reuses a binary whose
//!   inputs have not changed and never runs a stale one.
//! - Exit codes: 0 built (the binary's path on standard output), 1 the model has errors
//!   or cargo failed, 2 usage errors.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Directory for the generated crate (default: under the shared target directory).
    #[arg(short = 'o', long = "out-dir", value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// Override a compile-time `const`, e.g. `--const n_flex=0` (repeatable).
    #[arg(long = "const", value_name = "NAME=VALUE")]
    pub consts: Vec<String>,
}

pub fn run(args: Args) -> ExitCode {
    let consts = match parse_consts(&args.consts) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    match simulator(&args.file, &consts, args.out_dir.as_deref(), true) {
        Ok(bin) => {
            println!("{}", bin.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(1)
        }
    }
}

/// `NAME=VALUE` pairs of `--const`.
pub fn parse_consts(items: &[String]) -> Result<Vec<(String, f64)>, String> {
    items
        .iter()
        .map(|item| {
            let (name, value) = item
                .split_once('=')
                .ok_or_else(|| format!("--const expects NAME=VALUE, got `{item}`"))?;
            let v: f64 = value
                .trim()
                .parse()
                .map_err(|_| format!("--const {name}: `{value}` is not a number"))?;
            Ok((name.trim().to_string(), v))
        })
        .collect()
}

/// The workspace bgc was built in (for the runtime's path and the default target dir).
fn workspace_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shared target directory of generated simulators.
pub fn target_dir() -> PathBuf {
    match std::env::var_os("BGC_TARGET_DIR") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => workspace_dir().join("target").join("bgc-models"),
    }
}

/// FNV-1a, 64 bits: a content hash that is the same on every platform and release.
fn content_hash(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn write_if_changed(path: &Path, text: &str) -> Result<(), String> {
    if std::fs::read_to_string(path).ok().as_deref() == Some(text) {
        return Ok(());
    }
    std::fs::write(path, text).map_err(|e| format!("error: cannot write `{}`: {e}", path.display()))
}

/// Generates and compiles the simulator of `file`; returns the binary's path.
///
/// `crate_dir` is where the crate goes (default `<target>/crates/<bin>`). With `always`
/// false a binary that already exists for the same generated code is reused without
/// running cargo.
/// The runtime crate's manifest and sources, as one text to hash: every file under
/// `src/`, in path order, with its path.
fn runtime_fingerprint(runtime: &Path) -> String {
    fn collect(dir: &Path, files: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                collect(&path, files);
            } else {
                files.push(path);
            }
        }
    }
    let mut files = vec![runtime.join("Cargo.toml")];
    collect(&runtime.join("src"), &mut files);
    files.sort();
    let mut text = String::new();
    for f in files {
        text.push_str(&f.display().to_string());
        text.push('\n');
        if let Ok(contents) = std::fs::read_to_string(&f) {
            text.push_str(&contents);
        }
    }
    text
}

pub fn simulator(
    file: &Path,
    consts: &[(String, f64)],
    crate_dir: Option<&Path>,
    always: bool,
) -> Result<PathBuf, String> {
    let (system, warnings) = bgc_lang::driver::compile_file_with_warnings(file, consts)?;
    if !warnings.is_empty() {
        eprint!("{warnings}");
    }
    let code = bgc_codegen::generate(&system);
    let runtime = match std::env::var_os("BGC_RUNTIME_PATH") {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => workspace_dir().join("runtime"),
    };
    if !runtime.join("Cargo.toml").is_file() {
        return Err(format!(
            "error: the bgc-runtime crate is not at `{}`: set BGC_RUNTIME_PATH to its directory",
            runtime.display()
        ));
    }
    let model = bgc_codegen::sanitize(&system.info.name).to_lowercase();
    // The key covers everything the binary is built from: bgc, the generated code and
    // the runtime's sources (so an edited runtime is never served from a stale binary).
    let hash = content_hash(&format!(
        "{}\n{}\n{}\n{code}",
        env!("CARGO_PKG_VERSION"),
        runtime.display(),
        runtime_fingerprint(&runtime)
    ));
    let bin_name = format!("{model}-{hash:016x}");
    let target = target_dir();
    let bin = target
        .join("release")
        .join(format!("{bin_name}{}", std::env::consts::EXE_SUFFIX));
    if !always && bin.is_file() {
        return Ok(bin);
    }
    let dir = match crate_dir {
        Some(d) => d.to_path_buf(),
        None => target.join("crates").join(&bin_name),
    };
    std::fs::create_dir_all(dir.join("src"))
        .map_err(|e| format!("error: cannot create `{}`: {e}", dir.display()))?;
    let manifest = format!(
        "# @generated by bgc {version} from `{file}`.\n\
         [package]\n\
         name = \"bgc-sim-{model}\"\n\
         version = \"0.1.0\"\n\
         edition = \"2021\"\n\
         publish = false\n\n\
         [[bin]]\n\
         name = \"{bin_name}\"\n\
         path = \"src/main.rs\"\n\n\
         [dependencies]\n\
         bgc-runtime = {{ path = {runtime:?} }}\n\n\
         [profile.release]\n\
         debug = false\n\n\
         # A crate of its own, even when generated inside another workspace.\n\
         [workspace]\n",
        version = env!("CARGO_PKG_VERSION"),
        file = file.display(),
        runtime = runtime.display().to_string(),
    );
    let main = format!(
        "// @generated by bgc {}: the simulator of model `{}`.\n\nmod model;\n\n\
         fn main() -> std::process::ExitCode {{\n    bgc_runtime::cli::main(&model::MODEL)\n}}\n",
        env!("CARGO_PKG_VERSION"),
        system.info.name
    );
    write_if_changed(&dir.join("Cargo.toml"), &manifest)?;
    write_if_changed(&dir.join("src").join("main.rs"), &main)?;
    write_if_changed(&dir.join("src").join("model.rs"), &code)?;
    let lock = dir.join("Cargo.lock");
    if !lock.exists() {
        // The versions bgc itself was built and tested with.
        let _ = std::fs::copy(workspace_dir().join("Cargo.lock"), &lock);
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    // Cargo's progress goes to standard error, so the first `bgc simulate` of a model
    // shows why it takes a while while its CSV on standard output stays clean.
    eprintln!("bgc: compiling the simulator of `{}`", system.info.name);
    let status = Command::new(&cargo)
        .arg("build")
        .arg("--release")
        .arg("--manifest-path")
        .arg(dir.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target)
        .status()
        .map_err(|e| {
            format!(
                "error: cannot run cargo ({}): {e}",
                Path::new(&cargo).display()
            )
        })?;
    if !status.success() {
        return Err(format!(
            "error: cargo failed to build the simulator crate in `{}`",
            dir.display()
        ));
    }
    if !bin.is_file() {
        return Err(format!(
            "error: cargo finished but `{}` is missing",
            bin.display()
        ));
    }
    Ok(bin)
}

/// The command-line words after the subcommand, without the ones bgc itself consumes
/// (the model file, `--interpret`, `--const`), to hand to a compiled simulator.
pub fn forwarded_args(file: &Path) -> Vec<std::ffi::OsString> {
    forward(std::env::args_os().skip(2), file)
}

fn forward(
    words: impl Iterator<Item = std::ffi::OsString>,
    file: &Path,
) -> Vec<std::ffi::OsString> {
    let mut out = Vec::new();
    let mut file_seen = false;
    let mut words = words;
    while let Some(w) = words.next() {
        let s = w.to_string_lossy();
        if s == "--interpret" {
            continue;
        }
        if s == "--const" {
            words.next();
            continue;
        }
        if s.starts_with("--const=") {
            continue;
        }
        if !file_seen && Path::new(&w) == file {
            file_seen = true;
            continue;
        }
        out.push(w);
    }
    out
}

/// Builds (or reuses) the simulator of `file` and runs `<binary> <subcommand> ARGS...`
/// with the forwarded arguments; the exit code is the simulator's.
pub fn run_compiled(file: &Path, consts: &[(String, f64)], subcommand: &str) -> ExitCode {
    let bin = match simulator(file, consts, None, false) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(1);
        }
    };
    match Command::new(&bin)
        .arg(subcommand)
        .args(forwarded_args(file))
        .status()
    {
        Ok(status) => match status.code() {
            Some(c) => ExitCode::from(c.clamp(0, 255) as u8),
            None => ExitCode::from(1),
        },
        Err(e) => {
            eprintln!("error: cannot run `{}`: {e}", bin.display());
            ExitCode::from(1)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forwards_everything_but_what_bgc_consumes() {
        let words = [
            "--set",
            "k=2",
            "m.bg",
            "--const",
            "n=1",
            "--interpret",
            "--const=x=2",
            "-o",
            "out.csv",
        ];
        let out = forward(words.iter().map(|w| w.into()), Path::new("m.bg"));
        assert_eq!(out, ["--set", "k=2", "-o", "out.csv"]);
    }

    #[test]
    fn the_runtime_fingerprint_changes_with_any_runtime_source() {
        let dir = std::env::temp_dir().join(format!("bgc-fingerprint-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("src/solve")).unwrap();
        std::fs::write(dir.join("Cargo.toml"), "[package]").unwrap();
        std::fs::write(dir.join("src/lib.rs"), "pub mod solve;").unwrap();
        std::fs::write(dir.join("src/solve/eqn.rs"), "// one").unwrap();
        let before = runtime_fingerprint(&dir);
        assert_eq!(before, runtime_fingerprint(&dir), "deterministic");
        std::fs::write(dir.join("src/solve/eqn.rs"), "// two").unwrap();
        let after = runtime_fingerprint(&dir);
        assert_ne!(before, after, "a nested source edit changes it");
        std::fs::write(dir.join("Cargo.toml"), "[package]\nname = \"x\"").unwrap();
        assert_ne!(
            after,
            runtime_fingerprint(&dir),
            "a manifest edit changes it"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn consts_parse_or_say_why_not() {
        assert_eq!(
            parse_consts(&["n_flex=0".into()]).unwrap(),
            [("n_flex".to_string(), 0.0)]
        );
        assert!(parse_consts(&["n_flex".into()])
            .unwrap_err()
            .contains("NAME=VALUE"));
        assert!(parse_consts(&["n=x".into()])
            .unwrap_err()
            .contains("not a number"));
    }

    #[test]
    fn content_hash_is_fnv1a() {
        // Reference values of 64-bit FNV-1a.
        assert_eq!(content_hash(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(content_hash("a"), 0xaf63_dc4c_8601_ec8c);
    }
}
