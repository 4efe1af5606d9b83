//! Large models get their `eval` split into functions of bounded size; small ones keep
//! the single straight-line function. (That the split code computes what the single
//! function and the interpreter compute is the differential test's job: `models/
//! chain.bg` is split and is checked there to 1e-12.)

use std::path::Path;

fn generated(model: &str, consts: &[(&str, f64)]) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(model);
    let consts: Vec<(String, f64)> = consts.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    let system = bgc_codegen::compile_file(&path, &consts).unwrap();
    bgc_codegen::generate(&system)
}

/// The number of statements of every function in the generated file, by name.
fn statements_per_function(code: &str) -> Vec<(String, usize)> {
    let file: syn::File = syn::parse_str(code).unwrap();
    let mut out = Vec::new();
    for item in file.items {
        if let syn::Item::Impl(imp) = item {
            for item in imp.items {
                if let syn::ImplItem::Fn(f) = item {
                    out.push((f.sig.ident.to_string(), f.block.stmts.len()));
                }
            }
        }
    }
    out
}

#[test]
fn the_largest_function_does_not_grow_with_the_model() {
    let mut largest = Vec::new();
    for n in [100.0, 400.0, 1000.0] {
        let code = generated("chain.bg", &[("n", n)]);
        let functions = statements_per_function(&code);
        let parts = functions
            .iter()
            .filter(|(name, _)| name.starts_with("eval_part_"))
            .count();
        // About 12 steps per mass, 256 steps per part.
        assert!(
            parts >= (12.0 * n / 256.0) as usize,
            "n = {n}: {parts} parts"
        );
        assert!(
            functions
                .iter()
                .any(|(name, _)| name == "eval_outputs_part_0"),
            "n = {n}"
        );
        let biggest = functions
            .iter()
            .filter(|(name, _)| name.starts_with("eval"))
            .map(|(_, len)| *len)
            .max()
            .unwrap();
        largest.push(biggest);
    }
    // Each part holds at most 256 steps and, around them, the reads of what they take
    // from earlier parts (a few leaves per step of the chain) and the writes of what
    // later parts take: bounded by the part's size, not the model's. (The driver
    // `eval` grows by one call per part.)
    assert!(largest.iter().all(|&len| len <= 4 * 256), "{largest:?}");
    assert!(
        largest[2] <= largest[1] + 8,
        "the largest function grew from n = 400 to n = 1000: {largest:?}"
    );
}

#[test]
fn small_models_keep_one_eval() {
    for model in ["msd.bg", "truck.bg", "beam.bg"] {
        let code = generated(model, &[]);
        assert!(!code.contains("eval_part_"), "{model} was split");
        assert!(code.contains("fn eval<"), "{model}");
    }
}

/// Entries of each `const NAME: &[T] = &[...]` declared in `info`'s body.
fn info_list_lengths(code: &str) -> Vec<(String, usize)> {
    let file: syn::File = syn::parse_str(code).unwrap();
    let mut out = Vec::new();
    for item in file.items {
        let syn::Item::Impl(imp) = item else { continue };
        for item in imp.items {
            let syn::ImplItem::Fn(f) = item else { continue };
            if f.sig.ident != "info" {
                continue;
            }
            for stmt in &f.block.stmts {
                if let syn::Stmt::Item(syn::Item::Const(c)) = stmt {
                    if let syn::Expr::Reference(r) = &*c.expr {
                        if let syn::Expr::Array(a) = &*r.expr {
                            out.push((c.ident.to_string(), a.elems.len()));
                        }
                    }
                }
            }
        }
    }
    out
}

/// The functions that only call their parts or name their lists' parts, one statement
/// per part: they grow by one statement per 256 steps, states, parameters or entries.
const DRIVERS: [&str; 5] = ["eval", "prepare", "initial_state", "stored_energy", "info"];

#[test]
fn every_straight_line_item_of_a_large_model_is_bounded() {
    // 1,000 masses: 2,000 states (initial state, energies and metadata are split);
    // 150 cells: 751 parameters and 150 constants (prepare is split).
    let chain = generated("chain.bg", &[("n", 1000.0)]);
    let cells_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("example/models/cells.bg");
    let cells = bgc_codegen::generate(&bgc_codegen::compile_file(&cells_path, &[]).unwrap());
    for (code, parts) in [
        (
            &chain,
            &[
                "initial_state_part_7",
                "stored_energy_part_7",
                "eval_part_0",
            ][..],
        ),
        (&cells, &["prepare_part_3"][..]),
    ] {
        let functions = statements_per_function(code);
        for part in parts {
            assert!(functions.iter().any(|(name, _)| name == part), "no {part}");
        }
        let split = |name: &str| {
            let first = format!("{name}_part_0");
            name == "info" || functions.iter().any(|(f, _)| *f == first)
        };
        for (name, len) in &functions {
            // A part holds at most 256 steps, values or entries, with the reads of
            // what it takes from earlier parts around them. A driver only calls its
            // parts; an item that was not split (cells has 150 states, so one
            // `initial_state` reading the parameters it needs) is bounded as a part is.
            let bound = if DRIVERS.contains(&name.as_str()) && split(name) {
                128
            } else {
                4 * 256
            };
            assert!(*len <= bound, "{name} has {len} statements");
        }
    }
    let lists = info_list_lengths(&chain);
    assert!(
        lists.iter().any(|(name, _)| name == "BONDS_PART_1"),
        "{lists:?}"
    );
    assert!(lists.iter().all(|&(_, len)| len <= 256), "{lists:?}");
    // A small model keeps its literal lists and single functions.
    let truck = generated("truck.bg", &[]);
    assert!(info_list_lengths(&truck).is_empty());
    assert!(!truck.contains("_part_"));
}
