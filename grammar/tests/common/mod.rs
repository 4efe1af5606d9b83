//! What the language crate's corpus tests share: the corpus files of a folder, and the
//! diagnostics each invalid file's header says it must report.

// Each test binary compiles this module on its own and uses only part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The `.bg` files of `dir`, sorted so that snapshots are taken in a stable order.
pub fn bg_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bg"))
        .collect();
    v.sort();
    v
}

/// The `// expect: ...` lines of a file's header comment.
pub fn expectations_of(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .take_while(|l| l.starts_with("//"))
        .filter_map(|l| l.strip_prefix("// expect: "))
        .map(str::to_string)
        .collect()
}

/// Fails unless the file's header names at least one expected diagnostic and every one
/// of them is in `rendered`.
pub fn check_expectations(path: &Path, rendered: &str) {
    let expected = expectations_of(path);
    assert!(
        !expected.is_empty(),
        "{}: the header names no `// expect: error: ...` diagnostic",
        path.display()
    );
    for e in &expected {
        assert!(
            rendered.contains(e.as_str()),
            "{}: expected `{e}`, got:\n{rendered}",
            path.display()
        );
    }
}
