//! The meaning of every operator and built-in function, written once.
//!
//! Elaboration's `const` folding, the equations' evaluation of parameter defaults,
//! the interpreter and the code generator all evaluate through this module, so the
//! four cannot disagree (a test evaluates every operator and function through all of
//! them on the same inputs and compares the bits).
//!
//! Guarantees:
//! - Arithmetic is the [`Scalar`] trait's: `f64` gives values, `Dual` exact
//!   derivatives, from the same code.
//! - Comparisons and logic give `1` or `0`; a value is true when it is not `0`.
//! - `x ^ y` is `powi` when `y` is known when the model is compiled to be an integer
//!   of magnitude at most 64 (a literal, a negated literal, a `const`), `powf`
//!   otherwise ([`integer_exponent`], [`exponent_as_integer`]).
//! - `beam_root(n)` and `beam_shape(n, s, L)` need a positive integer mode number;
//!   any other value gives NaN ([`mode_number`]). A call with the wrong number of
//!   arguments gives NaN, never a panic (elaboration reports it first).
//! - [`fold`] replaces sub-expressions of fixed numbers by their value and drops
//!   identities that change no value, not even the sign of a zero.

use super::{BinOp, Expr, Func};
use bgc_runtime::Scalar;

/// `Some(n)` when an exponent value is an integer that `powi` takes exactly.
pub fn exponent_as_integer(v: f64) -> Option<i32> {
    (v.fract() == 0.0 && v.abs() <= 64.0).then_some(v as i32)
}

/// `Some(n)` when an exponent is a literal integer (or a negated one) that `powi`
/// takes exactly: the exponents [`evaluate`] and generated code raise with `powi`.
pub fn integer_exponent<L>(e: &Expr<L>) -> Option<i32> {
    match e {
        Expr::Num(v) => exponent_as_integer(*v),
        Expr::Neg(a) => match &**a {
            Expr::Num(v) => exponent_as_integer(-*v),
            _ => None,
        },
        _ => None,
    }
}

/// A binary operator on two scalars, `Pow` as `powf` (the exponent is a run-time
/// value; see [`integer_exponent`] for the literal case).
pub fn apply_bin<T: Scalar>(op: BinOp, a: T, b: T) -> T {
    match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        BinOp::Pow => a.powf(b),
        BinOp::Lt => T::truth(a.value() < b.value()),
        BinOp::Le => T::truth(a.value() <= b.value()),
        BinOp::Gt => T::truth(a.value() > b.value()),
        BinOp::Ge => T::truth(a.value() >= b.value()),
        BinOp::Eq => T::truth(a.value() == b.value()),
        BinOp::Ne => T::truth(a.value() != b.value()),
        BinOp::And => T::truth(a.value() != 0.0 && b.value() != 0.0),
        BinOp::Or => T::truth(a.value() != 0.0 || b.value() != 0.0),
    }
}

/// A binary operator on two numbers both known when the model is compiled (`const`
/// folding, [`fold`]): `Pow` with an integer exponent is `powi`, as it is for a
/// literal exponent at run time.
pub fn apply_bin_known(op: BinOp, a: f64, b: f64) -> f64 {
    match (op, exponent_as_integer(b)) {
        (BinOp::Pow, Some(n)) => a.powi(n),
        _ => apply_bin(op, a, b),
    }
}

/// `!a`: 1 when `a` is 0, else 0.
pub fn apply_not<T: Scalar>(a: T) -> T {
    T::truth(a.value() == 0.0)
}

/// `if(c, a, b)`: `a` when `c` is not 0.
pub fn select<T>(c: f64, a: impl FnOnce() -> T, b: impl FnOnce() -> T) -> T {
    if c != 0.0 {
        a()
    } else {
        b()
    }
}

/// A mode number argument (`beam_root(n)`, `beam_shape(n, ..)`): a positive integer.
pub fn mode_number(v: f64) -> Option<usize> {
    (v >= 1.0 && v.fract() == 0.0 && v <= 1e6).then_some(v as usize)
}

/// A built-in function on its arguments. A wrong number of arguments, or a mode
/// number that is not a positive integer, gives NaN.
pub fn apply_func<T: Scalar>(f: Func, args: &[T]) -> T {
    if args.len() != f.arity() {
        return T::from(f64::NAN);
    }
    let a = args[0];
    match f {
        Func::Sin => a.sin(),
        Func::Cos => a.cos(),
        Func::Tan => a.tan(),
        Func::Asin => a.asin(),
        Func::Acos => a.acos(),
        Func::Atan => a.atan(),
        Func::Atan2 => a.atan2(args[1]),
        Func::Sinh => a.sinh(),
        Func::Cosh => a.cosh(),
        Func::Tanh => a.tanh(),
        Func::Exp => a.exp(),
        Func::Ln => a.ln(),
        Func::Log10 => a.log10(),
        Func::Sqrt => a.sqrt(),
        Func::Abs => a.abs(),
        Func::Sign => a.sign(),
        Func::Min => a.min(args[1]),
        Func::Max => a.max(args[1]),
        Func::Sat => a.sat(),
        Func::Pow => a.powf(args[1]),
        Func::Floor => a.floor(),
        Func::Ceil => a.ceil(),
        Func::BeamRoot => match mode_number(a.value()) {
            Some(n) => T::from(bgc_runtime::beam::free_free_root(n)),
            None => T::from(f64::NAN),
        },
        Func::BeamShape => match mode_number(a.value()) {
            Some(n) => bgc_runtime::beam::mode_shape(n, args[1], args[2]),
            None => T::from(f64::NAN),
        },
    }
}

/// Evaluates an expression over any [`Scalar`]: `leaf` gives the value of a leaf,
/// `table(i, x)` interpolates table `i` at `x`. Allocates nothing.
pub fn evaluate<L, T: Scalar>(
    e: &Expr<L>,
    leaf: &impl Fn(&L) -> T,
    table: &impl Fn(usize, T) -> T,
) -> T {
    match e {
        Expr::Num(v) => T::from(*v),
        Expr::Leaf(l) => leaf(l),
        Expr::Neg(a) => -evaluate(a, leaf, table),
        Expr::Not(a) => apply_not(evaluate(a, leaf, table)),
        Expr::Bin(op, a, b) => {
            if *op == BinOp::Pow {
                if let Some(n) = integer_exponent(b) {
                    return evaluate(a, leaf, table).powi(n);
                }
            }
            apply_bin(*op, evaluate(a, leaf, table), evaluate(b, leaf, table))
        }
        Expr::Call(f, args) if args.len() != f.arity() || args.len() > 3 => T::from(f64::NAN),
        Expr::Call(f, args) => {
            let mut vals = [T::from(0.0); 3];
            for (slot, a) in vals.iter_mut().zip(args) {
                *slot = evaluate(a, leaf, table);
            }
            apply_func(*f, &vals[..args.len()])
        }
        Expr::If(c, a, b) => select(
            evaluate(c, leaf, table).value(),
            || evaluate(a, leaf, table),
            || evaluate(b, leaf, table),
        ),
        Expr::Table(i, a) => table(*i, evaluate(a, leaf, table)),
    }
}

/// Folds sub-expressions of fixed numbers into numbers and drops identities that
/// change no value, not even the sign of a zero (`x * 1`, `x - 0`, `x / 1`, `x ^ 1`,
/// `-(-x)`, `if` on a literal). Leaves (parameters included: they are run-time inputs)
/// are never folded. `x * 0` is kept: it is not 0 when `x` is infinite or NaN.
pub fn fold<L: Clone>(e: &Expr<L>) -> Expr<L> {
    match e {
        Expr::Num(_) | Expr::Leaf(_) => e.clone(),
        Expr::Neg(a) => match fold(a) {
            Expr::Num(v) => Expr::Num(-v),
            Expr::Neg(inner) => *inner,
            a => Expr::Neg(Box::new(a)),
        },
        Expr::Not(a) => match fold(a) {
            Expr::Num(v) => Expr::Num(apply_not(v)),
            a => Expr::Not(Box::new(a)),
        },
        Expr::Bin(op, a, b) => {
            let (a, b) = (fold(a), fold(b));
            match (op, &a, &b) {
                (_, Expr::Num(x), Expr::Num(y)) => Expr::Num(apply_bin_known(*op, *x, *y)),
                (BinOp::Mul, _, Expr::Num(y)) if *y == 1.0 => a,
                (BinOp::Mul, Expr::Num(x), _) if *x == 1.0 => b,
                (BinOp::Div, _, Expr::Num(y)) if *y == 1.0 => a,
                // `x - 0` is `x` for every x; `x + 0` is not (-0 + 0 = +0).
                (BinOp::Sub, _, Expr::Num(y)) if *y == 0.0 && y.is_sign_positive() => a,
                (BinOp::Pow, _, Expr::Num(y)) if *y == 1.0 => a,
                _ => Expr::Bin(*op, Box::new(a), Box::new(b)),
            }
        }
        Expr::Call(f, args) => {
            let args: Vec<Expr<L>> = args.iter().map(fold).collect();
            if args.len() == f.arity() && args.iter().all(|a| matches!(a, Expr::Num(_))) {
                let vals: Vec<f64> = args.iter().map(num).collect();
                Expr::Num(apply_func(*f, &vals))
            } else {
                Expr::Call(*f, args)
            }
        }
        Expr::If(c, a, b) => match fold(c) {
            Expr::Num(v) => select(v, || fold(a), || fold(b)),
            c => Expr::If(Box::new(c), Box::new(fold(a)), Box::new(fold(b))),
        },
        Expr::Table(i, a) => Expr::Table(*i, Box::new(fold(a))),
    }
}

fn num<L>(e: &Expr<L>) -> f64 {
    match e {
        Expr::Num(v) => *v,
        _ => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_negated_literal_exponent_is_an_integer_exponent() {
        let e: Expr<()> = Expr::Neg(Box::new(Expr::Num(2.0)));
        assert_eq!(integer_exponent(&e), Some(-2));
        assert_eq!(integer_exponent::<()>(&Expr::Num(0.5)), None);
        assert_eq!(integer_exponent::<()>(&Expr::Num(65.0)), None);
    }

    #[test]
    fn known_powers_are_the_run_time_powers() {
        let x = 1.1f64;
        assert_eq!(
            apply_bin_known(BinOp::Pow, x, 3.0).to_bits(),
            x.powi(3).to_bits()
        );
        assert_eq!(
            apply_bin_known(BinOp::Pow, x, -2.0).to_bits(),
            x.powi(-2).to_bits()
        );
        assert_eq!(
            apply_bin_known(BinOp::Pow, x, 0.5).to_bits(),
            x.powf(0.5).to_bits()
        );
    }

    #[test]
    fn a_call_with_the_wrong_arity_is_nan() {
        assert!(apply_func(Func::Atan2, &[1.0]).is_nan());
        assert!(apply_func(Func::BeamRoot, &[0.5]).is_nan());
    }
}
