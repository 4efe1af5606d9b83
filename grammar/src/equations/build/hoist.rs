//! Equation building, hoisting: parameter-only sub-expressions become run-time constants.
//!
//! A constant is named after the expression it stands for, in words, so that a reader
//! of `bgc equations` or of generated code can place it: `front.tyre.c4 / front.tyre.P`
//! is `c_front_tyre_c4_per_P` (the parameters' common owner first, then their own
//! names), `2 * pi / len` is `c_2_pi_per_len`. An expression too long to read as a
//! name (or holding a number that is no small integer, `pi` or `0.5`, or an operator
//! other than `+ - * / ^` and calls) is named after the variable it was hoisted from
//! (`c_gravity_x`). Names are made unique against every constant, variable and
//! parameter (`intern_constant`).

use super::*;

/// Replaces every maximal parameter-only sub-expression (not a bare leaf) by a constant.
pub(super) fn hoist(b: &mut Builder, e: &IrExpr, hint: &str) -> IrExpr {
    if parameter_only(e) {
        return if matches!(e, Expr::Leaf(_)) {
            e.clone()
        } else {
            let name = constant_name(b, e).unwrap_or_else(|| {
                ["e_", "f_", "d_"]
                    .iter()
                    .find_map(|p| hint.strip_prefix(p))
                    .unwrap_or(hint)
                    .to_string()
            });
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

/// The expression in words (see the module documentation), `None` when it does not
/// read as a short name.
fn constant_name(b: &Builder, e: &IrExpr) -> Option<String> {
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
    let mut out: Vec<String> = owner.iter().map(|s| s.to_string()).collect();
    words(b, e, owner.len(), &mut out)?;
    let name = sanitize(&out.join("_"));
    (name.len() <= MAX_WORDS_LEN).then_some(name)
}

fn words(b: &Builder, e: &IrExpr, owner: usize, out: &mut Vec<String>) -> Option<()> {
    match e {
        Expr::Num(v) if (v - std::f64::consts::PI).abs() <= 4.0 * f64::EPSILON => {
            out.push("pi".into())
        }
        Expr::Num(v) if *v == 0.5 => out.push("half".into()),
        Expr::Num(v) if v.fract() == 0.0 && v.abs() < 1e6 => {
            if *v < 0.0 {
                out.push("neg".into());
            }
            out.push(format!("{}", v.abs() as i64));
        }
        Expr::Num(_) => return None,
        Expr::Leaf(Leaf::Param(p)) => {
            let name = &b.g.params[*p].name;
            let segments: Vec<&str> = name.split('.').collect();
            out.push(segments[owner..].join("_"));
        }
        Expr::Leaf(Leaf::Const(c)) => {
            let name = &b.constants[c.0].name;
            out.push(name.strip_prefix("c_").unwrap_or(name).to_string());
        }
        Expr::Leaf(_) => return None,
        Expr::Neg(a) => {
            out.push("neg".into());
            words(b, a, owner, out)?;
        }
        Expr::Bin(op, x, y) => {
            let word = match op {
                BinOp::Mul => None,
                BinOp::Div => Some("per"),
                BinOp::Add => Some("plus"),
                BinOp::Sub => Some("minus"),
                BinOp::Pow => Some("pow"),
                _ => return None,
            };
            words(b, x, owner, out)?;
            out.extend(word.map(String::from));
            words(b, y, owner, out)?;
        }
        Expr::Call(f, args) => {
            out.push(f.name().into());
            for a in args {
                words(b, a, owner, out)?;
            }
        }
        Expr::Not(_) | Expr::If(..) | Expr::Table(..) => return None,
    }
    Some(())
}
