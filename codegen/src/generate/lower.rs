//! Code generation, expression lowering: IR expressions to Rust tokens over `Scalar`, with
//! precedence and `f64`/`T` operand types.

use super::*;

/// Operator precedence of an emitted expression, to parenthesise only where needed.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Prec {
    /// `if` expressions: parenthesised in any operand position.
    If,
    Add,
    Mul,
    Unary,
    Atom,
}

/// Whether an emitted expression is an `f64` or the generic `T`.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Ty {
    F64,
    T,
}

#[derive(Clone)]
pub(super) struct Code {
    pub(super) ts: TokenStream,
    pub(super) prec: Prec,
    pub(super) ty: Ty,
}

impl Code {
    pub(super) fn new(ts: TokenStream, prec: Prec, ty: Ty) -> Self {
        Code { ts, prec, ty }
    }
    /// The tokens, parenthesised unless at least `min` binds.
    pub(super) fn at(&self, min: Prec) -> TokenStream {
        let ts = &self.ts;
        if self.prec >= min {
            ts.clone()
        } else {
            quote!((#ts))
        }
    }
    /// As a `T` (an `f64` converted with `T::from`).
    pub(super) fn as_t(&self) -> Code {
        match self.ty {
            Ty::T => self.clone(),
            Ty::F64 => {
                let ts = &self.ts;
                Code::new(quote!(T::from(#ts)), Prec::Atom, Ty::T)
            }
        }
    }
}

/// How leaves are spelled in one function.
pub(super) struct Scope {
    pub(super) time: Option<Ident>,
    pub(super) params: Vec<Ident>,
    pub(super) consts: Vec<Ident>,
    pub(super) states: Vec<Option<Ident>>,
    pub(super) vars: Vec<Option<Ident>>,
    /// Whether states, time and variables are `T` (in `eval`) or `f64`.
    pub(super) generic: bool,
}

pub(super) fn lit(v: f64) -> Code {
    if v.is_nan() {
        return Code::new(quote!(f64::NAN), Prec::Atom, Ty::F64);
    }
    if v.is_infinite() {
        return if v > 0.0 {
            Code::new(quote!(f64::INFINITY), Prec::Atom, Ty::F64)
        } else {
            Code::new(quote!(f64::NEG_INFINITY), Prec::Atom, Ty::F64)
        };
    }
    // `{:?}` prints the shortest text that reads back to the same f64, with a
    // decimal point or exponent, so the literal is exact and typed as a float.
    let text = format!("{:?}", v.abs());
    let l: Literal = text
        .parse()
        .unwrap_or_else(|_| Literal::f64_unsuffixed(v.abs()));
    if v.is_sign_negative() {
        Code::new(quote!(-#l), Prec::Unary, Ty::F64)
    } else {
        Code::new(quote!(#l), Prec::Atom, Ty::F64)
    }
}

pub(super) fn truth(ty: Ty, cond: TokenStream) -> Code {
    match ty {
        Ty::T => Code::new(quote!(T::truth(#cond)), Prec::Atom, Ty::T),
        Ty::F64 => Code::new(quote!(<f64 as Scalar>::truth(#cond)), Prec::Atom, Ty::F64),
    }
}

/// `x.value()` for a `T`, `x` for an `f64`, ready as a comparison operand.
pub(super) fn value_of(c: &Code) -> TokenStream {
    match c.ty {
        Ty::T => {
            let r = c.at(Prec::Atom);
            quote!(#r.value())
        }
        Ty::F64 => c.at(Prec::Add),
    }
}

pub(super) fn join_ty(a: Ty, b: Ty) -> Ty {
    if a == Ty::T || b == Ty::T {
        Ty::T
    } else {
        Ty::F64
    }
}

impl Scope {
    pub(super) fn leaf(&self, l: &Leaf) -> Code {
        let ty = if self.generic { Ty::T } else { Ty::F64 };
        let missing = || Code::new(quote!(f64::NAN), Prec::Atom, Ty::F64);
        match *l {
            Leaf::Time => match &self.time {
                Some(t) => Code::new(quote!(#t), Prec::Atom, ty),
                None => lit(0.0),
            },
            Leaf::Param(i) => match self.params.get(i.0) {
                Some(p) => Code::new(quote!(#p), Prec::Atom, Ty::F64),
                None => missing(),
            },
            Leaf::Const(i) => match self.consts.get(i.0) {
                Some(c) => Code::new(quote!(#c), Prec::Atom, Ty::F64),
                None => missing(),
            },
            Leaf::State(i) => match self.states.get(i.0).and_then(|s| s.as_ref()) {
                Some(s) => Code::new(quote!(#s), Prec::Atom, ty),
                None => missing(),
            },
            Leaf::Var(v) => match self.vars.get(v.0).and_then(|s| s.as_ref()) {
                Some(s) => Code::new(quote!(#s), Prec::Atom, ty),
                None => missing(),
            },
        }
    }

    pub(super) fn expr(&self, e: &IrExpr, tables: &[(Ident, Ident)]) -> Code {
        match e {
            Expr::Num(v) => lit(*v),
            Expr::Leaf(l) => self.leaf(l),
            Expr::Neg(a) => {
                let a = self.expr(a, tables);
                let ts = a.at(Prec::Unary);
                Code::new(quote!(-#ts), Prec::Unary, a.ty)
            }
            Expr::Not(_)
            | Expr::Bin(
                BinOp::Lt
                | BinOp::Le
                | BinOp::Gt
                | BinOp::Ge
                | BinOp::Eq
                | BinOp::Ne
                | BinOp::And
                | BinOp::Or,
                _,
                _,
            ) => {
                let (p, ty, _) = self.predicate(e, tables);
                truth(ty, p)
            }
            Expr::Bin(op, a, b) => {
                let a = self.expr(a, tables);
                if *op == BinOp::Pow {
                    if let Some(n) = integer_exponent(b) {
                        let r = &a.ts;
                        let n = Literal::i32_unsuffixed(n);
                        return Code::new(quote!(Scalar::powi(#r, #n)), Prec::Atom, a.ty);
                    }
                }
                let b = self.expr(b, tables);
                self.bin(*op, a, b)
            }
            Expr::Call(f, args) => {
                // A literal mode number is structural: it becomes a `usize` argument.
                let literal_mode = match args.first() {
                    Some(Expr::Num(v)) => Some(*v),
                    _ => None,
                };
                let args: Vec<Code> = args.iter().map(|a| self.expr(a, tables)).collect();
                self.call(*f, args, literal_mode)
            }
            Expr::If(c, a, b) => {
                let (cv, _, _) = self.predicate(c, tables);
                let (a, b) = (self.expr(a, tables), self.expr(b, tables));
                let ty = join_ty(a.ty, b.ty);
                let (a, b) = if ty == Ty::T {
                    (a.as_t(), b.as_t())
                } else {
                    (a, b)
                };
                let (a, b) = (&a.ts, &b.ts);
                Code::new(quote!(if #cv { #a } else { #b }), Prec::If, ty)
            }
            Expr::Table(i, a) => {
                let a = self.expr(a, tables);
                let arg = a.ts;
                match tables.get(*i) {
                    Some((xs, ys)) => Code::new(
                        quote!(::bgc_runtime::math::interpolate(&#xs, &#ys, #arg)),
                        Prec::Atom,
                        a.ty,
                    ),
                    None => Code::new(quote!(f64::NAN), Prec::Atom, Ty::F64),
                }
            }
        }
    }

    /// The `bool` form of a condition: comparisons, `&&`, `||` and `!` directly (no
    /// `1`/`0` round trip), anything else as `value != 0`. The same truth values as
    /// the interpreter's 1/0 arithmetic. Also returns whether it reads a `T`, and
    /// whether it is an `||` (which needs parentheses inside an `&&`).
    pub(super) fn predicate(
        &self,
        e: &IrExpr,
        tables: &[(Ident, Ident)],
    ) -> (TokenStream, Ty, bool) {
        match e {
            Expr::Bin(
                op @ (BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne),
                a,
                b,
            ) => {
                let (a, b) = (self.expr(a, tables), self.expr(b, tables));
                let (l, r) = (value_of(&a), value_of(&b));
                let ts = match op {
                    BinOp::Lt => quote!(#l < #r),
                    BinOp::Le => quote!(#l <= #r),
                    BinOp::Gt => quote!(#l > #r),
                    BinOp::Ge => quote!(#l >= #r),
                    BinOp::Eq => quote!(#l == #r),
                    _ => quote!(#l != #r),
                };
                (ts, join_ty(a.ty, b.ty), false)
            }
            Expr::Bin(op @ (BinOp::And | BinOp::Or), a, b) => {
                let (la, ta, oa) = self.predicate(a, tables);
                let (lb, tb, ob) = self.predicate(b, tables);
                let ty = join_ty(ta, tb);
                if *op == BinOp::Or {
                    (quote!(#la || #lb), ty, true)
                } else {
                    let la = if oa { quote!((#la)) } else { la };
                    let lb = if ob { quote!((#lb)) } else { lb };
                    (quote!(#la && #lb), ty, false)
                }
            }
            Expr::Not(a) => {
                let (la, ta, _) = self.predicate(a, tables);
                (quote!(!(#la)), ta, false)
            }
            _ => {
                let c = self.expr(e, tables);
                let v = value_of(&c);
                (quote!(#v != 0.0), c.ty, false)
            }
        }
    }

    pub(super) fn bin(&self, op: BinOp, a: Code, b: Code) -> Code {
        let ty = join_ty(a.ty, b.ty);
        let arith = |sym: TokenStream, prec: Prec, l: &Code, r: &Code| {
            // Left-associative: the left operand may have equal precedence, the right
            // one must bind tighter (float arithmetic is not associative).
            let l = l.at(prec);
            let r = r.at(next(prec));
            Code::new(quote!(#l #sym #r), prec, ty)
        };
        match op {
            BinOp::Add | BinOp::Mul => {
                let (sym, prec) = if op == BinOp::Add {
                    (quote!(+), Prec::Add)
                } else {
                    (quote!(*), Prec::Mul)
                };
                if a.ty == Ty::F64 && b.ty == Ty::T {
                    // `T op f64` exists, `f64 op T` does not; both operations commute
                    // exactly.
                    arith(sym, prec, &b, &a)
                } else {
                    arith(sym, prec, &a, &b)
                }
            }
            BinOp::Sub => {
                if a.ty == Ty::F64 && b.ty == Ty::T {
                    // a - b == -(b - a) exactly in IEEE arithmetic.
                    let inner = arith(quote!(-), Prec::Add, &b, &a);
                    let ts = inner.at(Prec::Unary);
                    Code::new(quote!(-#ts), Prec::Unary, ty)
                } else {
                    arith(quote!(-), Prec::Add, &a, &b)
                }
            }
            BinOp::Div => {
                let a = if ty == Ty::T { a.as_t() } else { a };
                arith(quote!(/), Prec::Mul, &a, &b)
            }
            BinOp::Pow => {
                let (a, b) = if ty == Ty::T {
                    (a.as_t(), b.as_t())
                } else {
                    (a, b)
                };
                let (a, b) = (a.ts, b.ts);
                Code::new(quote!(Scalar::powf(#a, #b)), Prec::Atom, ty)
            }
            // `expr` lowers comparisons and logic through `predicate`; this is the same
            // lowering from generated operands.
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne => {
                let (l, r) = (value_of(&a), value_of(&b));
                let cond = match op {
                    BinOp::Lt => quote!(#l < #r),
                    BinOp::Le => quote!(#l <= #r),
                    BinOp::Gt => quote!(#l > #r),
                    BinOp::Ge => quote!(#l >= #r),
                    BinOp::Eq => quote!(#l == #r),
                    _ => quote!(#l != #r),
                };
                truth(ty, cond)
            }
            BinOp::And | BinOp::Or => {
                let (l, r) = (value_of(&a), value_of(&b));
                let cond = if op == BinOp::And {
                    quote!(#l != 0.0 && #r != 0.0)
                } else {
                    quote!(#l != 0.0 || #r != 0.0)
                };
                truth(ty, cond)
            }
        }
    }

    pub(super) fn call(&self, f: Func, args: Vec<Code>, literal_mode: Option<f64>) -> Code {
        if args.len() != f.arity() {
            return Code::new(quote!(f64::NAN), Prec::Atom, Ty::F64);
        }
        match f {
            Func::BeamRoot => {
                // A literal mode number was folded already; this is a computed one.
                let v = value_of(&args[0]);
                Code::new(
                    quote!(match #v {
                        n if n >= 1.0 && n.fract() == 0.0 && n <= 1e6 =>
                            ::bgc_runtime::beam::free_free_root(n as usize),
                        _ => f64::NAN,
                    }),
                    Prec::If,
                    Ty::F64,
                )
            }
            Func::BeamShape => {
                let ty = join_ty(args[1].ty, args[2].ty);
                let (s, l) = if ty == Ty::T {
                    (args[1].as_t(), args[2].as_t())
                } else {
                    (args[1].clone(), args[2].clone())
                };
                let (s, l) = (s.ts, l.ts);
                match literal_mode.and_then(mode_number) {
                    Some(n) => {
                        let n = Literal::usize_unsuffixed(n);
                        Code::new(
                            quote!(::bgc_runtime::beam::mode_shape(#n, #s, #l)),
                            Prec::Atom,
                            ty,
                        )
                    }
                    None => {
                        let v = value_of(&args[0]);
                        let nan = if ty == Ty::T {
                            quote!(T::from(f64::NAN))
                        } else {
                            quote!(f64::NAN)
                        };
                        Code::new(
                            quote!(match #v {
                                n if n >= 1.0 && n.fract() == 0.0 && n <= 1e6 =>
                                    ::bgc_runtime::beam::mode_shape(n as usize, #s, #l),
                                _ => #nan,
                            }),
                            Prec::If,
                            ty,
                        )
                    }
                }
            }
            _ => {
                let ty = args.iter().fold(Ty::F64, |t, a| join_ty(t, a.ty));
                let args: Vec<TokenStream> = args
                    .iter()
                    .map(|a| {
                        if ty == Ty::T {
                            a.as_t().ts
                        } else {
                            a.ts.clone()
                        }
                    })
                    .collect();
                let name = format_ident!("{}", scalar_method(f));
                Code::new(quote!(Scalar::#name(#(#args),*)), Prec::Atom, ty)
            }
        }
    }
}

pub(super) fn next(p: Prec) -> Prec {
    match p {
        Prec::If => Prec::Add,
        Prec::Add => Prec::Mul,
        Prec::Mul => Prec::Unary,
        Prec::Unary | Prec::Atom => Prec::Atom,
    }
}

/// The `Scalar` method of a function (the interpreter's `apply_func`): the `.bg` name,
/// except `pow`, which is `Scalar::powf`. `beam_root`/`beam_shape` are lowered to
/// `bgc_runtime::beam` calls by `Scope::call` and never looked up here.
pub(super) fn scalar_method(f: Func) -> &'static str {
    match f {
        Func::Pow => "powf",
        other => other.name(),
    }
}
