//! Untrusted models and the files they name (issue 11): only regular files are read,
//! within documented size limits; bad CSV rows and long lines are quoted as bounded
//! excerpts; `ReadPolicy::confine` keeps imports and tables inside the model's folder
//! tree, symbolic links included; non-finite numbers and too deep nesting are refused
//! with their location and the right words.

use bgc_lang::diagnostic::{has_errors, Sources};
use bgc_lang::driver::{front_end, Until};
use bgc_lang::elaborate::{
    elaborate_file_with, elaborate_source, ReadPolicy, MAX_MODEL_BYTES, MAX_TABLE_BYTES,
};
use bgc_lang::render_diagnostics;
use std::path::{Path, PathBuf};

/// A fresh folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bgc-untrusted-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const MSD_BODY: &str = "Se f = 1; 1 v; I m = 1; C k = 1; f -> v; v -> m; v -> k;";

/// Elaborates `path` under `policy`: (accepted, rendered diagnostics).
fn elaborate(path: &Path, policy: ReadPolicy) -> (bool, String) {
    let mut sources = Sources::default();
    let (g, d) = elaborate_file_with(&mut sources, path, &[], policy);
    assert_eq!(g.is_some(), !has_errors(&d));
    (g.is_some(), render_diagnostics(&sources, &d))
}

/// A model with `table t = "<table>";` read by `signal s = t(t);`.
fn table_model(dir: &Path, table: &str) -> PathBuf {
    let path = dir.join("m.bg");
    std::fs::write(
        &path,
        format!("model m {{ table tab = {table:?}; signal s = tab(t); {MSD_BODY} }}\n"),
    )
    .unwrap();
    path
}

#[test]
fn devices_pipes_and_directories_are_not_read() {
    let dir = scratch("devices");
    std::fs::create_dir_all(dir.join("folder")).unwrap();
    let mut cases = vec![
        ("/dev/zero", "not a regular file"),
        ("/dev/stdin", "not a regular file"),
        ("/dev/null", "not a regular file"),
        ("folder", "is a directory"),
    ];
    // A FIFO with no writer: opening it would wait forever.
    let fifo = dir.join("fifo.csv");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        cases.push(("fifo.csv", "not a regular file"));
    }
    for (table, expected) in &cases {
        let (ok, text) = elaborate(&table_model(&dir, table), ReadPolicy::default());
        assert!(!ok, "{table}");
        assert!(text.contains("cannot read table `tab`"), "{table}: {text}");
        assert!(text.contains(expected), "{table}: {text}");
    }
    for import in ["/dev/zero", "folder"] {
        let path = dir.join("i.bg");
        std::fs::write(
            &path,
            format!("import {import:?};\nmodel m {{ {MSD_BODY} }}\n"),
        )
        .unwrap();
        let (ok, text) = elaborate(&path, ReadPolicy::default());
        assert!(!ok && text.contains("cannot import"), "{import}: {text}");
    }
    // The model file itself.
    let mut sources = Sources::default();
    let (g, d) = elaborate_file_with(
        &mut sources,
        Path::new("/dev/zero"),
        &[],
        ReadPolicy::default(),
    );
    assert!(g.is_none());
    assert!(render_diagnostics(&sources, &d).contains("not a regular file"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn size_limits_are_enforced_and_named() {
    let dir = scratch("sizes");
    // Sparse files: the size is refused before a byte is read.
    let big_table = dir.join("big.csv");
    std::fs::File::create(&big_table)
        .unwrap()
        .set_len(MAX_TABLE_BYTES + 1)
        .unwrap();
    let (ok, text) = elaborate(&table_model(&dir, "big.csv"), ReadPolicy::default());
    assert!(!ok);
    assert!(
        text.contains(&format!("{} bytes", MAX_TABLE_BYTES + 1)),
        "{text}"
    );
    assert!(text.contains("64 MiB a table file may hold"), "{text}");

    let big_model = dir.join("big.bg");
    std::fs::File::create(&big_model)
        .unwrap()
        .set_len(MAX_MODEL_BYTES + 1)
        .unwrap();
    let (ok, text) = elaborate(&big_model, ReadPolicy::default());
    assert!(!ok);
    assert!(text.contains("8 MiB a model may hold"), "{text}");

    // Two imports of 5 MiB each: the second passes the limit on model text together.
    let padding = format!("// {}\n", "x".repeat(1000)).repeat(5 << 10);
    std::fs::write(dir.join("a.bg"), &padding).unwrap();
    std::fs::write(dir.join("b.bg"), &padding).unwrap();
    let main = dir.join("main.bg");
    std::fs::write(
        &main,
        format!("import \"a.bg\";\nimport \"b.bg\";\nmodel m {{ {MSD_BODY} }}\n"),
    )
    .unwrap();
    let (ok, text) = elaborate(&main, ReadPolicy::default());
    assert!(!ok);
    assert!(
        text.contains("read before it") && text.contains("8 MiB"),
        "{text}"
    );
    // One of them alone is fine.
    std::fs::write(
        &main,
        format!("import \"a.bg\";\nmodel m {{ {MSD_BODY} }}\n"),
    )
    .unwrap();
    assert!(elaborate(&main, ReadPolicy::default()).0);

    // Text handed over in memory is held to the same limit.
    let mut sources = Sources::default();
    let id = sources.add(dir.join("mem.bg"), " ".repeat(MAX_MODEL_BYTES as usize + 1));
    let (g, d) = elaborate_source(&mut sources, id, &[]);
    assert!(g.is_none());
    assert!(render_diagnostics(&sources, &d).contains("more than the 8 MiB"));
    std::fs::remove_dir_all(&dir).ok();
}

/// A file that is not a table (shaped like `/etc/passwd`) is quoted at most three rows
/// deep, not line by line.
#[test]
fn a_file_that_is_no_table_is_quoted_in_a_bounded_excerpt() {
    let dir = scratch("passwd");
    let passwd: String = (0..23)
        .map(|i| format!("user{i}:x:{i}:{i}:secret-{i}:/home/user{i}:/bin/sh\n"))
        .collect();
    std::fs::write(dir.join("passwd"), passwd).unwrap();
    let (ok, text) = elaborate(&table_model(&dir, "passwd"), ReadPolicy::default());
    assert!(!ok);
    assert_eq!(text.matches("malformed row").count(), 3, "{text}");
    assert!(text.contains("19 more bad row(s)"), "{text}");
    assert!(!text.contains("secret-5"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn confinement_keeps_reads_in_the_model_folder_tree() {
    let root = scratch("confine");
    let dir = root.join("models");
    std::fs::create_dir_all(dir.join("data")).unwrap();
    std::fs::write(root.join("outside.csv"), "0,0\n1,1\n").unwrap();
    std::fs::write(dir.join("data/inside.csv"), "0,0\n1,1\n").unwrap();
    std::fs::write(root.join("outside.bg"), "// nothing\n").unwrap();
    std::os::unix::fs::symlink(root.join("outside.csv"), dir.join("data/escape.csv")).unwrap();
    std::os::unix::fs::symlink(dir.join("data/inside.csv"), dir.join("link.csv")).unwrap();
    let confined = ReadPolicy { confine: true };
    for (table, allowed) in [
        ("data/inside.csv", true),
        ("link.csv", true),
        ("data/../data/inside.csv", true),
        ("../outside.csv", false),
        ("data/escape.csv", false),
        ("/etc/passwd", false),
    ] {
        let path = table_model(&dir, table);
        let (ok, text) = elaborate(&path, confined);
        assert_eq!(ok, allowed, "{table}: {text}");
        if !allowed {
            assert!(
                text.contains("outside the model's folder"),
                "{table}: {text}"
            );
            assert!(text.contains("--confine"), "{table}: {text}");
        }
        // Without confinement the regular files are read.
        if table != "/etc/passwd" {
            assert!(elaborate(&path, ReadPolicy::default()).0, "{table}");
        }
    }
    let path = dir.join("imports.bg");
    std::fs::write(
        &path,
        format!("import \"../outside.bg\";\nmodel m {{ {MSD_BODY} }}\n"),
    )
    .unwrap();
    let (ok, text) = elaborate(&path, confined);
    assert!(
        !ok && text.contains("cannot import") && text.contains("outside"),
        "{text}"
    );
    assert!(elaborate(&path, ReadPolicy::default()).0);
    std::fs::remove_dir_all(&root).ok();
}

/// A 5 MB line is not reprinted: the excerpt is a window around the error, and the
/// location is still the real line and column.
#[test]
fn long_lines_are_clipped_around_the_error() {
    let dir = scratch("long-line");
    let path = dir.join("long.bg");
    let pad = " ".repeat(5_000_000);
    let text = format!("model m {{\n{MSD_BODY}{pad}signal s = nowhere_at_all + 1; }}\n");
    std::fs::write(&path, &text).unwrap();
    let (ok, rendered) = elaborate(&path, ReadPolicy::default());
    assert!(!ok);
    assert!(rendered.len() < 4_000, "{} bytes rendered", rendered.len());
    assert!(rendered.contains("nowhere_at_all"), "{rendered}");
    assert!(rendered.contains('…'), "{rendered}");
    let column = MSD_BODY.len() + pad.len() + "signal s = ".len() + 1;
    assert!(
        rendered.contains(&format!("long.bg:2:{column}")),
        "{rendered}"
    );
    // Short lines are shown whole, as before.
    std::fs::write(&path, "model m {\n    signal s = nowhere_at_all + 1;\n}\n").unwrap();
    let (_, rendered) = elaborate(&path, ReadPolicy::default());
    assert!(
        rendered.contains("    signal s = nowhere_at_all + 1;"),
        "{rendered}"
    );
    assert!(rendered.contains("long.bg:2:16"), "{rendered}");
    assert!(!rendered.contains('…'), "{rendered}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Runs the whole front end on `model` text: the rendered diagnostics.
fn front_end_of(name: &str, model: &str) -> (bool, String) {
    let dir = scratch(name);
    let path = dir.join("m.bg");
    std::fs::write(&path, model).unwrap();
    let out = front_end(&path, &[], Until::System);
    let ok = out.system.is_some();
    let text = out.rendered();
    std::fs::remove_dir_all(&dir).ok();
    (ok, text)
}

#[test]
fn non_finite_numbers_are_refused_where_they_are_written() {
    for (name, decl, expected, location) in [
        (
            "literal",
            "param p = 1e999;",
            "the number `1e999` is not a finite",
            "m.bg:1:21",
        ),
        (
            "const-nan",
            "const c = 0/0;",
            "const `c` is NaN",
            "m.bg:1:21",
        ),
        (
            "const-inf",
            "const c = 2^5000;",
            "const `c` is inf",
            "m.bg:1:21",
        ),
        (
            "param-nan",
            "param p = 0/0;",
            "parameter `p` is NaN",
            "m.bg:1:",
        ),
        (
            "param-inf",
            "param q = 0; param p = 1/q;",
            "parameter `p` is inf",
            "m.bg:1:",
        ),
    ] {
        let model = format!("model m {{ {decl} {MSD_BODY} }}\n");
        let (ok, text) = front_end_of(name, &model);
        assert!(!ok, "{name}: accepted");
        assert!(text.contains(expected), "{name}: {text}");
        assert!(text.contains(location), "{name}: {text}");
    }
    // Large but finite numbers are fine.
    let (ok, text) = front_end_of(
        "finite",
        &format!("model m {{ param p = 1e300; {MSD_BODY} }}\n"),
    );
    assert!(ok, "{text}");
}

#[test]
fn nesting_past_the_depth_limit_says_so() {
    let mut text = String::from("submodel s0(p) { 1 p; }\n");
    for i in 1..=70 {
        text.push_str(&format!(
            "submodel s{i}(p) {{ 1 p; s{} inner; inner.p -> p; }}\n",
            i - 1
        ));
    }
    text.push_str(&format!("model m {{ {MSD_BODY} s70 top; top.p -> v; }}\n"));
    let (ok, rendered) = front_end_of("depth", &text);
    assert!(!ok);
    assert!(rendered.contains("depth limit was reached"), "{rendered}");
    assert!(!rendered.contains("contains itself"), "{rendered}");
    // A real cycle is still called one.
    let cyclic = format!("submodel a(p) {{ 1 p; a inner; inner.p -> p; }}\nmodel m {{ {MSD_BODY} a top; top.p -> v; }}\n");
    let (ok, rendered) = front_end_of("cycle", &cyclic);
    assert!(!ok && rendered.contains("contains itself"), "{rendered}");
}
