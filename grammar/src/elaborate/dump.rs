//! A readable text form of a [`Graph`]: one line per parameter, element, bond, signal,
//! integrator, output, group and table, expressions printed with hierarchical names.
//! Used by snapshot tests and by anyone who wants to look at an elaborated model.

use super::graph::*;
use crate::expr::print::{number, print, Names};
use std::fmt::Write as _;

/// How a quantity is written in the dump.
pub fn quantity_name(g: &Graph, q: &Quantity) -> String {
    let bond = |b: &BondId| {
        g.bonds
            .get(b.0)
            .map_or("?", |b| b.name.as_str())
            .to_string()
    };
    match q {
        Quantity::Time => "t".into(),
        Quantity::Param(p) => g.params.get(p.0).map_or("?".into(), |p| p.name.clone()),
        Quantity::Signal(s) => g.signals.get(s.0).map_or("?".into(), |s| s.name.clone()),
        Quantity::Effort(b) => format!("e[{}]", bond(b)),
        Quantity::Flow(b) => format!("f[{}]", bond(b)),
        Quantity::State(e) => match g.elements.get(e.0) {
            Some(el) if el.kind == ElementKind::I => format!("{}.p", el.name),
            Some(el) => format!("{}.q", el.name),
            None => "?".into(),
        },
        Quantity::Integral(i) => format!(
            "integral[{}]",
            g.integrators.get(i.0).map_or("?", |i| i.name.as_str())
        ),
        Quantity::OwnEffort(0) => "e".into(),
        Quantity::OwnEffort(p) => format!("e{}", p + 1),
        Quantity::OwnFlow(0) => "f".into(),
        Quantity::OwnFlow(p) => format!("f{}", p + 1),
        Quantity::OwnState => "state".into(),
    }
}

/// An expression in `.bg` syntax (with quantities named as in [`quantity_name`]).
pub fn expr_string(g: &Graph, e: &GExpr) -> String {
    print(
        e,
        &Names {
            leaf: &|q| quantity_name(g, q),
            table: &|t| table_name(g, t),
        },
    )
}

fn table_name(g: &Graph, t: TableId) -> String {
    g.tables.get(t).map_or("?", |t| t.name.as_str()).to_string()
}

/// The law of an element, its own state written `q` (C) or `p` (I).
pub(crate) fn law_string(g: &Graph, kind: ElementKind, e: &GExpr) -> String {
    let own = if kind == ElementKind::I { "p" } else { "q" };
    print(
        e,
        &Names {
            leaf: &|q| match q {
                Quantity::OwnState => own.to_string(),
                other => quantity_name(g, other),
            },
            table: &|t| table_name(g, t),
        },
    )
}

/// The whole graph as text.
pub fn dump(g: &Graph) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model {}", g.name);
    if g.initial_equilibrium {
        let _ = writeln!(s, "init equilibrium");
    }
    if g.units_warn {
        let _ = writeln!(s, "units warn");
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
                    .map(|(x, y)| format!("({}, {})", number(*x), number(*y)))
                    .collect();
            let unit = t
                .unit
                .as_ref()
                .map(|u| format!(" [{u}]"))
                .unwrap_or_default();
            let _ = writeln!(s, "  {} = [{}]{unit}", t.name, rows.join(", "));
        }
    }
    s
}
