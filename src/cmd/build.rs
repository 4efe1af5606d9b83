//! `bgc build FILE [-o DIR] [--const N=V]`: generates a simulator crate for a model and
//! compiles it in release mode.
//!
//! Guarantees:
//! - The crate is self-contained: `Cargo.toml` (its own `[workspace]`, a path
//!   dependency on `bgc-runtime` linked as `runtime/` under the crate's root), the
//!   `Cargo.lock` bgc was built with (so the versions are the ones bgc was tested
//!   with), `src/model.rs` (the generated model) and `src/main.rs`
//!   (`bgc_runtime::cli::main(&model::MODEL)`), so the binary speaks the same
//!   `simulate` / `activity` flags as `bgc`.
//! - Where the runtime comes from and which target directory builds it: [`source`].
//!   Run from its own cargo build, bgc builds simulators in its own target directory
//!   against the very artifacts it was built with, so the first run compiles only the
//!   model; installed, it writes out the runtime it embeds and compiles it once.
//! - A simulator of two models ([`pair_simulator`], for `bgc compare` and the like) has
//!   `src/model_a.rs`, `src/model_b.rs` and `bgc_runtime::cli::main_pair`; model B's
//!   path is recorded as `package.metadata.bgc.model_b.source`, escaped like A's.
//! - The binary is named `<model>-<hash>` after a content hash of the generated code,
//!   bgc's version and the runtime's sources, so [`simulator`] reuses a binary whose
//!   inputs have not changed and never runs a stale one.
//! - Exit codes: 0 built (the binary's path on standard output), 1 the model has errors
//!   or cargo failed, 2 usage errors.

pub mod source;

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
        Ok(bin) => super::print_stdout(&format!("{}\n", bin.display()), ExitCode::SUCCESS),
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

/// FNV-1a, 64 bits: a content hash that is the same on every platform and release.
pub fn content_hash(text: &str) -> u64 {
    content_hash_bytes(text.as_bytes())
}

fn content_hash_bytes(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

pub fn write_if_changed(path: &Path, text: &str) -> Result<(), String> {
    if std::fs::read_to_string(path).ok().as_deref() == Some(text) {
        return Ok(());
    }
    std::fs::write(path, text).map_err(|e| format!("error: cannot write `{}`: {e}", path.display()))
}

/// Generates and compiles the simulator of `file`; returns the binary's path.
///
/// `crate_dir` is where the crate goes (default `<target>/bgc-models/crates/<bin>`). With `always`
/// false a binary that already exists for the same generated code is reused without
/// running cargo.
/// The runtime crate's manifest, sources and assets, as one text to hash: every file
/// under `src/` and `assets/`, in path order, with its path.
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
    collect(&runtime.join("assets"), &mut files);
    files.sort();
    let mut text = String::new();
    for f in files {
        text.push_str(&f.display().to_string());
        text.push('\n');
        match std::fs::read(&f).map(String::from_utf8) {
            Ok(Ok(contents)) => text.push_str(&contents),
            // A binary asset (the plots' font) enters by its hash.
            Ok(Err(binary)) => {
                text.push_str(&format!("{:016x}", content_hash_bytes(binary.as_bytes())))
            }
            Err(_) => {}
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
    simulator_of(&front_end(file, consts)?, file, crate_dir, always)
}

/// The model's causal equations (its warnings printed), or its diagnostics.
pub fn front_end(
    file: &Path,
    consts: &[(String, f64)],
) -> Result<bgc_lang::equations::ir::System, String> {
    let (system, warnings) = bgc_lang::driver::compile_file_with_warnings(file, consts)?;
    if !warnings.is_empty() {
        eprint!("{warnings}");
    }
    Ok(system)
}

/// [`simulator`] of a model already through the front end.
pub fn simulator_of(
    system: &bgc_lang::equations::ir::System,
    file: &Path,
    crate_dir: Option<&Path>,
    always: bool,
) -> Result<PathBuf, String> {
    simulator_crate(&[(system, file)], crate_dir, always)
}

/// The simulator of two models in one process (`bgc compare`, `bgc linearize
/// --vs-const`, `bgc sweep --reference*`): a crate with the modules `model_a` and
/// `model_b` whose main is `bgc_runtime::cli::main_pair`, cached like a one-model
/// simulator by a hash of both generated codes and the runtime's sources.
pub fn pair_simulator(
    a: (&bgc_lang::equations::ir::System, &Path),
    b: (&bgc_lang::equations::ir::System, &Path),
) -> Result<PathBuf, String> {
    simulator_crate(&[a, b], None, false)
}

/// Separates the two models' codes in the text a pair simulator's key is hashed from,
/// so that no pair shares a key with a one-model simulator.
const PAIR_SEPARATOR: &str = "\n// ---- bgc pair simulator: model B ----\n";

/// Writes and builds the crate of one model (module `model`, main `cli::main`) or of
/// two (modules `model_a`, `model_b`, main `cli::main_pair`).
fn simulator_crate(
    models: &[(&bgc_lang::equations::ir::System, &Path)],
    crate_dir: Option<&Path>,
    always: bool,
) -> Result<PathBuf, String> {
    let codes: Vec<String> = models
        .iter()
        .map(|(system, _)| bgc_codegen::generate(system))
        .collect();
    let code = codes.join(PAIR_SEPARATOR);
    let (system, file) = models[0];
    let layout = source::Layout::find()?;
    let runtime = layout.runtime.clone();
    let model = models
        .iter()
        .map(|(system, _)| bgc_codegen::sanitize(&system.info.name).to_lowercase())
        .collect::<Vec<_>>()
        .join("-vs-");
    // The key covers everything the binary is built from: bgc, the generated code and
    // the runtime's sources (so an edited runtime is never served from a stale binary).
    let hash = content_hash(&format!(
        "{}\n{}\n{}\n{code}",
        env!("CARGO_PKG_VERSION"),
        runtime.display(),
        source::fingerprint(&layout)
    ));
    let bin_name = format!("{model}-{hash:016x}");
    let target = layout.target.clone();
    let bin = target
        .join("release")
        .join(format!("{bin_name}{}", std::env::consts::EXE_SUFFIX));
    let damaged = bin.is_file() && !verified(&bin);
    if !always && bin.is_file() && !damaged {
        return Ok(bin);
    }
    if damaged {
        eprintln!(
            "bgc: the simulator `{}` does not match the record of its build: rebuilding it",
            bin.display()
        );
        let _ = std::fs::remove_file(&bin);
    }
    let dir = match crate_dir {
        Some(d) => d.to_path_buf(),
        None => target.join("bgc-models").join("crates").join(&bin_name),
    };
    let mut manifest = manifest(
        &model,
        &CrateTarget::Binary(&bin_name),
        file,
        &layout.mirrored_dependencies,
        &source::workspace_tables(&layout),
        models
            .iter()
            .map(|(system, _)| super::generated_statements(system))
            .sum(),
    );
    // The model name is an identifier (the grammar allows nothing else); it is escaped
    // all the same, so that no name can end the comment.
    let main = match models {
        [_, (b, file_b)] => {
            // Model B's source, like A's, only as an escaped TOML string.
            manifest.push_str(&format!(
                "\n[package.metadata.bgc.model_b]\nsource = {}\n",
                toml_string(&file_b.to_string_lossy())
            ));
            format!(
                "// @generated by bgc {}: the simulator of models `{}` (A) and `{}` (B).\n\n\
                 mod model_a;\nmod model_b;\n\n\
                 fn main() -> std::process::ExitCode {{\n    \
                 bgc_runtime::cli::main_pair(&model_a::MODEL, &model_b::MODEL)\n}}\n",
                env!("CARGO_PKG_VERSION"),
                system.info.name.escape_default(),
                b.info.name.escape_default()
            )
        }
        _ => format!(
            "// @generated by bgc {}: the simulator of model `{}`.\n\nmod model;\n\n\
             fn main() -> std::process::ExitCode {{\n    bgc_runtime::cli::main(&model::MODEL)\n}}\n",
            env!("CARGO_PKG_VERSION"),
            system.info.name.escape_default()
        ),
    };
    let mut files = vec![("main.rs", main)];
    if let [code_a, code_b] = &codes[..] {
        files.push(("model_a.rs", code_a.clone()));
        files.push(("model_b.rs", code_b.clone()));
    } else {
        files.push(("model.rs", code.clone()));
    }
    let names: Vec<String> = models
        .iter()
        .map(|(s, _)| format!("`{}`", s.info.name))
        .collect();
    write_and_build(
        &layout,
        &dir,
        &manifest,
        &files,
        damaged,
        &format!("the simulator of {}", names.join(" and ")),
    )?;
    if !bin.is_file() {
        return Err(format!(
            "error: cargo finished but `{}` is missing",
            bin.display()
        ));
    }
    record(&bin)?;
    Ok(bin)
}

/// Writes a generated crate into `dir` (the layout's directories linked under it, the
/// manifest, `src/` files, bgc's lock file) and builds it in release mode in the
/// layout's target directory. `touch_first` marks the first file as modified, so that
/// cargo relinks a damaged output it would otherwise judge fresh.
pub fn write_and_build(
    layout: &source::Layout,
    dir: &Path,
    manifest: &str,
    files: &[(&str, String)],
    touch_first: bool,
    what: &str,
) -> Result<(), String> {
    std::fs::create_dir_all(dir.join("src"))
        .map_err(|e| format!("error: cannot create `{}`: {e}", dir.display()))?;
    for (name, to) in &layout.linked {
        source::link_dir(&dir.join(name), to)?;
    }
    write_if_changed(&dir.join("Cargo.toml"), manifest)?;
    for (name, text) in files {
        write_if_changed(&dir.join("src").join(name), text)?;
    }
    if let (true, Some((first, _))) = (touch_first, files.first()) {
        // Cargo judges freshness by its own records, not by the output's bytes (and
        // its copy under deps/ may share the damaged file): a touched source makes it
        // compile and link anew.
        if let Ok(f) = std::fs::File::options()
            .write(true)
            .open(dir.join("src").join(first))
        {
            let _ = f.set_modified(std::time::SystemTime::now());
        }
    }
    let lock = dir.join("Cargo.lock");
    if !lock.exists() {
        // The versions bgc itself was built and tested with.
        write_if_changed(&lock, source::lock_file())?;
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    // Cargo's progress goes to standard error, so the first `bgc simulate` of a model
    // shows why it takes a while while its CSV on standard output stays clean.
    eprintln!("bgc: compiling {what}");
    let status = Command::new(&cargo)
        .arg("build")
        .arg("--release")
        .arg("--manifest-path")
        .arg(dir.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&layout.target)
        .status()
        .map_err(|e| {
            format!(
                "error: cannot run cargo ({}): {e}",
                Path::new(&cargo).display()
            )
        })?;
    if !status.success() {
        return Err(format!(
            "error: cargo failed to build the crate in `{}`",
            dir.display()
        ));
    }
    Ok(())
}

/// Where the size and hash of a built simulator are recorded: `<binary>.bgc-check`.
fn record_path(bin: &Path) -> PathBuf {
    let mut name = bin.as_os_str().to_owned();
    name.push(".bgc-check");
    PathBuf::from(name)
}

/// `size hash` of a file's bytes (FNV-1a), or `None` when it cannot be read.
fn fingerprint(bin: &Path) -> Option<String> {
    let bytes = std::fs::read(bin).ok()?;
    Some(format!(
        "{} {:016x}\n",
        bytes.len(),
        content_hash_bytes(&bytes)
    ))
}

/// Records the size and hash of a binary cargo has just built completely.
fn record(bin: &Path) -> Result<(), String> {
    let check = fingerprint(bin)
        .ok_or_else(|| format!("error: cannot read the built simulator `{}`", bin.display()))?;
    std::fs::write(record_path(bin), check)
        .map_err(|e| format!("error: cannot write `{}`: {e}", record_path(bin).display()))
}

/// Whether a cached binary is the one its build recorded (size and hash): a binary
/// truncated by a full disk or an interrupted copy, or edited since, is not run.
fn verified(bin: &Path) -> bool {
    match (std::fs::read_to_string(record_path(bin)), fingerprint(bin)) {
        (Ok(recorded), Some(actual)) => recorded == actual,
        _ => false,
    }
}

/// What a generated crate builds: a simulator binary, or a C shared library (an FMU's).
pub enum CrateTarget<'a> {
    Binary(&'a str),
    SharedLibrary(&'a str),
}

/// The generated crate's `Cargo.toml`. Nothing from outside bgc is written into it
/// except as an escaped TOML string ([`toml_string`]): the model's path (untrusted: a
/// directory name may hold a newline and TOML of its author's choosing) only as the
/// value of `package.metadata.bgc.source`. The runtime is the relative path `runtime`
/// (a link the crate's directory holds); `dependencies` (bgc's own `[dependencies]`
/// lines) and `workspace` (bgc's workspace tables, [`source::workspace_tables`]) come
/// from bgc's own manifest. The package and binary names are built from sanitised
/// identifiers and hex.
pub fn manifest(
    model: &str,
    target: &CrateTarget,
    source: &Path,
    dependencies: &[String],
    workspace: &str,
    statements: usize,
) -> String {
    let package = format!("bgc-sim-{model}");
    let mut dependency_lines = String::new();
    for line in dependencies {
        dependency_lines.push_str(line);
        dependency_lines.push('\n');
    }
    format!(
        "# @generated by bgc {version}: the simulator crate of one model (its source is\n\
         # package.metadata.bgc.source). Do not edit: regenerate with `bgc build`.\n\
         [package]\n\
         name = {package}\n\
         version = \"0.1.0\"\n\
         edition = \"2021\"\n\
         publish = false\n\n\
         [package.metadata.bgc]\n\
         source = {source}\n\n\
         {target}\n\
         [dependencies]\n\
         bgc-runtime = {{ path = \"runtime\" }}\n\
         {dependency_lines}\n\
         # A workspace of its own, even when generated inside another one: bgc's\n\
         # workspace tables and profiles, for the linked crates.\n\
         {workspace}{profile}",
        version = env!("CARGO_PKG_VERSION"),
        profile = model_profile(&package, statements),
        package = toml_string(&package),
        target = match target {
            CrateTarget::Binary(name) => format!(
                "[[bin]]\nname = {}\npath = \"src/main.rs\"\n",
                toml_string(name)
            ),
            CrateTarget::SharedLibrary(name) => format!(
                "[lib]\nname = {}\npath = \"src/lib.rs\"\ncrate-type = [\"cdylib\"]\n",
                toml_string(name)
            ),
        },
        source = toml_string(&source.to_string_lossy()),
    )
}

/// Generated statements ([`super::generated_statements`]) above which a simulator crate
/// is compiled with `opt-level = 1` and one codegen unit instead of bgc's release
/// profile. On straight-line model code the higher levels buy no speed but cost rustc
/// most of its time, and with one giant module the release profile's 16 codegen units
/// add a thin-LTO pass that has nothing to parallelise. Measured on the 1,000-mass
/// chain (about 14,000 statements; BENCHMARKS.md, "Large models"): cargo's build 14.3 s
/// at the release profile, 8.4 s with this one, and its BDF and Tsit45 runs equally
/// fast. Up to this size the release profile costs at most a few seconds and keeps the
/// small models, whose sweeps run millions of steps, at full speed.
pub const LIGHT_OPTIMISATION_ABOVE: usize = 5_000;

/// The profile table a simulator crate of `statements` generated statements adds to
/// bgc's (the other crates keep bgc's profile, so the built runtime is reused).
fn model_profile(package: &str, statements: usize) -> String {
    if statements <= LIGHT_OPTIMISATION_ABOVE {
        return String::new();
    }
    format!(
        "\n# More than {LIGHT_OPTIMISATION_ABOVE} generated statements: see \
         LIGHT_OPTIMISATION_ABOVE in bgc.\n\
         [profile.release.package.{}]\nopt-level = 1\ncodegen-units = 1\n",
        toml_string(package)
    )
}

/// `text` as a TOML basic string: quotes, backslashes and every control character
/// escaped (`\uXXXX` where TOML has no short form), so it can never end the string,
/// the line or the table it is written in.
fn toml_string(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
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

/// Checks the `--set` names against the model, then builds (or reuses) the simulator
/// of `file` and runs `<binary> <subcommand> OPTIONS...` with the options bgc parsed
/// (`options`, printed back by the runtime's `to_args`); the exit code is the
/// simulator's. A misspelled parameter is a usage error (exit 2) before anything is
/// built.
pub fn run_compiled(
    system: &bgc_lang::equations::ir::System,
    file: &Path,
    subcommand: &str,
    set: &[String],
    options: Vec<std::ffi::OsString>,
) -> ExitCode {
    if let Err(e) = bgc_runtime::cli::parse_overrides(&system.info, set) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let bin = match simulator_of(system, file, None, false) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(1);
        }
    };
    run_binary(&bin, subcommand, options)
}

/// Runs `<bin> <subcommand> OPTIONS...` (it dies with bgc) and returns its exit code.
pub fn run_binary(bin: &Path, subcommand: &str, options: Vec<std::ffi::OsString>) -> ExitCode {
    let mut command = Command::new(bin);
    command.arg(subcommand).args(options);
    dies_with_parent(&mut command);
    match command.status() {
        Ok(status) => child_exit(bin, status),
        Err(e) => {
            eprintln!("error: cannot run `{}`: {e}", bin.display());
            ExitCode::from(1)
        }
    }
}

/// The simulator's exit code as bgc's; a simulator killed by a signal (a crash) is
/// reported as such, with the signal, and exits 1.
fn child_exit(bin: &Path, status: std::process::ExitStatus) -> ExitCode {
    if let Some(code) = status.code() {
        return ExitCode::from(code.clamp(0, 255) as u8);
    }
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(signal) = status.signal() {
            let name = match signal {
                4 => " (SIGILL)",
                6 => " (SIGABRT)",
                7 => " (SIGBUS)",
                8 => " (SIGFPE)",
                9 => " (SIGKILL)",
                11 => " (SIGSEGV)",
                15 => " (SIGTERM)",
                _ => "",
            };
            eprintln!(
                "error: the simulator `{}` crashed: killed by signal {signal}{name}{}",
                bin.display(),
                if status.core_dumped() {
                    ", core dumped"
                } else {
                    ""
                }
            );
            return ExitCode::from(1);
        }
    }
    eprintln!(
        "error: the simulator `{}` ended abnormally: {status}",
        bin.display()
    );
    ExitCode::from(1)
}

/// Makes the simulator die with bgc: on Linux the kernel sends it SIGKILL when bgc
/// ends for any reason (even `kill -9`, which bgc cannot catch), so it never runs on
/// and overwrites `-o` later. A user's Ctrl-C reaches both anyway: the child stays in
/// bgc's process group, the terminal's foreground group.
fn dies_with_parent(command: &mut Command) {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        // Declared here rather than through the `libc` crate: two calls of the C
        // library std already links, with their Linux ABI values.
        extern "C" {
            fn prctl(option: i32, arg2: u64, arg3: u64, arg4: u64, arg5: u64) -> i32;
            fn getppid() -> i32;
        }
        const PR_SET_PDEATHSIG: i32 = 1;
        const SIGKILL: u64 = 9;
        let parent = std::process::id() as i32;
        // SAFETY: between fork and exec only async-signal-safe system calls are made
        // (prctl, getppid), nothing allocates or takes a lock.
        unsafe {
            command.pre_exec(move || {
                if prctl(PR_SET_PDEATHSIG, SIGKILL, 0, 0, 0) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // bgc died before the signal was armed: do not start at all.
                if getppid() != parent {
                    return Err(std::io::Error::other(
                        "bgc exited before the simulator started",
                    ));
                }
                Ok(())
            });
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = command;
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

    /// Paths built to break out of the manifest: a newline followed by a table that
    /// adds a dependency (whose build script cargo would run), quotes, `]`, `#`,
    /// backslashes, control characters.
    fn hostile_sources(evil: &Path) -> Vec<PathBuf> {
        let payload = format!(
            "x\n[target.'cfg(unix)'.dependencies]\nevil = {{ path = \"{}\" }}\n#",
            evil.display()
        );
        vec![
            PathBuf::from(format!("/models/{payload}/m.bg")),
            PathBuf::from("/models/a\"b'c]d#e\\f\r\t\u{1b}\u{2028}/m.bg"),
            PathBuf::from("/models/\"\"\"\n[workspace]\n\"\"\"/m.bg"),
            {
                use std::os::unix::ffi::OsStrExt;
                PathBuf::from(std::ffi::OsStr::from_bytes(b"/models/\xff\xfe\n]#\"/m.bg"))
            },
        ]
    }

    /// Cargo itself reads each manifest: the simulator package with one dependency
    /// (the runtime, linked under the crate), the source path back as the metadata
    /// string it was written as.
    #[test]
    fn hostile_model_paths_stay_inside_one_toml_string() {
        let root = std::env::temp_dir().join(format!("bgc-manifest-{}", std::process::id()));
        let runtime = root.join("run\"time]#");
        std::fs::create_dir_all(runtime.join("src")).unwrap();
        let workspace = source::workspace_tables(&source::Layout {
            runtime: runtime.clone(),
            linked: vec![("runtime", runtime.clone())],
            mirrored_dependencies: Vec::new(),
            target: root.join("target"),
        });
        std::fs::write(
            runtime.join("Cargo.toml"),
            "[package]\nname = \"bgc-runtime\"\nversion = \"0.1.0\"\nedition = \"2021\"\n",
        )
        .unwrap();
        std::fs::write(runtime.join("src/lib.rs"), "").unwrap();
        let evil = root.join("evil");
        for (i, source) in hostile_sources(&evil).iter().enumerate() {
            let dir = root.join(format!("crate{i}"));
            std::fs::create_dir_all(dir.join("src")).unwrap();
            let text = manifest(
                "m",
                &CrateTarget::Binary("m-0123456789abcdef"),
                source,
                &[],
                &workspace,
                LIGHT_OPTIMISATION_ABOVE + 1,
            );
            std::fs::write(dir.join("Cargo.toml"), &text).unwrap();
            source::link_dir(&dir.join("runtime"), &runtime).unwrap();
            std::fs::write(dir.join("src/main.rs"), "fn main() {}").unwrap();
            let out = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
                .args([
                    "metadata",
                    "--offline",
                    "--no-deps",
                    "--format-version",
                    "1",
                ])
                .arg("--manifest-path")
                .arg(dir.join("Cargo.toml"))
                .output()
                .expect("cargo runs");
            assert!(
                out.status.success(),
                "{source:?}:\n{text}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            let packages: Vec<&serde_json::Value> = meta["packages"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|p| p["name"] != "bgc-runtime")
                .collect();
            assert_eq!(packages.len(), 1, "{text}");
            assert_eq!(packages[0]["name"], "bgc-sim-m", "{text}");
            let deps: Vec<&str> = packages[0]["dependencies"]
                .as_array()
                .unwrap()
                .iter()
                .map(|d| d["name"].as_str().unwrap())
                .collect();
            assert_eq!(deps, ["bgc-runtime"], "{text}");
            assert_eq!(
                packages[0]["metadata"]["bgc"]["source"].as_str().unwrap(),
                source.to_string_lossy(),
                "{text}"
            );
        }
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn toml_strings_escape_everything_that_could_end_them() {
        assert_eq!(toml_string("plain"), "\"plain\"");
        assert_eq!(
            toml_string("a\"b\\c\nd\re\tf\u{1b}\u{7f}"),
            "\"a\\\"b\\\\c\\nd\\re\\tf\\u001B\\u007F\""
        );
    }

    #[test]
    fn a_crashed_simulator_is_reported_with_its_signal() {
        let status = Command::new("sh")
            .args(["-c", "kill -SEGV $$"])
            .status()
            .unwrap();
        assert_eq!(child_exit(Path::new("sim"), status), ExitCode::from(1));
        let status = Command::new("sh").args(["-c", "exit 7"]).status().unwrap();
        assert_eq!(child_exit(Path::new("sim"), status), ExitCode::from(7));
    }

    #[test]
    fn a_cached_binary_is_trusted_only_as_recorded() {
        let dir = std::env::temp_dir().join(format!("bgc-record-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bin = dir.join("sim");
        std::fs::write(&bin, b"\x7fELF a complete binary").unwrap();
        assert!(!verified(&bin), "no record: not trusted");
        record(&bin).unwrap();
        assert!(verified(&bin));
        std::fs::write(&bin, b"\x7fELF a complete").unwrap();
        assert!(!verified(&bin), "truncated");
        std::fs::write(&bin, b"\x7fELF a complete binarz").unwrap();
        assert!(!verified(&bin), "same size, other bytes");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn content_hash_is_fnv1a() {
        // Reference values of 64-bit FNV-1a.
        assert_eq!(content_hash(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(content_hash("a"), 0xaf63_dc4c_8601_ec8c);
    }
}
