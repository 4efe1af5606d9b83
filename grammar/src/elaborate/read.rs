//! Reading the files a model names: the model itself, its imports and its CSV tables.
//!
//! Model files and the paths in them are untrusted, so every read is bounded:
//! - only regular files are read (a directory, `/dev/zero`, a FIFO, `/dev/stdin` or a
//!   socket is refused before it is opened, and checked again on the open handle);
//! - the model file and its imports together hold at most [`MAX_MODEL_BYTES`] of text,
//!   each CSV table at most [`MAX_TABLE_BYTES`]; the read itself stops one byte past
//!   the limit, so a file that grows while it is read is refused too;
//! - with [`ReadPolicy::confine`] (the `--confine` option of `bgc`), imports and tables
//!   must lie inside the folder of the model file or below it, judged after every
//!   symbolic link and `..` is resolved.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Most bytes of model text read for one model: the model file and every file it
/// imports, together (8 MiB, some 100 000 lines: a model takes about 50 times its
/// size in memory while it is elaborated).
pub const MAX_MODEL_BYTES: u64 = 8 << 20;
/// Most bytes of one CSV table file (64 MiB, some 3 million rows).
pub const MAX_TABLE_BYTES: u64 = 64 << 20;

/// Where the files a model names may be.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadPolicy {
    /// Imports and tables only inside the model file's folder tree.
    pub confine: bool,
}

static CONFINE_BY_DEFAULT: AtomicBool = AtomicBool::new(false);

impl ReadPolicy {
    /// The policy of [`elaborate_file`](super::elaborate_file) and the driver:
    /// unconfined unless [`ReadPolicy::set_process_default`] said otherwise.
    pub fn process_default() -> Self {
        ReadPolicy {
            confine: CONFINE_BY_DEFAULT.load(Ordering::Relaxed),
        }
    }

    /// Sets the policy of every later elaboration in this process (what `bgc
    /// --confine` does before it runs a command).
    pub fn set_process_default(policy: ReadPolicy) {
        CONFINE_BY_DEFAULT.store(policy.confine, Ordering::Relaxed);
    }
}

/// What a file is read as: it decides the limit and the wording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FileKind {
    /// The model file or an import; `used` bytes of model text were read before it.
    Model {
        used: u64,
    },
    Table,
}

/// The reads of one elaboration.
pub(crate) struct Reader {
    /// The canonical folder of the model file, when reads are confined to it (`Err`:
    /// confined, but the folder cannot be resolved).
    root: Option<Result<PathBuf, String>>,
}

impl Reader {
    pub(crate) fn new(policy: ReadPolicy, model: &Path) -> Self {
        let root = policy.confine.then(|| {
            let dir = match model.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            std::fs::canonicalize(dir).map_err(|e| {
                format!(
                    "the model's folder `{}` cannot be resolved: {e}",
                    dir.display()
                )
            })
        });
        Reader { root }
    }

    /// Reads `path` (an import or a table the model names) under the policy.
    pub(crate) fn read(&self, path: &Path, kind: FileKind) -> Result<String, String> {
        let path = self.admit(path)?;
        read_text(&path, kind)
    }

    /// `path` itself, or with confinement its canonical form inside the model's folder.
    fn admit(&self, path: &Path) -> Result<PathBuf, String> {
        let Some(root) = &self.root else {
            return Ok(path.to_path_buf());
        };
        let root = root.as_ref().map_err(Clone::clone)?;
        let real = std::fs::canonicalize(path).map_err(|e| e.to_string())?;
        if real.starts_with(root) {
            Ok(real)
        } else {
            Err(format!(
                "it is `{}`, outside the model's folder `{}`: with --confine, imports and \
                 tables must be in the folder of the model file or below it (symbolic links \
                 and `..` are resolved first)",
                real.display(),
                root.display()
            ))
        }
    }
}

/// `n` bytes, for messages: `52428800 bytes (50.0 MiB)`.
fn size(n: u64) -> String {
    if n < 1 << 20 {
        format!("{n} bytes")
    } else {
        format!("{n} bytes ({:.1} MiB)", n as f64 / (1u64 << 20) as f64)
    }
}

fn too_big(kind: FileKind, len: u64) -> String {
    match kind {
        FileKind::Model { used: 0 } => format!(
            "the file is {}, more than the {} MiB a model may hold (the model file and its \
             imports together); put large data in CSV tables",
            size(len),
            MAX_MODEL_BYTES >> 20
        ),
        FileKind::Model { used } => format!(
            "the file is {}, and with the {} read before it the model would hold more than \
             {} MiB of text (the model file and its imports together); put large data in CSV \
             tables",
            size(len),
            size(used),
            MAX_MODEL_BYTES >> 20
        ),
        FileKind::Table => format!(
            "the file is {}, more than the {} MiB a table file may hold",
            size(len),
            MAX_TABLE_BYTES >> 20
        ),
    }
}

/// Reads a regular UTF-8 file of at most the kind's limit.
pub(crate) fn read_text(path: &Path, kind: FileKind) -> Result<String, String> {
    let limit = match kind {
        FileKind::Model { used } => MAX_MODEL_BYTES.saturating_sub(used),
        FileKind::Table => MAX_TABLE_BYTES,
    };
    let regular = |meta: &std::fs::Metadata| -> Result<(), String> {
        if meta.is_dir() {
            Err("it is a directory, not a file".into())
        } else if !meta.is_file() {
            Err(
                "it is not a regular file (a device, a pipe or a socket): bgc reads models \
                 and tables from regular files only"
                    .into(),
            )
        } else if meta.len() > limit {
            Err(too_big(kind, meta.len()))
        } else {
            Ok(())
        }
    };
    // Checked before opening: opening a FIFO would wait for a writer.
    regular(&std::fs::metadata(path).map_err(|e| e.to_string())?)?;
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    // And on the handle, in case the path was replaced in between.
    regular(&file.metadata().map_err(|e| e.to_string())?)?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(too_big(kind, bytes.len() as u64));
    }
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        )
    })
}
