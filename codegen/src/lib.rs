//! Rust code generation from bgc's causal equations, and the build-script API.
//!
//! - [`generate()`](fn@generate): the Rust source of one [`System`] (see [`mod@generate`]
//!   for what the generated code guarantees).
//! - [`compile_file`]: a `.bg` file to a `System` (the language crate's front end,
//!   `bgc_lang::driver`, re-exported), every diagnostic rendered in the compiler style
//!   (`file:line:column` and a source excerpt).
//! - [`compile_models`] and [`include_model!`]: the build-script API, in the spirit of
//!   prost-build. In `build.rs`:
//!
//! ```ignore
//! fn main() {
//!     bgc_codegen::compile_models(&["models/msd.bg"]).unwrap();
//! }
//! ```
//!
//! and in the crate (one module per model: each file defines `MODEL`):
//!
//! ```ignore
//! mod msd {
//!     bgc_codegen::include_model!("msd");
//! }
//! use bgc_runtime::Model;
//! let k = msd::MODEL.prepare(&[]);
//! ```
//!
//! `codegen/example` is a crate that does exactly this (and its tests run the model).
//! - [`samples`]: small hand-built systems with documented equations, for tests
//!   (re-exported from `bgc_lang::equations::samples`, where the interpreter's tests
//!   use them too).

pub mod generate;
pub use bgc_lang::equations::samples;

pub use generate::{generate, sanitize, struct_name};

/// The front end (`bgc_lang::driver`), re-exported for build scripts.
pub use bgc_lang::driver::{compile_file, compile_file_tracked, compile_file_with_warnings};
use std::path::{Path, PathBuf};

/// Includes the model that [`compile_models`] wrote to `OUT_DIR/<name>.rs`.
#[macro_export]
macro_rules! include_model {
    ($name:expr) => {
        include!(concat!(env!("OUT_DIR"), "/", $name, ".rs"));
    };
}

/// The module name a model file compiles to: its file stem, sanitised
/// (`models/quarter-car.bg` -> `quarter_car`).
pub fn module_name(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    sanitize(&stem)
}

/// Compiles `.bg` files into `out_dir/<stem>.rs` (one file each, see [`module_name`]).
/// Returns the module names in input order. Files whose content is unchanged are not
/// rewritten, so cargo does not rebuild for nothing.
pub fn compile_models_to(
    paths: &[impl AsRef<Path>],
    out_dir: &Path,
    consts: &[(String, f64)],
) -> Result<Vec<String>, String> {
    compile_models_tracked(paths, out_dir, consts, &mut Vec::new())
}

/// [`compile_models_to`], also appending every file read to `files`.
pub fn compile_models_tracked(
    paths: &[impl AsRef<Path>],
    out_dir: &Path,
    consts: &[(String, f64)],
    files: &mut Vec<PathBuf>,
) -> Result<Vec<String>, String> {
    let mut names = Vec::new();
    let mut errors = Vec::new();
    for p in paths {
        let p = p.as_ref();
        let name = module_name(p);
        if names.contains(&name) {
            errors.push(format!(
                "{}: a second model file named `{name}` (module names come from file stems)",
                p.display()
            ));
            continue;
        }
        files.push(p.to_path_buf());
        match compile_file_tracked(p, consts, files) {
            Ok((system, _warnings)) => {
                let code = generate(&system);
                let target = out_dir.join(format!("{name}.rs"));
                if std::fs::read_to_string(&target).ok().as_deref() != Some(code.as_str()) {
                    if let Err(e) = std::fs::write(&target, code) {
                        errors.push(format!("cannot write `{}`: {e}", target.display()));
                    }
                }
            }
            Err(e) => errors.push(e),
        }
        names.push(name);
    }
    if errors.is_empty() {
        Ok(names)
    } else {
        Err(errors.join("\n"))
    }
}

/// For `build.rs`: compiles `.bg` files into `OUT_DIR/<stem>.rs` for
/// [`include_model!`], and tells cargo to rerun when any file they read (the models,
/// their imports, their tables) changes.
pub fn compile_models(paths: &[impl AsRef<Path>]) -> Result<(), String> {
    let out_dir = std::env::var_os("OUT_DIR")
        .map(PathBuf::from)
        .ok_or_else(|| "OUT_DIR is not set: call compile_models from a build script".to_string())?;
    let mut files = Vec::new();
    let result = compile_models_tracked(paths, &out_dir, &[], &mut files);
    files.sort();
    files.dedup();
    for f in files {
        println!("cargo:rerun-if-changed={}", f.display());
    }
    result.map(|_| ())
}
