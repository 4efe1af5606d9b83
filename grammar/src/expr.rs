//! Expressions shared by every stage.
//!
//! One tree type, generic over what its leaves refer to: names resolved by elaboration
//! ([`crate::elaborate::Quantity`]) or the variables of the equation IR
//! ([`crate::equations::Leaf`]). The operators and functions are the same throughout,
//! so printing, folding and evaluation are written once: the meaning of every operator
//! and function in [`semantics`], the one printer (`.bg` syntax) in [`print`].

pub mod print;
pub mod semantics;

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Expr<L> {
    Num(f64),
    Leaf(L),
    Neg(Box<Expr<L>>),
    Not(Box<Expr<L>>),
    Bin(BinOp, Box<Expr<L>>, Box<Expr<L>>),
    Call(Func, Vec<Expr<L>>),
    /// `if(cond, then, else)`: `cond != 0` selects `then`.
    If(Box<Expr<L>>, Box<Expr<L>>, Box<Expr<L>>),
    /// Linear interpolation in a table (index into the graph's or system's tables).
    Table(usize, Box<Expr<L>>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

/// Binding strength of a prefix `-` or `!`: above `*`, below `^` (`-x^2` is
/// `-(x^2)`), as in `grammar/bg.pest`.
pub const UNARY_PRECEDENCE: u8 = 6;

impl BinOp {
    /// Binding strength, as in `grammar/bg.pest`: `||` < `&&` < comparisons (all six
    /// on one level, left-associative) < `+ -` < `* /` < unary < `^`. Every printer
    /// uses this one table, so what it prints parses back to the same tree.
    pub fn precedence(self) -> u8 {
        match self {
            BinOp::Or => 1,
            BinOp::And => 2,
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne => 3,
            BinOp::Add | BinOp::Sub => 4,
            BinOp::Mul | BinOp::Div => 5,
            BinOp::Pow => 7,
        }
    }

    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::And => "&&",
            BinOp::Or => "||",
        }
    }
}

/// Built-in functions. `BeamRoot` and `BeamShape` are the free-free beam's modal
/// functions (see `bgc_runtime::beam`): `beam_root(n)` is `b_n L`, the n-th root of
/// `cosh x cos x = 1`; `beam_shape(n, s, L)` is `Y_n(s)` normalised to `Y_n(0) = 2`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Ln,
    Log10,
    Sqrt,
    Abs,
    Sign,
    Min,
    Max,
    Sat,
    Pow,
    Floor,
    Ceil,
    BeamRoot,
    BeamShape,
}

impl Func {
    pub const ALL: [Func; 24] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Asin,
        Func::Acos,
        Func::Atan,
        Func::Atan2,
        Func::Sinh,
        Func::Cosh,
        Func::Tanh,
        Func::Exp,
        Func::Ln,
        Func::Log10,
        Func::Sqrt,
        Func::Abs,
        Func::Sign,
        Func::Min,
        Func::Max,
        Func::Sat,
        Func::Pow,
        Func::Floor,
        Func::Ceil,
        Func::BeamRoot,
        Func::BeamShape,
    ];

    /// The name in `.bg` source.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Asin => "asin",
            Func::Acos => "acos",
            Func::Atan => "atan",
            Func::Atan2 => "atan2",
            Func::Sinh => "sinh",
            Func::Cosh => "cosh",
            Func::Tanh => "tanh",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Log10 => "log10",
            Func::Sqrt => "sqrt",
            Func::Abs => "abs",
            Func::Sign => "sign",
            Func::Min => "min",
            Func::Max => "max",
            Func::Sat => "sat",
            Func::Pow => "pow",
            Func::Floor => "floor",
            Func::Ceil => "ceil",
            Func::BeamRoot => "beam_root",
            Func::BeamShape => "beam_shape",
        }
    }

    pub fn from_name(name: &str) -> Option<Func> {
        Func::ALL.iter().copied().find(|f| f.name() == name)
    }

    /// Number of arguments.
    pub fn arity(self) -> usize {
        match self {
            Func::Atan2 | Func::Min | Func::Max | Func::Pow => 2,
            Func::BeamShape => 3,
            _ => 1,
        }
    }
}

impl<L> Expr<L> {
    pub fn num(v: f64) -> Self {
        Expr::Num(v)
    }
    pub fn leaf(l: L) -> Self {
        Expr::Leaf(l)
    }
    pub fn bin(op: BinOp, a: Expr<L>, b: Expr<L>) -> Self {
        Expr::Bin(op, Box::new(a), Box::new(b))
    }

    /// Visits every leaf.
    pub fn for_each_leaf(&self, f: &mut impl FnMut(&L)) {
        match self {
            Expr::Num(_) => {}
            Expr::Leaf(l) => f(l),
            Expr::Neg(a) | Expr::Not(a) | Expr::Table(_, a) => a.for_each_leaf(f),
            Expr::Bin(_, a, b) => {
                a.for_each_leaf(f);
                b.for_each_leaf(f);
            }
            Expr::Call(_, args) => args.iter().for_each(|a| a.for_each_leaf(f)),
            Expr::If(c, a, b) => {
                c.for_each_leaf(f);
                a.for_each_leaf(f);
                b.for_each_leaf(f);
            }
        }
    }

    /// Rebuilds the tree with every leaf replaced by an expression.
    pub fn map_leaves<M>(&self, f: &mut impl FnMut(&L) -> Expr<M>) -> Expr<M> {
        match self {
            Expr::Num(v) => Expr::Num(*v),
            Expr::Leaf(l) => f(l),
            Expr::Neg(a) => Expr::Neg(Box::new(a.map_leaves(f))),
            Expr::Not(a) => Expr::Not(Box::new(a.map_leaves(f))),
            Expr::Table(t, a) => Expr::Table(*t, Box::new(a.map_leaves(f))),
            Expr::Bin(op, a, b) => {
                Expr::Bin(*op, Box::new(a.map_leaves(f)), Box::new(b.map_leaves(f)))
            }
            Expr::Call(func, args) => {
                Expr::Call(*func, args.iter().map(|a| a.map_leaves(f)).collect())
            }
            Expr::If(c, a, b) => Expr::If(
                Box::new(c.map_leaves(f)),
                Box::new(a.map_leaves(f)),
                Box::new(b.map_leaves(f)),
            ),
        }
    }
}
