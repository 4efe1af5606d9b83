//! Symbolic linear extraction: writes an expression as `sum_j a_j u_j + c` over a set
//! of unknowns `u`, with coefficients `a_j` and `c` that do not read any unknown, or
//! says that it is not linear in them. Used to solve algebraic loops.

use super::ir::{IrExpr, Leaf, VarId};
use crate::expr::{BinOp, Expr};

/// `sum_j coef[j] * u_j + rest`; `None` is an exact zero.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearForm {
    pub coef: Vec<Option<IrExpr>>,
    pub rest: Option<IrExpr>,
}

/// True when `e` reads one of the unknowns.
pub fn reads_any(e: &IrExpr, unknowns: &[VarId]) -> bool {
    let mut found = false;
    e.for_each_leaf(&mut |l| {
        if let Leaf::Var(v) = l {
            found |= unknowns.contains(v);
        }
    });
    found
}

/// The positive form of a syntactically negative expression (`-x`, a negative
/// number, or a product/quotient whose leading factor is one of those).
fn negative(e: &IrExpr) -> Option<IrExpr> {
    match e {
        Expr::Neg(x) => Some((**x).clone()),
        Expr::Num(v) if *v < 0.0 => Some(Expr::Num(-v)),
        Expr::Bin(op @ (BinOp::Mul | BinOp::Div), l, r) => {
            negative(l).map(|p| Expr::Bin(*op, Box::new(p), r.clone()))
        }
        // -a - b = -(a + b)
        Expr::Bin(BinOp::Sub, l, r) => negative(l).map(|p| Expr::bin(BinOp::Add, p, (**r).clone())),
        _ => None,
    }
}

/// `a + b`, written as a difference when `b` is negative.
pub fn add(a: Option<IrExpr>, b: Option<IrExpr>) -> Option<IrExpr> {
    match (a, b) {
        (None, x) | (x, None) => x,
        (Some(x), Some(y)) => Some(match (negative(&x), negative(&y)) {
            (_, Some(p)) => Expr::bin(BinOp::Sub, x, p),
            (Some(p), None) => Expr::bin(BinOp::Sub, y, p),
            (None, None) => Expr::bin(BinOp::Add, x, y),
        }),
    }
}

/// `a - b`, without a double negation.
pub fn sub(a: Option<IrExpr>, b: Option<IrExpr>) -> Option<IrExpr> {
    match (a, b) {
        (a, None) => a,
        (None, b) => neg(b),
        (Some(x), Some(y)) => Some(match negative(&y) {
            Some(p) => Expr::bin(BinOp::Add, x, p),
            None => Expr::bin(BinOp::Sub, x, y),
        }),
    }
}

/// `-a`, cancelling a negation that is already there.
pub fn neg(a: Option<IrExpr>) -> Option<IrExpr> {
    a.map(|x| negative(&x).unwrap_or_else(|| Expr::Neg(Box::new(x))))
}

/// `a * k`, keeping a negation outermost so that sums can absorb it.
pub fn mul(a: Option<IrExpr>, k: &IrExpr) -> Option<IrExpr> {
    a.map(|x| match (x, k) {
        (Expr::Num(1.0), _) => k.clone(),
        (x, Expr::Num(1.0)) => x,
        (Expr::Num(-1.0), _) => neg(Some(k.clone())).unwrap(),
        (Expr::Neg(x), _) => Expr::Neg(Box::new(Expr::bin(BinOp::Mul, *x, k.clone()))),
        (x, _) => Expr::bin(BinOp::Mul, x, k.clone()),
    })
}

/// `a / k`, keeping a negation outermost.
pub fn div(a: Option<IrExpr>, k: &IrExpr) -> Option<IrExpr> {
    a.map(|x| match (x, k) {
        (x, Expr::Num(1.0)) => x,
        (Expr::Neg(x), _) => Expr::Neg(Box::new(Expr::bin(BinOp::Div, *x, k.clone()))),
        (x, _) => Expr::bin(BinOp::Div, x, k.clone()),
    })
}

impl LinearForm {
    fn constant(n: usize, e: IrExpr) -> Self {
        LinearForm {
            coef: vec![None; n],
            rest: Some(e),
        }
    }
    fn is_constant(&self) -> bool {
        self.coef.iter().all(Option::is_none)
    }
    /// The expression itself when it reads no unknown.
    fn as_constant(&self) -> Option<IrExpr> {
        if self.is_constant() {
            Some(self.rest.clone().unwrap_or(Expr::Num(0.0)))
        } else {
            None
        }
    }
    fn map(self, mut f: impl FnMut(Option<IrExpr>) -> Option<IrExpr>) -> Self {
        LinearForm {
            coef: self.coef.into_iter().map(&mut f).collect(),
            rest: f(self.rest),
        }
    }
    fn zip(
        self,
        other: LinearForm,
        f: impl Fn(Option<IrExpr>, Option<IrExpr>) -> Option<IrExpr>,
    ) -> Self {
        LinearForm {
            coef: self
                .coef
                .into_iter()
                .zip(other.coef)
                .map(|(a, b)| f(a, b))
                .collect(),
            rest: f(self.rest, other.rest),
        }
    }
}

/// The linear form of `e` in `unknowns`, or `None` when `e` is not linear in them.
pub fn extract(e: &IrExpr, unknowns: &[VarId]) -> Option<LinearForm> {
    let n = unknowns.len();
    if !reads_any(e, unknowns) {
        return Some(LinearForm::constant(n, e.clone()));
    }
    match e {
        Expr::Leaf(Leaf::Var(v)) => {
            let j = unknowns.iter().position(|u| u == v)?;
            let mut coef = vec![None; n];
            coef[j] = Some(Expr::Num(1.0));
            Some(LinearForm { coef, rest: None })
        }
        Expr::Neg(a) => Some(extract(a, unknowns)?.map(neg)),
        Expr::Bin(BinOp::Add, a, b) => Some(extract(a, unknowns)?.zip(extract(b, unknowns)?, add)),
        Expr::Bin(BinOp::Sub, a, b) => Some(extract(a, unknowns)?.zip(extract(b, unknowns)?, sub)),
        Expr::Bin(BinOp::Mul, a, b) => {
            let (la, lb) = (extract(a, unknowns)?, extract(b, unknowns)?);
            if let Some(k) = la.as_constant() {
                Some(lb.map(|x| mul(x, &k)))
            } else {
                let k = lb.as_constant()?;
                Some(la.map(|x| mul(x, &k)))
            }
        }
        Expr::Bin(BinOp::Div, a, b) => {
            if reads_any(b, unknowns) {
                return None;
            }
            Some(extract(a, unknowns)?.map(|x| div(x, b)))
        }
        Expr::If(c, a, b) if !reads_any(c, unknowns) => {
            // Both branches linear: the loop is linear on each side of the switch.
            let (la, lb) = (extract(a, unknowns)?, extract(b, unknowns)?);
            let pick = |x: Option<IrExpr>, y: Option<IrExpr>| -> Option<IrExpr> {
                if x.is_none() && y.is_none() {
                    return None;
                }
                Some(Expr::If(
                    c.clone(),
                    Box::new(x.unwrap_or(Expr::Num(0.0))),
                    Box::new(y.unwrap_or(Expr::Num(0.0))),
                ))
            };
            Some(la.zip(lb, pick))
        }
        _ => None,
    }
}
