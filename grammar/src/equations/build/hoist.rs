//! Equation building, hoisting: parameter-only sub-expressions become run-time constants.
//!
//! A constant is named so that a reader of `bgc equations` or of generated code can
//! place it: after the expression it stands for, in words, when that reads without
//! parentheses (`front.tyre.c4 / front.tyre.P` is `c_front_tyre_c4_per_P`: the
//! parameters' common owner first, then their own names; `2 * pi / len` is
//! `c_2_pi_per_len`, `-M_F * g` `c_neg_M_F_g`); otherwise after the variable it was
//! hoisted from and the parameters it reads (`c_ab_to_b_R3_R5_R1`); a name of more than
//! 40 characters falls back to the variable's alone (`c_gravity_x`). Names are made
//! unique against every constant, variable and parameter (`intern_constant`).

use super::*;

/// Replaces every maximal parameter-only sub-expression (not a bare leaf) by a constant.
pub(super) fn hoist(b: &mut Builder, e: &IrExpr, hint: &str) -> IrExpr {
    if parameter_only(e) {
        return if matches!(e, Expr::Leaf(_)) {
            e.clone()
        } else {
            let hint = ["e_", "f_", "d_"]
                .iter()
                .find_map(|p| hint.strip_prefix(p))
                .unwrap_or(hint);
            let name = constant_name(b, e, hint).unwrap_or_else(|| hint.to_string());
            Expr::Leaf(Leaf::Const(b.intern_constant(e.clone(), &name)))
        };
    }
    if let Some(h) = hoist_product(b, e, hint) {
        return h;
    }
    match e {
        Expr::Num(_) | Expr::Leaf(_) => e.clone(),
        Expr::Neg(a) => Expr::Neg(Box::new(hoist(b, a, hint))),
        Expr::Not(a) => Expr::Not(Box::new(hoist(b, a, hint))),
        Expr::Table(t, a) => Expr::Table(*t, Box::new(hoist(b, a, hint))),
        Expr::Bin(op, x, y) => Expr::bin(*op, hoist(b, x, hint), hoist(b, y, hint)),
        Expr::Call(f, args) => Expr::Call(*f, args.iter().map(|a| hoist(b, a, hint)).collect()),
        Expr::If(c, x, y) => Expr::If(
            Box::new(hoist(b, c, hint)),
            Box::new(hoist(b, x, hint)),
            Box::new(hoist(b, y, hint)),
        ),
    }
}

/// The factors of a product/quotient chain, each with whether it divides.
pub(super) fn factors<'e>(e: &'e IrExpr, divides: bool, out: &mut Vec<(bool, &'e IrExpr)>) {
    match e {
        Expr::Bin(BinOp::Mul, x, y) => {
            factors(x, divides, out);
            factors(y, divides, out);
        }
        Expr::Bin(BinOp::Div, x, y) => {
            factors(x, divides, out);
            factors(y, !divides, out);
        }
        _ => out.push((divides, e)),
    }
}

/// In a product like `s * A * pi / len * U`, the fixed factors (parameters, numbers)
/// gathered into one constant: `c * s`. `None` when there is nothing to gather.
pub(super) fn hoist_product(b: &mut Builder, e: &IrExpr, hint: &str) -> Option<IrExpr> {
    if !matches!(e, Expr::Bin(BinOp::Mul | BinOp::Div, ..)) {
        return None;
    }
    let mut all = Vec::new();
    factors(e, false, &mut all);
    let fixed = |x: &IrExpr| !linear_reads_vars(x);
    let (fixed_part, rest): (Vec<_>, Vec<_>) = all.into_iter().partition(|(_, x)| fixed(x));
    let with_params = fixed_part.iter().filter(|(_, x)| parameter_only(x)).count();
    if fixed_part.len() < 2 || with_params == 0 || rest.is_empty() {
        return None;
    }
    let chain = |items: Vec<(bool, IrExpr)>| -> IrExpr {
        let mut acc: Option<IrExpr> = None;
        for (divides, x) in items {
            acc = Some(match (acc, divides) {
                (None, false) => x,
                (None, true) => bin(BinOp::Div, Expr::Num(1.0), x),
                (Some(a), false) => bin(BinOp::Mul, a, x),
                (Some(a), true) => bin(BinOp::Div, a, x),
            });
        }
        acc.unwrap_or(Expr::Num(1.0))
    };
    let constant = chain(
        fixed_part
            .into_iter()
            .map(|(d, x)| (d, x.clone()))
            .collect(),
    );
    let constant = hoist(b, &constant, hint);
    let rest: Vec<(bool, IrExpr)> = rest
        .into_iter()
        .map(|(d, x)| (d, hoist(b, x, hint)))
        .collect();
    let mut items = vec![(false, constant)];
    items.extend(rest);
    Some(chain(items))
}

/// Number of nodes of an expression tree.
pub(super) fn expr_size(e: &IrExpr) -> usize {
    let mut n = 0;
    e.for_each_leaf(&mut |_| n += 1);
    // Leaves dominate; inner nodes are at most as many as leaves plus unary chains.
    2 * n + 1
}

/// Longest name (after `c_`) taken from an expression's words.
const MAX_WORDS_LEN: usize = 40;

/// A constant's name: the expression in words if it reads as one without
/// parentheses, else the variable it was hoisted from with the parameters it reads,
/// else `None` (the variable's name alone, made unique by a counter).
fn constant_name(b: &Builder, e: &IrExpr, hint: &str) -> Option<String> {
    // The parameters' paths, to take out their common owner (`front.tyre.`).
    let mut paths: Vec<Vec<&str>> = Vec::new();
    e.for_each_leaf(&mut |l| {
        if let Leaf::Param(p) = l {
            paths.push(b.g.params[*p].name.split('.').collect());
        }
    });
    let mut owner: Vec<&str> = paths.first().cloned().unwrap_or_default();
    owner.pop();
    for p in &paths {
        let common = owner.iter().zip(p).take_while(|(a, b)| a == b).count();
        // Every parameter keeps at least its own last segment.
        owner.truncate(common.min(p.len() - 1));
    }
    let short = |name: &str| {
        name.split('.')
            .skip(owner.len())
            .collect::<Vec<_>>()
            .join("_")
    };
    let fits = |words: Vec<String>| {
        let name = sanitize(&words.join("_"));
        (name.len() <= MAX_WORDS_LEN).then_some(name)
    };
    let words = Words { b, short: &short };
    if let Some(w) = words.sum(e) {
        let mut all: Vec<String> = owner.iter().map(|s| s.to_string()).collect();
        all.extend(w);
        if let Some(name) = fits(all) {
            return Some(name);
        }
    }
    let mut read: Vec<String> = Vec::new();
    for p in &paths {
        let name = p.join(".");
        if !read.contains(&name) {
            read.push(name);
        }
    }
    let mut all = vec![hint.to_string()];
    all.extend(read.iter().map(|n| short(n)));
    (!read.is_empty()).then(|| fits(all)).flatten()
}

/// An expression read as words: `a * b / c` is `a_b_per_c` (numerator, then
/// everything after `per` divides), sums are `plus`/`minus` of terms that do not
/// divide, `-x` is `neg_x`, `x ^ 2` is `x_pow_2`; numbers are small integers, `pi` and
/// `half`. Anything that would need parentheses to read right is `None`.
struct Words<'a> {
    b: &'a Builder<'a>,
    short: &'a dyn Fn(&str) -> String,
}

impl Words<'_> {
    fn sum(&self, e: &IrExpr) -> Option<Vec<String>> {
        let mut terms = Vec::new();
        let mut rest = e;
        while let Expr::Bin(op @ (BinOp::Add | BinOp::Sub), x, y) = rest {
            terms.push((*op, y.as_ref()));
            rest = x;
        }
        if terms.is_empty() {
            return self.product(e, true);
        }
        let mut out = self.product(rest, false)?;
        for (op, term) in terms.into_iter().rev() {
            out.push(if op == BinOp::Add { "plus" } else { "minus" }.into());
            out.extend(self.product(term, false)?);
        }
        Some(out)
    }

    fn product(&self, e: &IrExpr, may_divide: bool) -> Option<Vec<String>> {
        if let Expr::Neg(a) = e {
            let mut out = vec!["neg".to_string()];
            out.extend(self.product(a, may_divide)?);
            return Some(out);
        }
        let mut all = Vec::new();
        factors(e, false, &mut all);
        let (mut over, mut under) = (Vec::new(), Vec::new());
        let mut negative = false;
        for (divides, f) in &all {
            let f = match f {
                Expr::Neg(a) => {
                    negative = !negative;
                    a
                }
                f => *f,
            };
            let words = self.atom(f)?;
            if *divides {
                under.push(words);
            } else {
                over.push(words);
            }
        }
        if !under.is_empty() && !may_divide {
            return None;
        }
        // `1 / R4 * R2` reads `R2_per_R4`.
        if over.len() > 1 {
            over.retain(|w| w != &["1"]);
        }
        let mut out: Vec<String> = Vec::new();
        if negative {
            out.push("neg".into());
        }
        out.extend(over.concat());
        if !under.is_empty() {
            if out.is_empty() {
                out.push("1".into());
            }
            out.push("per".into());
            out.extend(under.concat());
        }
        Some(out)
    }

    fn atom(&self, e: &IrExpr) -> Option<Vec<String>> {
        let word = match e {
            Expr::Num(v) if (v - std::f64::consts::PI).abs() <= 4.0 * f64::EPSILON => "pi".into(),
            Expr::Num(v) if *v == 0.5 => "half".into(),
            Expr::Num(v) if v.fract() == 0.0 && *v >= 0.0 && *v < 1e6 => format!("{}", *v as i64),
            Expr::Leaf(Leaf::Param(p)) => (self.short)(&self.b.g.params[*p].name),
            Expr::Leaf(Leaf::Const(c)) => {
                let name = &self.b.constants[c.0].name;
                name.strip_prefix("c_").unwrap_or(name).to_string()
            }
            Expr::Bin(BinOp::Pow, x, y) => {
                let mut out = self.atom(x)?;
                out.push("pow".into());
                out.extend(self.atom(y)?);
                return Some(out);
            }
            Expr::Call(f, args) => {
                let mut out = vec![f.name().to_string()];
                for a in args {
                    out.extend(self.atom(a)?);
                }
                return Some(out);
            }
            _ => return None,
        };
        Some(vec![word])
    }
}

#[cfg(test)]
mod tests {
    use crate::driver::{front_end_text, Until};
    use crate::ident::sanitize;
    use std::path::Path;

    fn constant_names(text: &str) -> Vec<(String, String)> {
        let fe = front_end_text(Path::new("m.bg"), text.to_string(), &[], Until::System);
        let rendered = fe.rendered();
        let system = fe.system.unwrap_or_else(|| panic!("{rendered}"));
        system
            .constants
            .iter()
            .map(|c| (c.name.clone(), format!("{:?}", c.expr)))
            .collect()
    }

    /// Names read as the expression, stay identifiers, and never repeat a parameter's
    /// name (`c_A_omega` is taken by a parameter here).
    #[test]
    fn constants_are_named_after_their_expression_and_unique() {
        let names = constant_names(
            "model m {\n    param A = 2;\n    param omega = 3;\n    param c_A_omega = 1;\n    \
             param len = 4;\n    Se s = A * omega * sin(2 * pi / len * t);\n    1 j;\n    \
             R r = c_A_omega;\n    s -> j;\n    j -> r;\n}\n",
        );
        let only: Vec<&str> = names.iter().map(|(n, _)| n.as_str()).collect();
        assert!(only.contains(&"c_A_omega_2"), "{names:?}");
        assert!(only.contains(&"c_2_pi_per_len"), "{names:?}");
        for n in &only {
            assert_eq!(sanitize(n), *n, "not an identifier: {n}");
        }
        let mut distinct = only.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), only.len(), "{names:?}");
    }
}
