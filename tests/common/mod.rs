//! What the integration tests share: running the `bgc` binary as a user does, and
//! reading its output.

// Each test binary compiles this module on its own and uses only part of it.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// `bgc ARGS`, run from the workspace root (so that `models/...` paths resolve).
pub fn bgc(args: &[&str]) -> Output {
    bgc_env(args, &[])
}

/// `bgc ARGS` with the environment variables `vars` set.
pub fn bgc_env(args: &[&str], vars: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bgc"))
        .args(args)
        .envs(vars.iter().copied())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the bgc binary runs")
}

/// Bytes of stdout or stderr as text (lossy: a test must still see broken UTF-8).
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `bgc ARGS` on the interpreter: `--interpret` goes after the subcommands that
/// otherwise build a simulator, so a test of the numbers, which do not depend on the
/// backend, needs no compiled simulator per model.
pub fn bgc_interpreted(args: &[&str]) -> Output {
    let mut words = args.to_vec();
    if matches!(words.first(), Some(&"compare") | Some(&"linearize")) {
        words.insert(1, "--interpret");
    }
    bgc(&words)
}

/// The JSON a successful run printed; a failed run fails the test with its stderr.
pub fn json_of<T: serde::de::DeserializeOwned>(out: &Output) -> T {
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&out.stdout)))
}

/// An empty folder of the system's temporary directory, named by the test binary's
/// `prefix`, the test's `name` and the process, so that parallel runs do not meet.
pub fn temp_dir(prefix: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bgc-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `bgc ARGS` must be refused as a usage error (exit 2) whose message holds every
/// one of `expected`; returns the message.
pub fn usage_error(args: &[&str], expected: &[&str]) -> String {
    let out = bgc(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for e in expected {
        assert!(err.contains(e), "no `{e}` in:\n{err}");
    }
    err
}
