//! Equation building, hoisting: parameter-only sub-expressions become run-time constants.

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
                .unwrap_or(hint)
                .to_string();
            Expr::Leaf(Leaf::Const(b.intern_constant(e.clone(), &hint)))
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
