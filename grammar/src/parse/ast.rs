//! The syntax tree of one `.bg` file, as written: names are not resolved, loops and
//! submodels are not expanded. Every node keeps the [`Span`] of its source text.

use crate::diagnostic::Span;
use crate::expr::BinOp;
use bgc_runtime::ElementKind;

/// A plain identifier.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A declared name with optional compile-time indices: `mass[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct DeclName {
    pub ident: Ident,
    pub indices: Vec<Expr>,
    pub span: Span,
}

/// One segment of a dotted path: a name with optional indices, or a port number
/// (`lever.1`).
#[derive(Clone, Debug, PartialEq)]
pub enum Segment {
    Name(DeclName),
    Port(u32, Span),
}

impl Segment {
    pub fn span(&self) -> Span {
        match self {
            Segment::Name(n) => n.span,
            Segment::Port(_, s) => *s,
        }
    }
}

/// A dotted path: `front.spring.q`, `frame.mode[2].f`, `lever.1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    pub segments: Vec<Segment>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct File {
    pub items: Vec<Item>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    Import { path: String, span: Span },
    Const(ConstDecl),
    Submodel(Block),
    Model(Block),
}

#[derive(Clone, Debug, PartialEq)]
pub struct ConstDecl {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

/// A `model` or `submodel` definition.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub name: Ident,
    /// Port names (submodels only).
    pub ports: Vec<Ident>,
    pub body: Vec<Stmt>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TableSource {
    /// A CSV file, relative to the file that declares the table.
    File {
        path: String,
        span: Span,
    },
    Inline(Vec<(Expr, Expr)>),
}

#[derive(Clone, Debug, PartialEq)]
pub enum LawSyntax {
    None,
    /// `= expr`
    Linear(Expr),
    /// `: e = expr` or `: f = expr`
    Equation {
        output: Ident,
        expr: Expr,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub name: Ident,
    pub at: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    Param {
        name: DeclName,
        default: Expr,
        unit: Option<String>,
        span: Span,
    },
    Input {
        name: DeclName,
        span: Span,
    },
    Const(ConstDecl),
    Table {
        name: DeclName,
        source: TableSource,
        /// `[x unit, y unit]` as written.
        unit: Option<String>,
        span: Span,
    },
    Signal {
        name: DeclName,
        expr: Expr,
        span: Span,
    },
    Output {
        name: DeclName,
        expr: Expr,
        span: Span,
    },
    Init {
        target: Path,
        expr: Expr,
        span: Span,
    },
    /// `init equilibrium;`: the model starts from static equilibrium.
    InitEquilibrium {
        span: Span,
    },
    /// `units warn;` (or `units strict;`): what a dimensional contradiction is.
    Units {
        warn: bool,
        span: Span,
    },
    Group {
        name: DeclName,
        members: Vec<Path>,
        span: Span,
    },
    For {
        var: Ident,
        from: Expr,
        to: Expr,
        inclusive: bool,
        body: Vec<Stmt>,
        span: Span,
    },
    Beam {
        name: DeclName,
        args: Vec<Arg>,
        points: Vec<Point>,
        span: Span,
    },
    Element {
        kind: ElementKind,
        kind_span: Span,
        name: DeclName,
        law: LawSyntax,
        span: Span,
    },
    Instance {
        submodel: Ident,
        name: DeclName,
        args: Vec<Arg>,
        span: Span,
    },
    /// `a -> b -> c;` (a chain of two bonds), optionally named `name: a -> b;`.
    Bond {
        name: Option<Ident>,
        chain: Vec<Path>,
        span: Span,
    },
}

impl Stmt {
    pub fn span(&self) -> Span {
        match self {
            Stmt::Param { span, .. }
            | Stmt::Input { span, .. }
            | Stmt::Table { span, .. }
            | Stmt::Signal { span, .. }
            | Stmt::Output { span, .. }
            | Stmt::Init { span, .. }
            | Stmt::InitEquilibrium { span }
            | Stmt::Units { span, .. }
            | Stmt::Group { span, .. }
            | Stmt::For { span, .. }
            | Stmt::Beam { span, .. }
            | Stmt::Element { span, .. }
            | Stmt::Instance { span, .. }
            | Stmt::Bond { span, .. } => *span,
            Stmt::Const(c) => c.span,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Num(f64),
    Path(Path),
    Neg(Box<Expr>),
    Not(Box<Expr>),
    Bin(BinOp, Box<Expr>, Box<Expr>),
    Call(Ident, Vec<Expr>),
}
