//! No input may panic or hang the front end: random bytes, token soups, mutated valid
//! models, huge and deeply nested inputs. Each case runs parse + elaborate (through a
//! file on disk, so imports and tables are exercised too) and renders the diagnostics.

use bgc_lang::diagnostic::{has_errors, Sources};
use bgc_lang::elaborate::elaborate_source;
use bgc_lang::render_diagnostics;
use proptest::prelude::*;
use std::path::PathBuf;

/// Parse + elaborate + render `text` as if it were `dir/fuzz.bg`; returns whether it
/// had errors. (No wall-time bound here: the front end's own limits bound its work, and
/// its speed is measured in benchmarks, not asserted in tests.)
fn run(text: &str) -> bool {
    run_at(&PathBuf::from("tests/valid/fuzz_input.bg"), text)
}

/// As [`run`], with the text standing in for the file at `path` (so that its imports
/// and tables resolve as for the original).
fn run_at(path: &std::path::Path, text: &str) -> bool {
    let mut sources = Sources::default();
    let id = sources.add(path, text.to_string());
    let (graph, diags) = elaborate_source(&mut sources, id, &[]);
    let rendered = render_diagnostics(&sources, &diags);
    assert!(graph.is_some() || has_errors(&diags));
    assert_eq!(diags.is_empty(), rendered.is_empty());
    has_errors(&diags)
}

fn corpus() -> Vec<(PathBuf, String)> {
    let mut v = Vec::new();
    for dir in [
        "tests/valid",
        "tests/valid/lib",
        "tests/invalid",
        "../models",
        "../models/lib",
    ] {
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "bg"))
            .collect();
        files.sort();
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            v.push((f, text));
        }
    }
    v
}

const TOKENS: &[&str] = &[
    "model",
    "submodel",
    "param",
    "input",
    "const",
    "table",
    "signal",
    "output",
    "init",
    "group",
    "for",
    "in",
    "beam",
    "point",
    "at",
    "import",
    "Se",
    "Sf",
    "MSe",
    "MSf",
    "I",
    "C",
    "R",
    "TF",
    "MTF",
    "GY",
    "MGY",
    "0",
    "1",
    "->",
    ";",
    ":",
    "=",
    "==",
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ",",
    ".",
    "..",
    "..=",
    "+",
    "-",
    "*",
    "/",
    "^",
    "<",
    ">=",
    "&&",
    "||",
    "!",
    "x",
    "y",
    "t",
    "e",
    "f",
    "p",
    "q",
    "m",
    "k",
    "a.b",
    "v[1]",
    ".1",
    ".2",
    "1e5",
    "0.5",
    "sin",
    "integral",
    "if",
    "\"data/torque.csv\"",
    "\"lib/parts.bg\"",
    "//c\n",
    "/*",
    "*/",
    "\n",
    " ",
    "[kg]",
    "mass[i]",
    "frame.F",
    "🦀",
];

fn soup() -> impl Strategy<Value = String> {
    prop::collection::vec(prop::sample::select(TOKENS), 0..200).prop_map(|t| t.join(" "))
}

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    Delete(usize, usize),
    Duplicate(usize, usize),
    Swap(usize, usize),
    Insert(usize, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), 1..20usize).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (any::<usize>(), 1..40usize).prop_map(|(a, n)| Mutation::Duplicate(a, n)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::Swap(a, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(a, c)| Mutation::Insert(a, c)),
    ]
}

fn mutate(text: &str, muts: &[Mutation]) -> String {
    let mut b: Vec<u8> = text.as_bytes().to_vec();
    for m in muts {
        let n = b.len().max(1);
        match *m {
            Mutation::Truncate(a) => b.truncate(a % n),
            Mutation::Delete(a, k) => {
                let a = a % n;
                let e = (a + k).min(b.len());
                if a < e {
                    b.drain(a..e);
                }
            }
            Mutation::Duplicate(a, k) => {
                let a = a % n;
                let e = (a + k).min(b.len());
                if a < e {
                    let piece: Vec<u8> = b[a..e].to_vec();
                    b.splice(a..a, piece);
                }
            }
            Mutation::Swap(x, y) => {
                if !b.is_empty() {
                    let (x, y) = (x % b.len(), y % b.len());
                    b.swap(x, y);
                }
            }
            Mutation::Insert(a, c) => {
                let a = a % (b.len() + 1);
                b.insert(a, c);
            }
        }
    }
    // Sources hold text; invalid UTF-8 is rejected when a file is read (tested below).
    String::from_utf8_lossy(&b).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        run(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn token_soup(text in soup()) {
        run(&text);
    }

    #[test]
    fn token_soup_in_a_model(text in soup()) {
        run(&format!("model m {{ {text} }}"));
    }

}

proptest! {
    #![proptest_config(ProptestConfig { cases: 20000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_models(which in any::<prop::sample::Index>(), muts in prop::collection::vec(mutation(), 1..6)) {
        let c = corpus();
        let (path, text) = &c[which.index(c.len())];
        run_at(path, &mutate(text, &muts));
    }
}

/// Inputs just under the model size limit (`MAX_MODEL_BYTES`, 8 MiB) go through every
/// stage; one byte more is refused before parsing.
#[test]
fn inputs_near_the_size_limit() {
    let size = bgc_lang::elaborate::MAX_MODEL_BYTES as usize - 1000;
    // A long valid model: many statements.
    let mut s = String::from("model big {\n Se push = 1; 1 v; push -> v;\n");
    let mut i = 0;
    while s.len() < size - 100 {
        s.push_str(&format!(
            " I m{i} = 1; v -> m{i}; // padding padding padding\n"
        ));
        i += 1;
    }
    s.push_str("}\n");
    assert!(!run(&s));
    // One enormous expression.
    let mut e = String::from("model big { signal x = 1");
    while e.len() < size {
        e.push_str(" + 1");
    }
    e.push_str("; }");
    assert!(run(&e));
    // Garbage.
    let g: String = (0..size as u32)
        .map(|i| char::from(b"{(;x->=1 ]"[(i % 10) as usize]))
        .collect();
    assert!(run(&g));
    // Over the limit: refused, with the size and the limit.
    let over = " ".repeat(bgc_lang::elaborate::MAX_MODEL_BYTES as usize + 1) + &s;
    let mut sources = Sources::default();
    let id = sources.add("tests/valid/fuzz_input.bg", over);
    let (graph, diags) = elaborate_source(&mut sources, id, &[]);
    assert!(graph.is_none());
    let text = render_diagnostics(&sources, &diags);
    assert!(
        text.contains("more than the 8 MiB a model may hold"),
        "{text}"
    );
}

#[test]
fn deep_nesting_is_refused_not_overflowed() {
    for open in ["(", "[", "{"] {
        let close = match open {
            "(" => ")",
            "[" => "]",
            _ => "}",
        };
        let text = format!(
            "model m {{ signal x = {}1{}; }}",
            open.repeat(10_000),
            close.repeat(10_000)
        );
        assert!(run(&text));
    }
    // Just under the limit works.
    let text = format!(
        "model m {{ signal x = {}1{}; }}",
        "(".repeat(250),
        ")".repeat(250)
    );
    assert!(!run(&text));
    // Deep unary chains and power chains are bounded too.
    let text = format!("model m {{ signal x = {}1; }}", "-".repeat(100_000));
    assert!(run(&text));
    let text = format!("model m {{ signal x = 2{}; }}", "^2".repeat(100_000));
    assert!(run(&text));
}

#[test]
fn runaway_expansion_is_bounded() {
    assert!(run("model m { for i in 0..1000000000000 { } }"));
    let nested = "model m { for a in 0..2000 { for b in 0..2000 { 1 j[a][b]; } } }";
    assert!(run(nested));
    let tree =
        "submodel a(x) { 1 x; } submodel b(x) { 1 x; for i in 1..=30 { a n[i]; n[i].x -> x; } }
        submodel c(x) { 1 x; for i in 1..=30 { b n[i]; n[i].x -> x; } }
        submodel d(x) { 1 x; for i in 1..=30 { c n[i]; n[i].x -> x; } }
        model m { 1 v; d top; top.x -> v; }";
    // 27,000 instances: large but within the budget, and valid.
    assert!(!run(tree));
    let bigger = tree.replace("model m { 1 v; d top; top.x -> v; }", "submodel e(x) { 1 x; for i in 1..=30 { d n[i]; n[i].x -> x; } }\n submodel f(x) { 1 x; for i in 1..=30 { e n[i]; n[i].x -> x; } }\n model m { 1 v; f top; top.x -> v; }");
    assert!(run(&bigger));
}

#[test]
fn binary_file_is_an_error() {
    let dir = std::env::temp_dir().join(format!("bgc-robust-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("binary.bg");
    std::fs::write(&path, [0xff, 0xfe, 0x00, 0x80, b'm']).unwrap();
    let mut sources = Sources::default();
    let (g, d) = bgc_lang::elaborate::elaborate_file(&mut sources, &path, &[]);
    assert!(g.is_none() && has_errors(&d));
    assert!(render_diagnostics(&sources, &d).contains("not UTF-8"));
    std::fs::remove_dir_all(&dir).ok();
}
