//! A readable text form of a [`Graph`]: one line per parameter, element, bond, signal,
//! integrator, output, group and table, expressions printed with hierarchical names.
//! Used by snapshot tests and by anyone who wants to look at an elaborated model.

use super::graph::*;
use crate::expr::{BinOp, Expr, UNARY_PRECEDENCE};
use std::fmt::Write as _;

/// How a quantity is written in the dump.
pub fn quantity_name(g: &Graph, q: &Quantity) -> String {
    let bond = |b: &usize| g.bonds.get(*b).map_or("?", |b| b.name.as_str()).to_string();
    match q {
        Quantity::Time => "t".into(),
        Quantity::Param(usize::MAX) => "\u{1}".into(),
        Quantity::Param(p) => g.params.get(*p).map_or("?".into(), |p| p.name.clone()),
        Quantity::Signal(s) => g.signals.get(*s).map_or("?".into(), |s| s.name.clone()),
        Quantity::Effort(b) => format!("e[{}]", bond(b)),
        Quantity::Flow(b) => format!("f[{}]", bond(b)),
        Quantity::State(e) => match g.elements.get(*e) {
            Some(el) if el.kind == ElementKind::I => format!("{}.p", el.name),
            Some(el) => format!("{}.q", el.name),
            None => "?".into(),
        },
        Quantity::Integral(i) => format!(
            "integral[{}]",
            g.integrators.get(*i).map_or("?", |i| i.name.as_str())
        ),
        Quantity::OwnEffort(0) => "e".into(),
        Quantity::OwnEffort(p) => format!("e{}", p + 1),
        Quantity::OwnFlow(0) => "f".into(),
        Quantity::OwnFlow(p) => format!("f{}", p + 1),
        Quantity::OwnState => "state".into(),
    }
}

fn num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// An expression in `.bg` syntax (with quantities named as in [`quantity_name`]).
pub fn expr_string(g: &Graph, e: &GExpr) -> String {
    let mut s = String::new();
    write_expr(g, e, 0, &mut s);
    s
}

/// The law of an element, its own state written `q` (C) or `p` (I).
fn law_string(g: &Graph, kind: ElementKind, e: &GExpr) -> String {
    let own = if kind == ElementKind::I { "p" } else { "q" };
    let e = e.map_leaves(&mut |q| match q {
        Quantity::OwnState => Expr::Leaf(None),
        other => Expr::Leaf(Some(*other)),
    });
    let mut s = String::new();
    write_expr_own(g, &e, 0, own, &mut s);
    s
}

fn write_expr_own(g: &Graph, e: &Expr<Option<Quantity>>, outer: u8, own: &str, s: &mut String) {
    // Print with a placeholder leaf, then substitute: expressions are small.
    let marker = Quantity::Param(usize::MAX);
    let plain = e.map_leaves(&mut |q| Expr::Leaf(q.unwrap_or(marker)));
    let mut t = String::new();
    write_expr(g, &plain, outer, &mut t);
    s.push_str(&t.replace("\u{1}", own));
}

fn write_expr(g: &Graph, e: &GExpr, outer: u8, s: &mut String) {
    match e {
        Expr::Num(v) => {
            let t = num(*v);
            if *v < 0.0 && outer > 0 {
                let _ = write!(s, "({t})");
            } else {
                s.push_str(&t);
            }
        }
        Expr::Leaf(q) => s.push_str(&quantity_name(g, q)),
        Expr::Neg(a) | Expr::Not(a) => {
            let paren = outer > UNARY_PRECEDENCE;
            if paren {
                s.push('(');
            }
            s.push(if matches!(e, Expr::Neg(_)) { '-' } else { '!' });
            write_expr(g, a, UNARY_PRECEDENCE, s);
            if paren {
                s.push(')');
            }
        }
        Expr::Bin(op, a, b) => {
            let p = op.precedence();
            let paren = p < outer;
            if paren {
                s.push('(');
            }
            // Left-associative except `^`: the right operand of an equal-precedence
            // operator needs brackets (a - (b - c)), the left one does not.
            let (lp, rp) = if *op == BinOp::Pow {
                (p + 1, p)
            } else {
                (p, p + 1)
            };
            write_expr(g, a, lp, s);
            let _ = write!(s, " {} ", op.symbol());
            write_expr(g, b, rp, s);
            if paren {
                s.push(')');
            }
        }
        Expr::Call(f, args) => {
            s.push_str(f.name());
            s.push('(');
            for (i, a) in args.iter().enumerate() {
                if i > 0 {
                    s.push_str(", ");
                }
                write_expr(g, a, 0, s);
            }
            s.push(')');
        }
        Expr::If(c, a, b) => {
            s.push_str("if(");
            write_expr(g, c, 0, s);
            s.push_str(", ");
            write_expr(g, a, 0, s);
            s.push_str(", ");
            write_expr(g, b, 0, s);
            s.push(')');
        }
        Expr::Table(t, a) => {
            s.push_str(g.tables.get(*t).map_or("?", |t| t.name.as_str()));
            s.push('(');
            write_expr(g, a, 0, s);
            s.push(')');
        }
    }
}

/// The whole graph as text.
pub fn dump(g: &Graph) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model {}", g.name);
    if g.initial_equilibrium {
        let _ = writeln!(s, "init equilibrium");
    }
    let _ = writeln!(s, "params ({}):", g.params.len());
    for p in &g.params {
        let unit = p
            .unit
            .as_ref()
            .map(|u| format!(" [{u}]"))
            .unwrap_or_default();
        let _ = writeln!(s, "  {} = {}{}", p.name, expr_string(g, &p.default), unit);
    }
    let _ = writeln!(s, "elements ({}):", g.elements.len());
    for el in &g.elements {
        let law = match &el.law {
            Law::None => String::new(),
            Law::Linear(e) => format!(" = {}", expr_string(g, e)),
            Law::Equation { output, expr } => format!(
                ": {} = {}",
                match output {
                    PortVariable::Effort => "e",
                    PortVariable::Flow => "f",
                },
                law_string(g, el.kind, expr)
            ),
        };
        let bonds: Vec<String> = el.bonds.iter().map(|b| b.to_string()).collect();
        let init = el
            .initial
            .as_ref()
            .map(|i| format!(" init {}", expr_string(g, i)))
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "  {} {}{}  bonds [{}]{}",
            el.kind.keyword(),
            el.name,
            law,
            bonds.join(", "),
            init
        );
    }
    let _ = writeln!(s, "bonds ({}):", g.bonds.len());
    for (i, b) in g.bonds.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {i} {}: {} -> {}",
            b.name, g.elements[b.from].name, g.elements[b.to].name
        );
    }
    if !g.signals.is_empty() {
        let _ = writeln!(s, "signals ({}):", g.signals.len());
        for sig in &g.signals {
            let _ = writeln!(s, "  {} = {}", sig.name, expr_string(g, &sig.expr));
        }
    }
    if !g.integrators.is_empty() {
        let _ = writeln!(s, "integrators ({}):", g.integrators.len());
        for it in &g.integrators {
            let _ = writeln!(
                s,
                "  {} = integral({}, {})",
                it.name,
                expr_string(g, &it.rate),
                expr_string(g, &it.initial)
            );
        }
    }
    if !g.outputs.is_empty() {
        let _ = writeln!(s, "outputs ({}):", g.outputs.len());
        for o in &g.outputs {
            let _ = writeln!(s, "  {} = {}", o.name, expr_string(g, &o.expr));
        }
    }
    if !g.groups.is_empty() {
        let _ = writeln!(s, "groups ({}):", g.groups.len());
        for gr in &g.groups {
            let names: Vec<&str> = gr
                .elements
                .iter()
                .map(|e| g.elements[*e].name.as_str())
                .collect();
            let _ = writeln!(s, "  {} = [{}]", gr.name, names.join(", "));
        }
    }
    if !g.tables.is_empty() {
        let _ = writeln!(s, "tables ({}):", g.tables.len());
        for t in &g.tables {
            let rows: Vec<String> =
                t.xs.iter()
                    .zip(&t.ys)
                    .map(|(x, y)| format!("({}, {})", num(*x), num(*y)))
                    .collect();
            let _ = writeln!(s, "  {} = [{}]", t.name, rows.join(", "));
        }
    }
    s
}
