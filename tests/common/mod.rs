//! What the integration tests share: running the `bgc` binary as a user does, and
//! reading its output.

// Each test binary compiles this module on its own and uses only part of it.
#![allow(dead_code)]

use std::process::{Command, Output};

/// `bgc ARGS`, run from the workspace root (so that `models/...` paths resolve).
pub fn bgc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bgc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the bgc binary runs")
}

/// Bytes of stdout or stderr as text (lossy: a test must still see broken UTF-8).
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}
