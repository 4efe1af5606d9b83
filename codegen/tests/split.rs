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
