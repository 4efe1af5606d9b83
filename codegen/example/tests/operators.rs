//! One meaning per operator: every operator and built-in function, evaluated through
//! the compiler's four paths on the same inputs, gives the same bits, and the bits
//! `f64` arithmetic gives.
//!
//! The paths (cases in `models/operators.bg`, see its header):
//! 1. `const` folding by elaboration (`folded_N`, a parameter default);
//! 2. a parameter default computed from parameters: the equations' evaluation
//!    (`ModelInfo` defaults) and `prepare` (`defaulted_N`);
//! 3. a parameter-only output hoisted into a constant (`hoisted_N`);
//! 4. an output that reads time, evaluated at every call (`running_N`);
//!
//! each through the interpreter and through the generated code.

use bgc_codegen_example::registry::ENTRIES;
use bgc_lang::expr::{BinOp, Func};
use bgc_lang::interpret::Interpreter;
use bgc_runtime::Model;
use std::hint::black_box;

fn f(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// (case, a, b, the value `f64` arithmetic gives). The inputs pass through
/// `black_box` so that the expected values are computed at run time, by the same
/// `powi` the model calls, not by the compiler's constant folder.
fn cases() -> Vec<(&'static str, f64, f64, f64)> {
    vec![
        ("op_add", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            a + b
        }),
        ("op_sub", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            a - b
        }),
        ("op_mul", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            a * b
        }),
        ("op_div", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            a / b
        }),
        ("op_pow_integer", 1.1, 0.0, {
            let (a, b): (f64, f64) = black_box((1.1, 0.0));
            let _ = (a, b);
            a.powi(3)
        }),
        ("op_pow_integer_large", 1.3, 0.0, {
            let (a, b): (f64, f64) = black_box((1.3, 0.0));
            let _ = (a, b);
            a.powi(7)
        }),
        ("op_pow_negative", 1.1, 0.0, {
            let (a, b): (f64, f64) = black_box((1.1, 0.0));
            let _ = (a, b);
            a.powi(-2)
        }),
        ("op_pow_fractional", 1.1, 0.0, {
            let (a, b): (f64, f64) = black_box((1.1, 0.0));
            let _ = (a, b);
            a.powf(0.5)
        }),
        ("op_pow_computed", 1.7, 2.3, {
            let (a, b): (f64, f64) = black_box((1.7, 2.3));
            let _ = (a, b);
            a.powf(b)
        }),
        ("op_lt", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            f(a < b)
        }),
        ("op_le", 0.5, 0.5, {
            let (a, b): (f64, f64) = black_box((0.5, 0.5));
            let _ = (a, b);
            f(a <= b)
        }),
        ("op_gt", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            f(a > b)
        }),
        ("op_ge", -1.2, 0.7, {
            let (a, b): (f64, f64) = black_box((-1.2, 0.7));
            let _ = (a, b);
            f(a >= b)
        }),
        ("op_eq", 0.5, 0.5, {
            let (a, b): (f64, f64) = black_box((0.5, 0.5));
            let _ = (a, b);
            f(a == b)
        }),
        ("op_ne", 0.5, 0.5, {
            let (a, b): (f64, f64) = black_box((0.5, 0.5));
            let _ = (a, b);
            f(a != b)
        }),
        ("op_and", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            f(a != 0.0 && b != 0.0)
        }),
        ("op_or", 0.0, -1.2, {
            let (a, b): (f64, f64) = black_box((0.0, -1.2));
            let _ = (a, b);
            f(a != 0.0 || b != 0.0)
        }),
        ("op_neg", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            -a
        }),
        ("op_not", 0.0, 0.0, {
            let (a, b): (f64, f64) = black_box((0.0, 0.0));
            let _ = (a, b);
            f(a == 0.0)
        }),
        ("op_if", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            if a > b {
                a * 2.0
            } else {
                b * 3.0
            }
        }),
        ("fn_sin", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            a.sin()
        }),
        ("fn_cos", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            a.cos()
        }),
        ("fn_tan", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            a.tan()
        }),
        ("fn_asin", 0.3, 0.0, {
            let (a, b): (f64, f64) = black_box((0.3, 0.0));
            let _ = (a, b);
            a.asin()
        }),
        ("fn_acos", 0.3, 0.0, {
            let (a, b): (f64, f64) = black_box((0.3, 0.0));
            let _ = (a, b);
            a.acos()
        }),
        ("fn_atan", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            a.atan()
        }),
        ("fn_atan2", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            a.atan2(b)
        }),
        ("fn_sinh", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            a.sinh()
        }),
        ("fn_cosh", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            a.cosh()
        }),
        ("fn_tanh", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            a.tanh()
        }),
        ("fn_exp", 0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((0.7, 0.0));
            let _ = (a, b);
            a.exp()
        }),
        ("fn_ln", 2.5, 0.0, {
            let (a, b): (f64, f64) = black_box((2.5, 0.0));
            let _ = (a, b);
            a.ln()
        }),
        ("fn_log10", 2.5, 0.0, {
            let (a, b): (f64, f64) = black_box((2.5, 0.0));
            let _ = (a, b);
            a.log10()
        }),
        ("fn_sqrt", 2.5, 0.0, {
            let (a, b): (f64, f64) = black_box((2.5, 0.0));
            let _ = (a, b);
            a.sqrt()
        }),
        ("fn_abs", -0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((-0.7, 0.0));
            let _ = (a, b);
            a.abs()
        }),
        ("fn_sign", -0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((-0.7, 0.0));
            let _ = (a, b);
            -1.0
        }),
        ("fn_min", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            b
        }),
        ("fn_max", 0.7, -1.2, {
            let (a, b): (f64, f64) = black_box((0.7, -1.2));
            let _ = (a, b);
            a
        }),
        ("fn_sat", 1.7, 0.0, {
            let (a, b): (f64, f64) = black_box((1.7, 0.0));
            let _ = (a, b);
            1.0
        }),
        ("fn_pow", 2.5, 3.0, {
            let (a, b): (f64, f64) = black_box((2.5, 3.0));
            let _ = (a, b);
            a.powf(b)
        }),
        ("fn_floor", -0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((-0.7, 0.0));
            let _ = (a, b);
            -1.0
        }),
        ("fn_ceil", -0.7, 0.0, {
            let (a, b): (f64, f64) = black_box((-0.7, 0.0));
            let _ = (a, b);
            -0.0
        }),
        ("fn_beam_root", 2.0, 0.0, {
            let (a, b): (f64, f64) = black_box((2.0, 0.0));
            let _ = (a, b);
            bgc_runtime::beam::free_free_root(2)
        }),
        ("fn_beam_shape", 0.3, 1.5, {
            let (a, b): (f64, f64) = black_box((0.3, 1.5));
            let _ = (a, b);
            bgc_runtime::beam::mode_shape(2, a, b)
        }),
    ]
}

fn models() -> (&'static dyn Model, Interpreter) {
    let entry = ENTRIES
        .iter()
        .find(|e| e.module == "file_operators")
        .expect("build.rs compiles models/operators.bg");
    let generated = entry.model.expect("models/operators.bg compiles");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/models/operators.bg");
    let system = bgc_codegen::compile_file(path.as_ref(), &[]).expect("compiles");
    (generated, Interpreter::new(system))
}

/// Every value one case takes, named by the path it took.
fn values_of(model: &dyn Model, case: &str) -> Vec<(String, f64)> {
    let info = model.info();
    let k = model.prepare(&[]);
    let mut x = vec![0.0; info.states.len()];
    model.initial_state(&k, &mut x);
    let mut y = vec![0.0; info.outputs.len()];
    model.outputs(0.37, &x, &k, &mut y);
    let param = |name: String| {
        info.parameter_index(&name)
            .unwrap_or_else(|| panic!("{name}"))
    };
    let output = |name: String| info.output_index(&name).unwrap_or_else(|| panic!("{name}"));
    let folded = param(format!("folded_{case}"));
    let defaulted = param(format!("defaulted_{case}"));
    vec![
        ("const folding".into(), info.parameters[folded].default),
        ("const folding, prepared".into(), k[folded]),
        (
            "default of parameters".into(),
            info.parameters[defaulted].default,
        ),
        ("default of parameters, prepared".into(), k[defaulted]),
        ("hoisted".into(), y[output(format!("hoisted_{case}"))]),
        ("at run time".into(), y[output(format!("running_{case}"))]),
    ]
}

#[test]
fn every_operator_and_function_means_the_same_on_every_path() {
    let (generated, interpreter) = models();
    let mut checked = 0;
    for (case, a, b, expected) in cases() {
        // The inputs the model file was written with.
        let info = interpreter.info();
        let input = |n: String| info.parameters[info.parameter_index(&n).unwrap()].default;
        assert_eq!(
            (input(format!("a_{case}")), input(format!("b_{case}"))),
            (a, b),
            "{case}"
        );
        for (who, model) in [
            ("interpreter", &interpreter as &dyn Model),
            ("generated", generated),
        ] {
            for (path, v) in values_of(model, case) {
                assert!(
                    v.to_bits() == expected.to_bits(),
                    "{case}: {who}, {path}: {v:e} ({:#x}), expected {expected:e} ({:#x})",
                    v.to_bits(),
                    expected.to_bits()
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, cases().len() * 12);
}

#[test]
fn the_cases_cover_every_operator_and_function() {
    let names: Vec<&str> = cases().iter().map(|c| c.0).collect();
    for f in Func::ALL {
        let case = format!("fn_{}", f.name());
        assert!(names.contains(&case.as_str()), "no case for {}", f.name());
    }
    let ops = [
        BinOp::Add,
        BinOp::Sub,
        BinOp::Mul,
        BinOp::Div,
        BinOp::Pow,
        BinOp::Lt,
        BinOp::Le,
        BinOp::Gt,
        BinOp::Ge,
        BinOp::Eq,
        BinOp::Ne,
        BinOp::And,
        BinOp::Or,
    ];
    let source = include_str!("../models/operators.bg");
    for op in ops {
        assert!(
            source.lines().any(|l| l.trim_start().starts_with("// op_")
                && l.contains(&format!(" {} ", op.symbol()))),
            "no case for `{}`",
            op.symbol()
        );
    }
    for exponent in ["^ 3", "^ -2", "^ 0.5", "^ b"] {
        assert!(
            source.contains(&format!("a {exponent}")),
            "no `a {exponent}` case"
        );
    }
}
