//! The one expression printer: `.bg` syntax with the fewest parentheses that keep the
//! tree, by the one precedence table ([`BinOp::precedence`], [`UNARY_PRECEDENCE`]).
//! The graph dump, the equation listing and the reduced model written as `.bg` all
//! print through it, naming leaves and tables their own way; what it prints parses
//! back to the same tree (checked below).

use super::{BinOp, Expr, UNARY_PRECEDENCE};

/// How the leaves and tables of an expression are written.
pub struct Names<'a, L> {
    pub leaf: &'a dyn Fn(&L) -> String,
    pub table: &'a dyn Fn(usize) -> String,
}

/// A number as `.bg` source writes it: the shortest text that reads back as the same
/// `f64`, in exponent form when very small or very large (`1e-6`, `2.5e15`).
pub fn number(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// `e` in `.bg` syntax.
pub fn print<L>(e: &Expr<L>, names: &Names<L>) -> String {
    print_operand(e, names, 0)
}

/// `e` as the operand of an operator binding with strength `ctx`: parenthesised when
/// it binds less tightly (0: no context, never parenthesised).
pub fn print_operand<L>(e: &Expr<L>, names: &Names<L>, ctx: u8) -> String {
    let mut s = String::new();
    write(e, names, ctx, &mut s);
    s
}

fn write<L>(e: &Expr<L>, names: &Names<L>, ctx: u8, s: &mut String) {
    // A prefix operator (or a negative number, which reads as one) binds with
    // UNARY_PRECEDENCE: bracketed only under `^` (`(-x) ^ 2`, `x ^ (-y)`).
    let prefixed = |s: &mut String, op: char, operand: &dyn Fn(&mut String)| {
        let paren = UNARY_PRECEDENCE < ctx;
        if paren {
            s.push('(');
        }
        s.push(op);
        operand(s);
        if paren {
            s.push(')');
        }
    };
    match e {
        Expr::Num(v) if *v < 0.0 => prefixed(s, '-', &|s| s.push_str(&number(-v))),
        Expr::Num(v) => s.push_str(&number(*v)),
        Expr::Leaf(l) => s.push_str(&(names.leaf)(l)),
        Expr::Neg(a) => prefixed(s, '-', &|s| write(a, names, UNARY_PRECEDENCE + 1, s)),
        Expr::Not(a) => prefixed(s, '!', &|s| write(a, names, UNARY_PRECEDENCE + 1, s)),
        Expr::Bin(op, a, b) => {
            let p = op.precedence();
            let paren = p < ctx;
            if paren {
                s.push('(');
            }
            // Left-associative except `^`: the operand on the side that does not
            // associate needs brackets at equal strength (`a - (b - c)`, `(a ^ b) ^ c`).
            let (left, right) = if *op == BinOp::Pow {
                (p + 1, p)
            } else {
                (p, p + 1)
            };
            write(a, names, left, s);
            s.push(' ');
            s.push_str(op.symbol());
            s.push(' ');
            write(b, names, right, s);
            if paren {
                s.push(')');
            }
        }
        Expr::Call(f, args) => {
            s.push_str(f.name());
            write_args(args.iter(), names, s);
        }
        Expr::If(c, a, b) => {
            s.push_str("if");
            write_args([&**c, &**a, &**b].into_iter(), names, s);
        }
        Expr::Table(t, a) => {
            s.push_str(&(names.table)(*t));
            write_args(std::iter::once(&**a), names, s);
        }
    }
}

fn write_args<'e, L: 'e>(
    args: impl Iterator<Item = &'e Expr<L>>,
    names: &Names<L>,
    s: &mut String,
) {
    s.push('(');
    for (i, a) in args.enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        write(a, names, 0, s);
    }
    s.push(')');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostic::FileId;
    use crate::expr::Func;
    use crate::parse::ast::{self, ExprKind, Item, Segment};

    fn print_names(e: &Expr<String>) -> String {
        print(
            e,
            &Names {
                leaf: &|l: &String| l.clone(),
                table: &|t| format!("table{t}"),
            },
        )
    }

    /// The parser's tree of `text`, as an `Expr` with names for leaves.
    fn parse_back(text: &str) -> Expr<String> {
        let source = format!("const x = {text};");
        let (file, diags) = crate::parse::parse(FileId(0), &source);
        assert!(diags.is_empty(), "`{text}` does not parse: {diags:?}");
        let file = file.expect("parsed");
        let Some(Item::Const(c)) = file.items.first() else {
            panic!("`{source}` is not one const")
        };
        from_ast(&c.value)
    }

    fn from_ast(e: &ast::Expr) -> Expr<String> {
        match &e.kind {
            ExprKind::Num(v) => Expr::Num(*v),
            ExprKind::Path(p) => Expr::Leaf(
                p.segments
                    .iter()
                    .map(|s| match s {
                        Segment::Name(n) => n.ident.name.clone(),
                        Segment::Port(k, _) => k.to_string(),
                    })
                    .collect::<Vec<_>>()
                    .join("."),
            ),
            ExprKind::Neg(a) => Expr::Neg(Box::new(from_ast(a))),
            ExprKind::Not(a) => Expr::Not(Box::new(from_ast(a))),
            ExprKind::Bin(op, a, b) => Expr::bin(*op, from_ast(a), from_ast(b)),
            ExprKind::Call(f, args) => {
                let args: Vec<Expr<String>> = args.iter().map(from_ast).collect();
                if f.name == "if" {
                    let [c, a, b]: [Expr<String>; 3] = args.try_into().expect("three arguments");
                    Expr::If(Box::new(c), Box::new(a), Box::new(b))
                } else {
                    Expr::Call(Func::from_name(&f.name).expect("a built-in"), args)
                }
            }
        }
    }

    fn leaf(n: &str) -> Expr<String> {
        Expr::Leaf(n.to_string())
    }
    fn bin(op: BinOp, a: Expr<String>, b: Expr<String>) -> Expr<String> {
        Expr::bin(op, a, b)
    }
    fn neg(a: Expr<String>) -> Expr<String> {
        Expr::Neg(Box::new(a))
    }
    fn not(a: Expr<String>) -> Expr<String> {
        Expr::Not(Box::new(a))
    }

    /// Prints `e`, checks the text, parses it back and checks it is the same tree.
    fn round_trip(e: Expr<String>, expected: &str) {
        let text = print_names(&e);
        assert_eq!(text, expected);
        assert_eq!(parse_back(&text), e, "`{text}` parses to another tree");
    }

    #[test]
    fn comparisons_share_one_level_left_associative() {
        let (a, b, c) = (leaf("a"), leaf("b"), leaf("c"));
        round_trip(
            bin(BinOp::Eq, a.clone(), bin(BinOp::Lt, b.clone(), c.clone())),
            "a == (b < c)",
        );
        round_trip(
            bin(BinOp::Lt, bin(BinOp::Eq, a.clone(), b.clone()), c.clone()),
            "a == b < c",
        );
        round_trip(
            bin(BinOp::Ne, bin(BinOp::Ge, a.clone(), b.clone()), c.clone()),
            "a >= b != c",
        );
        round_trip(
            bin(BinOp::Le, a.clone(), bin(BinOp::Gt, b.clone(), c.clone())),
            "a <= (b > c)",
        );
    }

    #[test]
    fn arithmetic_associates_left_power_right() {
        let (a, b, c) = (leaf("a"), leaf("b"), leaf("c"));
        round_trip(
            bin(BinOp::Sub, a.clone(), bin(BinOp::Sub, b.clone(), c.clone())),
            "a - (b - c)",
        );
        round_trip(
            bin(BinOp::Sub, bin(BinOp::Sub, a.clone(), b.clone()), c.clone()),
            "a - b - c",
        );
        round_trip(
            bin(BinOp::Div, a.clone(), bin(BinOp::Mul, b.clone(), c.clone())),
            "a / (b * c)",
        );
        round_trip(
            bin(BinOp::Mul, bin(BinOp::Add, a.clone(), b.clone()), c.clone()),
            "(a + b) * c",
        );
        round_trip(
            bin(BinOp::Add, a.clone(), bin(BinOp::Mul, b.clone(), c.clone())),
            "a + b * c",
        );
        round_trip(
            bin(BinOp::Pow, a.clone(), bin(BinOp::Pow, b.clone(), c.clone())),
            "a ^ b ^ c",
        );
        round_trip(
            bin(BinOp::Pow, bin(BinOp::Pow, a.clone(), b.clone()), c.clone()),
            "(a ^ b) ^ c",
        );
    }

    #[test]
    fn logic_and_prefix_operators() {
        let (a, b, c) = (leaf("a"), leaf("b"), leaf("c"));
        round_trip(
            bin(BinOp::Or, a.clone(), bin(BinOp::And, b.clone(), c.clone())),
            "a || b && c",
        );
        round_trip(
            bin(BinOp::And, bin(BinOp::Or, a.clone(), b.clone()), c.clone()),
            "(a || b) && c",
        );
        round_trip(
            bin(
                BinOp::And,
                not(bin(BinOp::Gt, a.clone(), b.clone())),
                c.clone(),
            ),
            "!(a > b) && c",
        );
        // `-x ^ 2` is `-(x ^ 2)`; the other reading needs brackets.
        round_trip(neg(bin(BinOp::Pow, a.clone(), Expr::Num(2.0))), "-a ^ 2");
        round_trip(bin(BinOp::Pow, neg(a.clone()), b.clone()), "(-a) ^ b");
        round_trip(bin(BinOp::Pow, a.clone(), neg(b.clone())), "a ^ (-b)");
        round_trip(bin(BinOp::Mul, a.clone(), neg(b.clone())), "a * -b");
        round_trip(neg(bin(BinOp::Mul, a.clone(), b.clone())), "-(a * b)");
        round_trip(neg(neg(a.clone())), "-(-a)");
        round_trip(not(not(a.clone())), "!(!a)");
        round_trip(
            bin(
                BinOp::Sub,
                a.clone(),
                neg(bin(BinOp::Sub, b.clone(), c.clone())),
            ),
            "a - -(b - c)",
        );
    }

    #[test]
    fn calls_and_conditionals() {
        let (a, b) = (leaf("a"), leaf("b"));
        round_trip(
            Expr::If(
                Box::new(bin(BinOp::Lt, a.clone(), b.clone())),
                Box::new(Expr::Call(Func::Min, vec![a.clone(), b.clone()])),
                Box::new(bin(BinOp::Add, Expr::Num(1.0), Expr::Num(0.5))),
            ),
            "if(a < b, min(a, b), 1 + 0.5)",
        );
        round_trip(
            bin(
                BinOp::Mul,
                Expr::Call(Func::Sin, vec![bin(BinOp::Add, a.clone(), b.clone())]),
                Expr::Num(2.5e-7),
            ),
            "sin(a + b) * 2.5e-7",
        );
    }

    #[test]
    fn negative_numbers_read_back_as_their_value() {
        // The parser writes `-3` as a negation of 3; the value is what must survive.
        let e: Expr<String> = bin(BinOp::Pow, Expr::Num(-3.0), Expr::Num(-1e-9));
        let text = print_names(&e);
        assert_eq!(text, "(-3) ^ (-1e-9)");
        assert_eq!(
            parse_back(&text),
            bin(BinOp::Pow, neg(Expr::Num(3.0)), neg(Expr::Num(1e-9)))
        );
        for v in [0.1, 1.0 / 3.0, 6.02214076e23, 1e-300, 123456.789] {
            assert_eq!(parse_back(&number(v)), Expr::Num(v), "{v}");
        }
    }
}
