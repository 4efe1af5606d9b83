//! Where a simulator crate finds the runtime, and which target directory builds it.
//!
//! Two layouts, chosen by where the running `bgc` sits:
//! - **Source build** (`bgc` is `<target>/<profile>/bgc` of a cargo build, next to its
//!   `deps/`, and the workspace it was built from still has `runtime/`): the simulator
//!   is built in that same target directory, with the same profile, dependency
//!   versions (the workspace's `Cargo.lock`) and the same dependency graph as `bgc`
//!   itself, so cargo finds every dependency, the runtime included, already compiled.
//!   Two things make cargo's unit hashes agree: a path package is hashed by its path
//!   relative to the workspace root, so the crate links `runtime`, `grammar` and
//!   `codegen` under its own root (symbolic links into the workspace); and features are
//!   unified over the whole graph, so the crate declares `bgc`'s own dependencies (the
//!   ones the model does not name are never linked into the binary).
//! - **Installed** (`cargo install`, a copied binary, or no source tree): the runtime's
//!   sources are embedded in `bgc` (the build script lists them) and written once, by
//!   content hash, under the cache directory (`$BGC_CACHE_DIR`, else
//!   `$XDG_CACHE_HOME/bgc`, else `~/.cache/bgc`), whose `target/` builds every simulator.
//!
//! `$BGC_RUNTIME_PATH` names another runtime directory (installed layout, that runtime)
//! and `$BGC_TARGET_DIR` another target directory, in either layout.

use std::path::{Path, PathBuf};

/// The runtime's `Cargo.toml`, `src/` and `assets/` files (paths relative to
/// `runtime/`), and the workspace's manifest and lock file, as this `bgc` was built
/// with them.
mod embedded {
    include!(concat!(env!("OUT_DIR"), "/runtime_sources.rs"));
}

/// The workspace `bgc` was built in.
pub fn workspace_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// How simulator crates are laid out and built on this machine.
pub struct Layout {
    /// The runtime crate's directory.
    pub runtime: PathBuf,
    /// Directories linked under the crate's root by name (`runtime` first).
    pub linked: Vec<(&'static str, PathBuf)>,
    /// `[dependencies]` lines besides the runtime's (`bgc`'s own, in a source build).
    pub mirrored_dependencies: Vec<String>,
    /// The target directory every simulator is built in.
    pub target: PathBuf,
}

impl Layout {
    pub fn find() -> Result<Layout, String> {
        let target_override = std::env::var_os("BGC_TARGET_DIR")
            .filter(|d| !d.is_empty())
            .map(PathBuf::from);
        if let Some(runtime) = std::env::var_os("BGC_RUNTIME_PATH").filter(|p| !p.is_empty()) {
            let runtime = PathBuf::from(runtime);
            if !runtime.join("Cargo.toml").is_file() {
                return Err(format!(
                    "error: BGC_RUNTIME_PATH is `{}`, which holds no Cargo.toml: set it to the \
                     bgc-runtime crate's directory, or unset it to use the runtime built into bgc",
                    runtime.display()
                ));
            }
            let target = match target_override {
                Some(t) => t,
                None => cache_dir()?.join("target"),
            };
            return Ok(Layout {
                linked: vec![("runtime", runtime.clone())],
                runtime,
                mirrored_dependencies: Vec::new(),
                target,
            });
        }
        if let Some(own_target) = source_build_target() {
            let ws = workspace_dir();
            return Ok(Layout {
                runtime: ws.join("runtime"),
                linked: vec![
                    ("runtime", ws.join("runtime")),
                    ("grammar", ws.join("grammar")),
                    ("codegen", ws.join("codegen")),
                ],
                mirrored_dependencies: section_lines(embedded::WORKSPACE_MANIFEST, "dependencies")
                    .into_iter()
                    .filter(|line| !line.starts_with("bgc-runtime"))
                    .collect(),
                target: target_override.unwrap_or(own_target),
            });
        }
        let runtime = extract_runtime()?;
        let target = match target_override {
            Some(t) => t,
            None => cache_dir()?.join("target"),
        };
        Ok(Layout {
            linked: vec![("runtime", runtime.clone())],
            runtime,
            mirrored_dependencies: Vec::new(),
            target,
        })
    }
}

/// The target directory `bgc` itself was built in, when it runs from there (its
/// directory has cargo's `deps/`) and the workspace's sources are still in place.
fn source_build_target() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?.canonicalize().ok()?;
    let profile_dir = exe.parent()?;
    if !profile_dir.join("deps").is_dir() || profile_dir.file_name()? != "release" {
        return None;
    }
    let ws = workspace_dir();
    let sources = ["runtime", "grammar", "codegen"];
    if !sources
        .iter()
        .all(|d| ws.join(d).join("Cargo.toml").is_file())
    {
        return None;
    }
    Some(profile_dir.parent()?.to_path_buf())
}

/// The directory for the extracted runtime and the installed layout's target directory.
fn cache_dir() -> Result<PathBuf, String> {
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty());
    if let Some(d) = var("BGC_CACHE_DIR") {
        return Ok(PathBuf::from(d));
    }
    if let Some(d) = var("XDG_CACHE_HOME") {
        return Ok(PathBuf::from(d).join("bgc"));
    }
    if let Some(home) = var("HOME") {
        return Ok(PathBuf::from(home).join(".cache").join("bgc"));
    }
    Err(
        "error: no cache directory for the runtime's sources: set BGC_CACHE_DIR \
         (or HOME) to a writable directory"
            .into(),
    )
}

/// The embedded runtime as one byte string to hash.
fn embedded_bytes() -> Vec<u8> {
    let mut bytes = Vec::new();
    for (path, contents) in embedded::RUNTIME_FILES {
        bytes.extend_from_slice(path.as_bytes());
        bytes.push(b'\n');
        bytes.extend_from_slice(contents);
    }
    bytes
}

/// Writes the embedded runtime under the cache directory (once per content hash: an
/// existing complete copy is reused) and returns its directory.
fn extract_runtime() -> Result<PathBuf, String> {
    let hash = super::content_hash_bytes(&embedded_bytes());
    let dir = cache_dir()?.join(format!("runtime-{}-{hash:016x}", env!("CARGO_PKG_VERSION")));
    let complete = dir.join(".complete");
    if complete.is_file() {
        return Ok(dir);
    }
    // Written beside the final directory and renamed into place, so a crash halfway
    // (or another bgc extracting at the same time) never leaves a partial runtime.
    let partial = dir.with_extension(format!("partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&partial);
    let cannot =
        |p: &Path, e: std::io::Error| format!("error: cannot write `{}`: {e}", p.display());
    for (path, contents) in embedded::RUNTIME_FILES {
        let file = partial.join(path);
        if let Some(parent) = file.parent() {
            std::fs::create_dir_all(parent).map_err(|e| cannot(parent, e))?;
        }
        std::fs::write(&file, contents).map_err(|e| cannot(&file, e))?;
    }
    std::fs::write(partial.join(".complete"), "").map_err(|e| cannot(&partial, e))?;
    match std::fs::rename(&partial, &dir) {
        Ok(()) => Ok(dir),
        Err(_) if complete.is_file() => {
            // Another bgc got there first with the same content.
            let _ = std::fs::remove_dir_all(&partial);
            Ok(dir)
        }
        Err(e) => Err(cannot(&dir, e)),
    }
}

/// The runtime's fingerprint for the binary's cache key: its manifest and sources, and
/// the workspace manifest and lock file the crate is generated from.
pub fn fingerprint(layout: &Layout) -> String {
    let mut text = super::runtime_fingerprint(&layout.runtime);
    text.push_str(embedded::WORKSPACE_MANIFEST);
    text.push_str(embedded::WORKSPACE_LOCK);
    for line in &layout.mirrored_dependencies {
        text.push_str(line);
    }
    text
}

/// The lock file the crate starts from: the versions bgc was built and tested with.
pub fn lock_file() -> &'static str {
    embedded::WORKSPACE_LOCK
}

/// The non-empty, non-comment lines of `[name]` in a manifest.
fn section_lines(manifest: &str, name: &str) -> Vec<String> {
    let header = format!("[{name}]");
    let mut inside = false;
    let mut lines = Vec::new();
    for line in manifest.lines() {
        let trimmed = line.trim();
        if trimmed.starts_with('[') {
            inside = trimmed == header;
            continue;
        }
        if inside && !trimmed.is_empty() && !trimmed.starts_with('#') {
            lines.push(trimmed.to_string());
        }
    }
    lines
}

/// The workspace half of a simulator crate's manifest: `bgc`'s own `[workspace.package]`,
/// `[workspace.dependencies]` (path entries only for the linked directories) and
/// `[profile.*]` tables, so the linked crates resolve their inherited keys and every
/// unit is compiled with bgc's profile.
pub fn workspace_tables(layout: &Layout) -> String {
    let manifest = embedded::WORKSPACE_MANIFEST;
    let mut out = String::from("[workspace]\nresolver = \"2\"\n\n[workspace.package]\n");
    for line in section_lines(manifest, "workspace.package") {
        out.push_str(&line);
        out.push('\n');
    }
    out.push_str("\n[workspace.dependencies]\n");
    for line in section_lines(manifest, "workspace.dependencies") {
        let linked_path = layout
            .linked
            .iter()
            .any(|(name, _)| line.contains(&format!("path = \"{name}\"")));
        if line.contains("path =") && !linked_path {
            continue;
        }
        out.push_str(&line);
        out.push('\n');
    }
    let profiles: Vec<&str> = manifest
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with("[profile."))
        .collect();
    for header in profiles {
        out.push('\n');
        out.push_str(header);
        out.push('\n');
        for line in section_lines(manifest, header.trim_matches(|c| c == '[' || c == ']')) {
            out.push_str(&line);
            out.push('\n');
        }
    }
    out
}

/// Makes `link` point at `to` (replacing a link that points elsewhere).
pub fn link_dir(link: &Path, to: &Path) -> Result<(), String> {
    if std::fs::read_link(link).ok().as_deref() == Some(to) {
        return Ok(());
    }
    let _ = std::fs::remove_file(link);
    #[cfg(unix)]
    let made = std::os::unix::fs::symlink(to, link);
    #[cfg(windows)]
    let made = std::os::windows::fs::symlink_dir(to, link);
    made.map_err(|e| {
        format!(
            "error: cannot link `{}` to `{}`: {e}",
            link.display(),
            to.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_runtime_is_the_runtime_on_disk() {
        let dir = workspace_dir().join("runtime");
        assert!(embedded::RUNTIME_FILES.len() > 10);
        for (path, contents) in embedded::RUNTIME_FILES {
            assert_eq!(std::fs::read(dir.join(path)).unwrap(), *contents, "{path}");
        }
        for needed in ["Cargo.toml", "assets/DejaVuSans.ttf"] {
            assert!(
                embedded::RUNTIME_FILES.iter().any(|(p, _)| *p == needed),
                "{needed}"
            );
        }
    }

    #[test]
    fn sections_are_read_by_header() {
        let manifest = "[a]\nx = 1\n# note\n\n[a.b]\ny = 2\n[c]\nz = 3\n";
        assert_eq!(section_lines(manifest, "a"), ["x = 1"]);
        assert_eq!(section_lines(manifest, "a.b"), ["y = 2"]);
        assert!(section_lines(manifest, "d").is_empty());
    }
}
