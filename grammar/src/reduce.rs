//! Reduced models: editing an elaborated [`Graph`] (removing elements and bonds,
//! adding modulated sources) and writing any graph back as `.bg` text.
//!
//! Guarantees:
//! - [`emit`] writes one flat `model` block that elaborates to a graph with the same
//!   elements, bonds, laws, parameters, signals, outputs, groups and tables. The
//!   model is flattened: submodel instances, loops, imports and beams are already
//!   expanded in the graph, so every hierarchical name (`front.tyre`, `mode[2].I`) is
//!   written as an identifier (`front__tyre`, `mode_2__I`); names that are already
//!   identifiers are kept as written. Consts are folded into numbers.
//! - [`apply`] never leaves a dangling reference: a signal or output that reads a
//!   removed element or bond is dropped with a note; an element whose law (or a
//!   parameter default) would need one is an error naming it.

use crate::elaborate::graph::*;
use crate::expr::print::{self, number, print};
use crate::expr::{BinOp, Expr};
use std::cell::RefCell;
use std::collections::{BTreeSet, HashMap, HashSet};
use std::fmt::Write as _;

/// A modulated source that replaces a conditioned bond (Tables 4.1-4.2).
#[derive(Clone, Debug, PartialEq)]
pub struct NewSource {
    /// MSe (true) or MSf.
    pub effort: bool,
    /// The element the source feeds (kept).
    pub attached_to: String,
    /// The model bond that now joins the source to `attached_to`.
    pub bond: String,
    /// The junction whose common variable modulates the source.
    pub junction: String,
    /// The chain from `junction` outwards: its bonds, and the 2-ports between them
    /// (absorbed into the source's value).
    pub chain_bonds: Vec<String>,
    pub absorbed: Vec<String>,
}

/// What to change in a graph.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Edit {
    pub remove_elements: BTreeSet<String>,
    pub remove_bonds: BTreeSet<String>,
    pub new_sources: Vec<NewSource>,
}

/// The edited graph and one line for everything dropped as a consequence.
pub struct Applied {
    pub graph: Graph,
    pub notes: Vec<String>,
}

fn refs(e: &GExpr) -> Vec<Quantity> {
    let mut v = Vec::new();
    e.for_each_leaf(&mut |q| v.push(*q));
    v
}

/// Applies `edit` to `g`; see the module documentation.
pub fn apply(g: &Graph, edit: &Edit) -> Result<Applied, String> {
    let el_id: HashMap<&str, ElementId> = ElementId::all(g.elements.len())
        .zip(&g.elements)
        .map(|(i, e)| (e.name.as_str(), i))
        .collect();
    let bond_id: HashMap<&str, BondId> = BondId::all(g.bonds.len())
        .zip(&g.bonds)
        .map(|(i, b)| (b.name.as_str(), i))
        .collect();
    let find_el = |n: &str| el_id.get(n).copied().ok_or(format!("no element `{n}`"));
    let find_bond = |n: &str| bond_id.get(n).copied().ok_or(format!("no bond `{n}`"));
    let mut el_gone = vec![false; g.elements.len()];
    let mut bond_gone = vec![false; g.bonds.len()];
    for n in &edit.remove_elements {
        el_gone[find_el(n)?] = true;
    }
    for n in &edit.remove_bonds {
        bond_gone[find_bond(n)?] = true;
    }
    // The new sources' values are computed on the old graph, from a kept bond of the
    // modulating junction.
    let mut sources = Vec::new();
    for s in &edit.new_sources {
        let j = find_el(&s.junction)?;
        let attached = find_el(&s.attached_to)?;
        let bond = find_bond(&s.bond)?;
        if el_gone[attached] {
            continue;
        }
        let chain: Vec<BondId> = s
            .chain_bonds
            .iter()
            .map(|b| find_bond(b))
            .collect::<Result<_, _>>()?;
        sources.push((s, j, attached, bond, chain));
    }
    for b in BondId::all(g.bonds.len()) {
        if el_gone[g.bonds[b].from] || el_gone[g.bonds[b].to] {
            bond_gone[b] = true;
        }
    }
    for (_, _, _, bond, _) in &sources {
        bond_gone[*bond] = false;
    }
    let mut values = Vec::new();
    for (s, j, _, _, chain) in &sources {
        let kept = g.elements[*j]
            .bonds
            .iter()
            .copied()
            .find(|&b| !bond_gone[b])
            .ok_or(format!(
                "junction `{}` modulates a new source but keeps no bond",
                s.junction
            ))?;
        let mut carries_effort = g.elements[*j].kind == ElementKind::Zero;
        let mut v: GExpr = Expr::leaf(if carries_effort {
            Quantity::Effort(kept)
        } else {
            Quantity::Flow(kept)
        });
        for (i, tp_name) in s.absorbed.iter().enumerate() {
            let tp = find_el(tp_name)?;
            let el = &g.elements[tp];
            let inb = chain[i];
            let port_in = el.bonds.iter().position(|&b| b == inb).unwrap_or(0);
            let Law::Linear(n) = &el.law else {
                return Err(format!("2-port `{tp_name}` has no linear modulus"));
            };
            let n = n.clone();
            let is_tf = matches!(el.kind, ElementKind::TF | ElementKind::MTF);
            // TF: e2 = n e1, f1 = n f2; GY: e2 = r f1, e1 = r f2.
            let multiply = match (is_tf, carries_effort, port_in) {
                (true, true, 0) => true,
                (true, true, _) => false,
                (true, false, 0) => false,
                (true, false, _) => true,
                (false, true, _) => false,
                (false, false, _) => true,
            };
            v = if multiply {
                Expr::bin(BinOp::Mul, n, v)
            } else {
                Expr::bin(BinOp::Div, v, n)
            };
            if !is_tf {
                carries_effort = !carries_effort;
            }
        }
        if carries_effort != s.effort {
            return Err(format!(
                "the source on bond `{}` would carry the wrong variable",
                s.bond
            ));
        }
        values.push(v);
    }
    // An element keeping no bond goes too (a junction whose bonds were all removed).
    for (e, el) in g.elements.iter().enumerate() {
        if !el_gone[e] && !el.bonds.is_empty() && el.bonds.iter().all(|&b| bond_gone[b]) {
            el_gone[e] = true;
        }
    }
    let mut notes = Vec::new();
    // Signals: dropped when reading something gone (in dependency order).
    let mut sig_gone = vec![false; g.signals.len()];
    let mut int_gone = vec![false; g.integrators.len()];
    let gone = |q: &Quantity, sig_gone: &[bool], int_gone: &[bool]| match q {
        Quantity::Effort(b) | Quantity::Flow(b) => bond_gone[*b],
        Quantity::State(e) => el_gone[*e],
        Quantity::Signal(s) => sig_gone[*s],
        Quantity::Integral(i) => int_gone[*i],
        _ => false,
    };
    for _ in 0..2 {
        for (i, it) in g.integrators.iter().enumerate() {
            if refs(&it.rate).iter().any(|q| gone(q, &sig_gone, &int_gone)) {
                int_gone[i] = true;
            }
        }
        for (i, s) in g.signals.iter().enumerate() {
            if !sig_gone[i] && refs(&s.expr).iter().any(|q| gone(q, &sig_gone, &int_gone)) {
                sig_gone[i] = true;
                notes.push(format!(
                    "signal `{}` dropped: it reads a removed part",
                    s.name
                ));
            }
        }
    }
    // Renumbering.
    let new_index = |gone: &[bool]| {
        let mut map = vec![None; gone.len()];
        let mut n = 0;
        for (i, &x) in gone.iter().enumerate() {
            if !x {
                map[i] = Some(n);
                n += 1;
            }
        }
        map
    };
    let el_map = new_index(&el_gone);
    let bond_map = new_index(&bond_gone);
    let sig_map = new_index(&sig_gone);
    let int_map = new_index(&int_gone);
    let n_kept_elements = el_gone.iter().filter(|x| !**x).count();
    let remap = |e: &GExpr, what: &str| -> Result<GExpr, String> {
        let mut bad = None;
        let out = e.map_leaves(&mut |q| {
            let m = match q {
                Quantity::Effort(b) => bond_map[b.0].map(|b| Quantity::Effort(BondId(b))),
                Quantity::Flow(b) => bond_map[b.0].map(|b| Quantity::Flow(BondId(b))),
                Quantity::State(x) => el_map[x.0].map(|x| Quantity::State(ElementId(x))),
                Quantity::Signal(s) => sig_map[s.0].map(|s| Quantity::Signal(SignalId(s))),
                Quantity::Integral(i) => int_map[i.0].map(|i| Quantity::Integral(IntegratorId(i))),
                other => Some(*other),
            };
            match m {
                Some(q) => Expr::leaf(q),
                None => {
                    bad = Some(what.to_string());
                    Expr::num(0.0)
                }
            }
        });
        match bad {
            Some(w) => Err(format!("{w} reads a removed part; it cannot be reduced")),
            None => Ok(out),
        }
    };
    let mut out = Graph {
        name: g.name.clone(),
        params: g.params.clone(),
        elements: Vec::new(),
        bonds: Vec::new(),
        signals: Vec::new(),
        integrators: Vec::new(),
        outputs: Vec::new(),
        groups: Vec::new(),
        tables: g.tables.clone(),
        initial_equilibrium: g.initial_equilibrium,
        units_warn: g.units_warn,
    };
    for (e, el) in g.elements.iter().enumerate() {
        if el_gone[e] {
            continue;
        }
        let what = format!("element `{}`", el.name);
        let law = match &el.law {
            Law::None => Law::None,
            Law::Linear(x) => Law::Linear(remap(x, &what)?),
            Law::Equation { output, expr } => Law::Equation {
                output: *output,
                expr: remap(expr, &what)?,
            },
        };
        out.elements.push(Element {
            name: el.name.clone(),
            kind: el.kind,
            law,
            bonds: Vec::new(),
            initial: el.initial.clone(),
            span: el.span,
            description: el.description.clone(),
        });
    }
    let used: HashSet<&str> = g.elements.iter().map(|e| e.name.as_str()).collect();
    let mut source_of_bond = HashMap::new();
    for ((s, _, attached, bond, _), value) in sources.iter().zip(values) {
        let base = format!(
            "{}_{}",
            if s.effort { "mse" } else { "msf" },
            escape(&g.bonds[*bond].name)
        );
        let mut name = base.clone();
        let mut k = 2;
        while used.contains(name.as_str()) {
            name = format!("{base}_{k}");
            k += 1;
        }
        let what = format!("the source replacing bond `{}`", g.bonds[*bond].name);
        source_of_bond.insert(*bond, (ElementId(out.elements.len()), *attached));
        out.elements.push(Element {
            name,
            kind: if s.effort {
                ElementKind::MSe
            } else {
                ElementKind::MSf
            },
            law: Law::Linear(remap(&value, &what)?),
            bonds: Vec::new(),
            initial: None,
            span: g.bonds[*bond].span,
            description: None,
        });
    }
    for (b, bond) in BondId::all(g.bonds.len()).zip(&g.bonds) {
        if bond_gone[b] {
            continue;
        }
        let end = |e: ElementId| -> Option<ElementId> {
            match source_of_bond.get(&b) {
                Some(&(src, attached)) if e != attached => Some(src),
                _ => el_map[e.0].map(ElementId),
            }
        };
        let (Some(from), Some(to)) = (end(bond.from), end(bond.to)) else {
            return Err(format!("bond `{}` would lose an end", bond.name));
        };
        let nb = out.bonds.len();
        out.bonds.push(Bond {
            name: bond.name.clone(),
            from,
            to,
            span: bond.span,
        });
        let _ = nb;
    }
    // Element bond lists in the old port order.
    for (e, el) in g.elements.iter().enumerate() {
        if let Some(ne) = el_map[e] {
            out.elements[ne].bonds = el
                .bonds
                .iter()
                .filter_map(|&b| bond_map[b.0].map(BondId))
                .collect();
        }
    }
    for (&b, &(src, _)) in &source_of_bond {
        if let Some(nb) = bond_map[b.0] {
            out.elements[src].bonds = vec![BondId(nb)];
        }
    }
    for (i, it) in g.integrators.iter().enumerate() {
        if !int_gone[i] {
            out.integrators.push(Integrator {
                name: it.name.clone(),
                rate: remap(&it.rate, "an integral")?,
                initial: it.initial.clone(),
                span: it.span,
            });
        }
    }
    for (i, s) in g.signals.iter().enumerate() {
        if !sig_gone[i] {
            out.signals.push(Signal {
                name: s.name.clone(),
                expr: remap(&s.expr, "a signal")?,
                span: s.span,
            });
        }
    }
    for o in &g.outputs {
        match remap(&o.expr, "") {
            Ok(expr) => out.outputs.push(Output {
                name: o.name.clone(),
                expr,
                span: o.span,
                description: o.description.clone(),
            }),
            Err(_) => notes.push(format!(
                "output `{}` dropped: it reads a removed part",
                o.name
            )),
        }
    }
    for gr in &g.groups {
        let elements: Vec<ElementId> = gr
            .elements
            .iter()
            .filter_map(|&e| el_map[e.0].map(ElementId))
            .collect();
        if elements.is_empty() && !gr.elements.is_empty() {
            notes.push(format!(
                "group `{}` dropped: all its elements were removed",
                gr.name
            ));
            continue;
        }
        out.groups.push(Group {
            name: gr.name.clone(),
            elements,
            span: gr.span,
        });
    }
    debug_assert!(out.elements.len() >= n_kept_elements);
    Ok(Applied { graph: out, notes })
}

const RESERVED: [&str; 17] = [
    "import", "const", "submodel", "model", "param", "input", "table", "signal", "output", "init",
    "group", "for", "in", "beam", "point", "at", "t",
];

fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(x) if x.is_ascii_alphabetic() || x == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
        && !RESERVED.contains(&s)
        && !ElementKind::ALL.iter().any(|k| k.keyword() == s)
}

/// ` [unit]` as written after a parameter or table, or nothing without a unit.
fn unit_suffix(unit: &Option<String>) -> String {
    unit.as_ref().map(|u| format!(" [{u}]")).unwrap_or_default()
}

/// A hierarchical name as an identifier: `.` -> `__`, `[` -> `_`, `]` dropped, any
/// other character -> `_`. Identifiers are returned unchanged.
pub fn escape(name: &str) -> String {
    if is_identifier(name) {
        return name.to_string();
    }
    let mut s = String::new();
    for c in name.chars() {
        match c {
            '.' => s.push_str("__"),
            ']' => {}
            c if c.is_ascii_alphanumeric() || c == '_' => s.push(c),
            _ => s.push('_'),
        }
    }
    if !s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') || !is_identifier(&s) {
        s.insert(0, 'n');
        s.insert(1, '_');
    }
    s
}

struct Names {
    params: Vec<String>,
    elements: Vec<String>,
    signals: Vec<String>,
    tables: Vec<String>,
    bonds: Vec<String>,
    /// Bonds an expression had to name.
    needed: RefCell<BTreeSet<BondId>>,
}

impl Names {
    fn new(g: &Graph) -> Names {
        let mut taken = HashSet::new();
        let mut unique = |n: &str| {
            let base = escape(n);
            let mut s = base.clone();
            let mut k = 2;
            while !taken.insert(s.clone()) {
                s = format!("{base}_{k}");
                k += 1;
            }
            s
        };
        let params = g.params.iter().map(|p| unique(&p.name)).collect();
        let elements = g.elements.iter().map(|e| unique(&e.name)).collect();
        let signals = g.signals.iter().map(|s| unique(&s.name)).collect();
        let tables = g.tables.iter().map(|t| unique(&t.name)).collect();
        let bonds = g.bonds.iter().map(|b| unique(&b.name)).collect();
        Names {
            params,
            elements,
            signals,
            tables,
            bonds,
            needed: RefCell::new(BTreeSet::new()),
        }
    }
}

fn quantity(g: &Graph, n: &Names, own: Option<&Element>, q: &Quantity) -> String {
    let bond_var = |b: BondId, effort: bool| -> String {
        let v = if effort { "e" } else { "f" };
        let bond = &g.bonds[b];
        for end in [bond.from, bond.to] {
            let el = &g.elements[end];
            let name = &n.elements[end];
            match el.kind {
                ElementKind::Zero if effort => return format!("{name}.e"),
                ElementKind::One if !effort => return format!("{name}.f"),
                ElementKind::Zero | ElementKind::One => {}
                ElementKind::TF | ElementKind::MTF | ElementKind::GY | ElementKind::MGY => {
                    let port = el.bonds.iter().position(|&x| x == b).unwrap_or(0) + 1;
                    return format!("{name}.{v}{port}");
                }
                _ => return format!("{name}.{v}"),
            }
        }
        n.needed.borrow_mut().insert(b);
        format!("{}.{v}", n.bonds[b])
    };
    match q {
        Quantity::Time => "t".into(),
        Quantity::Param(p) => n.params[*p].clone(),
        Quantity::Signal(s) => n.signals[*s].clone(),
        Quantity::Effort(b) => bond_var(*b, true),
        Quantity::Flow(b) => bond_var(*b, false),
        Quantity::State(e) => {
            let s = if g.elements[*e].kind == ElementKind::I {
                "p"
            } else {
                "q"
            };
            format!("{}.{s}", n.elements[*e])
        }
        Quantity::Integral(i) => {
            let it = &g.integrators[*i];
            format!(
                "integral({}, {})",
                expr(g, n, own, &it.rate),
                expr(g, n, own, &it.initial)
            )
        }
        Quantity::OwnEffort(0) => "e".into(),
        Quantity::OwnEffort(p) => format!("e{}", p + 1),
        Quantity::OwnFlow(0) => "f".into(),
        Quantity::OwnFlow(p) => format!("f{}", p + 1),
        Quantity::OwnState => match own {
            Some(el) if el.kind == ElementKind::I => "p".into(),
            _ => "q".into(),
        },
    }
}

fn expr(g: &Graph, n: &Names, own: Option<&Element>, e: &GExpr) -> String {
    print(
        e,
        &print::Names {
            leaf: &|q| quantity(g, n, own, q),
            table: &|t| n.tables[t].clone(),
        },
    )
}

/// `g` as one flat `.bg` model, `header` lines written first as `//` comments.
pub fn emit(g: &Graph, header: &[String]) -> String {
    let n = Names::new(g);
    let mut s = String::new();
    for h in header {
        for line in h.lines() {
            let _ = writeln!(s, "// {line}").map(|_| ());
        }
    }
    let mut body = String::new();
    if g.initial_equilibrium {
        body.push_str("    init equilibrium;\n");
    }
    if g.units_warn {
        body.push_str("    units warn;\n");
    }
    for (i, p) in g.params.iter().enumerate() {
        let _ = writeln!(
            body,
            "    param {} = {}{};",
            n.params[i],
            expr(g, &n, None, &p.default),
            unit_suffix(&p.unit)
        );
    }
    for (i, t) in g.tables.iter().enumerate() {
        let pts: Vec<String> =
            t.xs.iter()
                .zip(&t.ys)
                .map(|(x, y)| format!("({}, {})", number(*x), number(*y)))
                .collect();
        let unit = unit_suffix(&t.unit);
        let _ = writeln!(
            body,
            "    table {} = [{}]{unit};",
            n.tables[i],
            pts.join(", ")
        );
    }
    for (i, el) in g.elements.iter().enumerate() {
        let law = match &el.law {
            Law::None => String::new(),
            Law::Linear(x) => format!(" = {}", expr(g, &n, Some(el), x)),
            Law::Equation { output, expr: x } => format!(
                ": {} = {}",
                match output {
                    PortVariable::Effort => "e",
                    PortVariable::Flow => "f",
                },
                expr(g, &n, Some(el), x)
            ),
        };
        let _ = writeln!(body, "    {} {}{};", el.kind.keyword(), n.elements[i], law);
    }
    for (i, el) in g.elements.iter().enumerate() {
        if let Some(init) = &el.initial {
            let st = if el.kind == ElementKind::I { "p" } else { "q" };
            let _ = writeln!(
                body,
                "    init {}.{st} = {};",
                n.elements[i],
                expr(g, &n, None, init)
            );
        }
    }
    for (i, sig) in g.signals.iter().enumerate() {
        let _ = writeln!(
            body,
            "    signal {} = {};",
            n.signals[i],
            expr(g, &n, None, &sig.expr)
        );
    }
    for o in &g.outputs {
        let _ = writeln!(
            body,
            "    output {} = {};",
            escape(&o.name),
            expr(g, &n, None, &o.expr)
        );
    }
    for gr in &g.groups {
        let members: Vec<&str> = gr
            .elements
            .iter()
            .map(|&e| n.elements[e].as_str())
            .collect();
        let _ = writeln!(
            body,
            "    group {} = [{}];",
            escape(&gr.name),
            members.join(", ")
        );
    }
    let needed = n.needed.borrow().clone();
    let end = |b: BondId, e: ElementId| -> String {
        let el = &g.elements[e];
        match el.kind {
            ElementKind::TF | ElementKind::MTF | ElementKind::GY | ElementKind::MGY => {
                let port = el.bonds.iter().position(|&x| x == b).unwrap_or(0) + 1;
                format!("{}.{port}", n.elements[e])
            }
            _ => n.elements[e].clone(),
        }
    };
    for (i, b) in BondId::all(g.bonds.len()).zip(&g.bonds) {
        let label = if needed.contains(&i) || is_identifier(&b.name) {
            format!("{}: ", n.bonds[i])
        } else {
            String::new()
        };
        let _ = writeln!(body, "    {label}{} -> {};", end(i, b.from), end(i, b.to));
    }
    let _ = writeln!(s, "model {} {{", escape(&g.name));
    s.push_str(&body);
    s.push_str("}\n");
    s
}
