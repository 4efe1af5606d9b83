//! From a graph and its causality to a [`System`]: one defining expression per
//! variable (element laws, junction sums, 2-port relations, signals, outputs), then
//! ordered (with algebraic loops solved) and parameter-only sub-expressions hoisted.

use super::ir::*;
use super::linear;
use crate::causality::{self, Causality, StorageCausality};
use crate::diagnostic::{Diagnostic, FileId, Span};
use crate::elaborate::{ElementId, ElementKind, GExpr, Graph, Law, PortVariable, Quantity};
use crate::expr::{BinOp, Expr};
use bgc_runtime::{
    BondInfo, ElementInfo, GroupInfo, ModelInfo, ParameterInfo, SignalSource, StateInfo, StateKind,
};
use std::collections::{BTreeSet, HashMap, HashSet};

struct Def {
    expr: IrExpr,
    origin: Origin,
}

struct Builder<'g> {
    g: &'g Graph,
    c: &'g Causality,
    vars: Vec<VarDef>,
    names: HashSet<String>,
    defs: Vec<Option<Def>>,
    bond_vars: Vec<BondVars>,
    /// Element -> index of its state.
    state_of: Vec<Option<usize>>,
    /// Number of storage states (integrators come after them).
    n_storage: usize,
    signal_vars: Vec<VarId>,
    constants: Vec<ConstDef>,
    diags: Vec<Diagnostic>,
}

/// A Rust-identifier-like form of a name (`front.tyre` -> `front_tyre`).
fn sanitize(name: &str) -> String {
    let mut s = String::new();
    let name = name.replace("->", "_to_");
    for ch in name.chars() {
        if ch.is_ascii_alphanumeric() {
            s.push(ch);
        } else if !s.ends_with('_') {
            // Separators (`.`, `[`, `]`, `_`) collapse into one underscore.
            s.push('_');
        }
    }
    let s = s.trim_end_matches('_').to_string();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        format!("_{s}")
    } else {
        s
    }
}

/// True when an expression reads only parameters and constants (no time, state or
/// variable) and at least one of them.
fn parameter_only(e: &IrExpr) -> bool {
    let mut fixed = true;
    let mut any = false;
    e.for_each_leaf(&mut |l| match l {
        Leaf::Param(_) | Leaf::Const(_) => any = true,
        _ => fixed = false,
    });
    fixed && any
}

/// A span to attach a whole-model message to (the first declaration there is).
fn any_span(g: &Graph) -> Span {
    g.elements
        .first()
        .map(|e| e.span)
        .or(g.params.first().map(|p| p.span))
        .or(g.signals.first().map(|s| s.span))
        .or(g.outputs.first().map(|o| o.span))
        .unwrap_or(Span::new(FileId(0), 0, 0))
}

fn origin_of(g: &Graph, el: ElementId) -> Origin {
    let e = &g.elements[el];
    let what = match e.kind {
        ElementKind::Zero => format!("0-junction {}", e.name),
        ElementKind::One => format!("1-junction {}", e.name),
        k => format!("{} {}", k.keyword(), e.name),
    };
    Origin {
        what,
        span: Some(e.span),
    }
}

fn var(v: VarId) -> IrExpr {
    Expr::Leaf(Leaf::Var(v))
}

fn bin(op: BinOp, a: IrExpr, b: IrExpr) -> IrExpr {
    Expr::bin(op, a, b)
}

/// `k * x`, without the product when the modulus is exactly 1.
fn times(k: IrExpr, x: IrExpr) -> IrExpr {
    match k {
        Expr::Num(1.0) => x,
        k => bin(BinOp::Mul, k, x),
    }
}

/// `x / k`, without the quotient when the modulus is exactly 1.
fn over(x: IrExpr, k: IrExpr) -> IrExpr {
    match k {
        Expr::Num(1.0) => x,
        k => bin(BinOp::Div, x, k),
    }
}

fn negate(e: IrExpr) -> IrExpr {
    linear::neg(Some(e)).unwrap()
}

/// `sum_i sign_i * x_i`, written with the positive terms first.
fn signed_sum(terms: Vec<(bool, IrExpr)>) -> IrExpr {
    let (pos, neg): (Vec<_>, Vec<_>) = terms.into_iter().partition(|(p, _)| *p);
    let mut acc: Option<IrExpr> = None;
    for (_, x) in pos {
        acc = Some(match acc {
            None => x,
            Some(a) => bin(BinOp::Add, a, x),
        });
    }
    for (_, x) in neg {
        acc = Some(match acc {
            None => negate(x),
            Some(a) => bin(BinOp::Sub, a, x),
        });
    }
    acc.unwrap_or(Expr::Num(0.0))
}

impl<'g> Builder<'g> {
    fn new_var(&mut self, base: &str, kind: VarKind) -> VarId {
        let clean = sanitize(base);
        let mut name = clean.clone();
        let mut k = 2;
        while !self.names.insert(sanitize(&name)) {
            name = format!("{clean}_{k}");
            k += 1;
        }
        // Signals and temporaries keep the modeller's spelling after the prefix (the
        // listing shows it); code generation sanitises; uniqueness was checked above.
        let name = match kind {
            VarKind::Signal | VarKind::Temp if name == clean => base.to_string(),
            _ => name,
        };
        self.vars.push(VarDef { name, kind });
        self.defs.push(None);
        self.vars.len() - 1
    }

    fn define(&mut self, v: VarId, expr: IrExpr, origin: Origin) {
        if self.defs[v].is_some() {
            self.diags.push(Diagnostic::error(
                format!(
                    "internal error: `{}` computed twice (second time by {})",
                    self.vars[v].name, origin.what
                ),
                origin.span.unwrap_or_else(|| any_span(self.g)),
                "here",
            ));
            return;
        }
        self.defs[v] = Some(Def { expr, origin });
    }

    fn intern_constant(&mut self, expr: IrExpr, name: &str) -> usize {
        if let Some(i) = self.constants.iter().position(|c| c.expr == expr) {
            return i;
        }
        let clean = format!("c_{}", sanitize(name));
        let mut name = clean.clone();
        let mut k = 2;
        while self.constants.iter().any(|c| c.name == name) {
            name = format!("{clean}_{k}");
            k += 1;
        }
        self.constants.push(ConstDef { name, expr });
        self.constants.len() - 1
    }

    /// Whether port `k` of `el` has the element's standard orientation: into a passive
    /// 1-port and into port 1 of a 2-port, out of a source and out of port 2.
    fn standard(&self, el: ElementId, k: usize) -> bool {
        let e = &self.g.elements[el];
        let bond = &self.g.bonds[e.bonds[k]];
        let outward = e.kind.is_source() || (e.kind.is_two_port() && k == 1);
        if outward {
            bond.from == el
        } else {
            bond.to == el
        }
    }

    fn port_effort(&self, el: ElementId, k: usize) -> IrExpr {
        let v = var(self.bond_vars[self.g.elements[el].bonds[k]].effort);
        if self.standard(el, k) {
            v
        } else {
            negate(v)
        }
    }

    fn port_flow(&self, el: ElementId, k: usize) -> IrExpr {
        var(self.bond_vars[self.g.elements[el].bonds[k]].flow)
    }

    fn set_port_effort(&mut self, el: ElementId, k: usize, expr: IrExpr) {
        let expr = if self.standard(el, k) {
            expr
        } else {
            negate(expr)
        };
        let v = self.bond_vars[self.g.elements[el].bonds[k]].effort;
        self.define(v, expr, origin_of(self.g, el));
    }

    fn set_port_flow(&mut self, el: ElementId, k: usize, expr: IrExpr) {
        let v = self.bond_vars[self.g.elements[el].bonds[k]].flow;
        self.define(v, expr, origin_of(self.g, el));
    }

    /// Maps a graph expression; `ctx` is the element whose own port variables and state
    /// `OwnEffort`, `OwnFlow` and `OwnState` denote.
    fn map(&mut self, e: &GExpr, ctx: Option<ElementId>) -> IrExpr {
        let mut bad = Vec::new();
        let out = e.map_leaves(&mut |q: &Quantity| -> IrExpr {
            match *q {
                Quantity::Time => Expr::Leaf(Leaf::Time),
                Quantity::Param(i) => Expr::Leaf(Leaf::Param(i)),
                Quantity::Signal(s) => var(self.signal_vars[s]),
                Quantity::Effort(b) => var(self.bond_vars[b].effort),
                Quantity::Flow(b) => var(self.bond_vars[b].flow),
                Quantity::State(el) => match self.state_of.get(el).copied().flatten() {
                    Some(s) => Expr::Leaf(Leaf::State(s)),
                    None => {
                        bad.push(format!("the state of `{}`", self.g.elements[el].name));
                        Expr::Num(f64::NAN)
                    }
                },
                Quantity::Integral(i) => Expr::Leaf(Leaf::State(self.n_storage + i)),
                Quantity::OwnEffort(k) | Quantity::OwnFlow(k) => match ctx {
                    Some(el) if (k as usize) < self.g.elements[el].bonds.len() => {
                        if matches!(q, Quantity::OwnEffort(_)) {
                            self.port_effort(el, k as usize)
                        } else {
                            self.port_flow(el, k as usize)
                        }
                    }
                    _ => {
                        bad.push("an element's own port variable outside its law".into());
                        Expr::Num(f64::NAN)
                    }
                },
                Quantity::OwnState => match ctx.and_then(|el| self.state_of[el]) {
                    Some(s) => Expr::Leaf(Leaf::State(s)),
                    None => {
                        bad.push("a state outside a storage element's law".into());
                        Expr::Num(f64::NAN)
                    }
                },
            }
        });
        for what in bad {
            let span = ctx.map_or_else(|| any_span(self.g), |el| self.g.elements[el].span);
            self.diags.push(Diagnostic::error(
                format!("cannot read {what} here"),
                span,
                "in this expression",
            ));
        }
        out
    }

    /// The characteristic value of a linear law, with a parameter-only value hoisted
    /// into a named constant (`c_spring_C`).
    fn law_value(&mut self, el: ElementId, role: &str) -> Option<IrExpr> {
        let e = &self.g.elements[el];
        let Law::Linear(v) = &e.law else { return None };
        let v = self.map(v, Some(el));
        Some(self.hoisted(v, &format!("{}_{role}", e.name)))
    }

    fn hoisted(&mut self, v: IrExpr, name: &str) -> IrExpr {
        if parameter_only(&v) && !matches!(v, Expr::Leaf(_)) {
            Expr::Leaf(Leaf::Const(self.intern_constant(v, name)))
        } else {
            v
        }
    }

    /// The law's output expression: the linear value or the nonlinear expression.
    fn source_value(&mut self, el: ElementId) -> IrExpr {
        match &self.g.elements[el].law {
            Law::Linear(_) => self.law_value(el, "value").unwrap(),
            Law::Equation { expr, .. } => self.map(expr, Some(el)),
            Law::None => Expr::Num(0.0),
        }
    }

    /// The modulus of a 2-port: a constant, a leaf, or (modulated) a temporary computed
    /// once and read by both port relations.
    fn modulus(&mut self, el: ElementId, letter: &str) -> IrExpr {
        let name = self.g.elements[el].name.clone();
        let Some(m) = self.law_value(el, letter) else {
            return Expr::Num(1.0);
        };
        if matches!(m, Expr::Leaf(_) | Expr::Num(_)) {
            return m;
        }
        let t = self.new_var(&format!("tmp_{name}.{letter}"), VarKind::Temp);
        self.define(t, m, origin_of(self.g, el));
        var(t)
    }

    fn element(&mut self, el: ElementId, states: &mut [StateDef]) {
        let g = self.g;
        let e = &g.elements[el];
        let c = self.c;
        let ports = if e.kind.is_two_port() { 2 } else { 1 };
        if !e.kind.is_junction() && e.bonds.len() != ports {
            self.diags.push(Diagnostic::error(
                format!(
                    "{} has {} bond(s); it needs {ports}",
                    causality::describe(g, el),
                    e.bonds.len()
                ),
                e.span,
                "connect it",
            ));
            return;
        }
        if !e.kind.is_junction() && e.law == Law::None {
            self.diags.push(Diagnostic::error(
                format!("{} has no law", causality::describe(g, el)),
                e.span,
                "give it a value or an equation",
            ));
            return;
        }
        match e.kind {
            ElementKind::Se | ElementKind::MSe => {
                let v = self.source_value(el);
                self.set_port_effort(el, 0, v);
            }
            ElementKind::Sf | ElementKind::MSf => {
                let v = self.source_value(el);
                self.set_port_flow(el, 0, v);
            }
            ElementKind::I | ElementKind::C => {
                let s = self.state_of[el].expect("storage has a state");
                let state = Expr::Leaf(Leaf::State(s));
                let is_i = e.kind == ElementKind::I;
                if c.storage[el] == Some(StorageCausality::Derivative) {
                    // Rejected by causality before this stage runs; resolving it (the
                    // state becomes an algebraic function of the others and its
                    // derivative is differentiated) would be added here.
                    return;
                }
                let (value, energy) = match &e.law {
                    Law::Linear(_) => {
                        let k = self.law_value(el, if is_i { "I" } else { "C" }).unwrap();
                        let energy = (!linear_reads_vars(&k)).then(|| {
                            // 0.5 * x^2 / k: no parameter-only product to hoist.
                            bin(
                                BinOp::Div,
                                bin(
                                    BinOp::Mul,
                                    Expr::Num(0.5),
                                    bin(BinOp::Pow, state.clone(), Expr::Num(2.0)),
                                ),
                                k.clone(),
                            )
                        });
                        (bin(BinOp::Div, state.clone(), k), energy)
                    }
                    Law::Equation { expr, .. } => (self.map(expr, Some(el)), None),
                    Law::None => (Expr::Num(0.0), None),
                };
                states[s].energy = energy;
                let d = states[s].derivative;
                if is_i {
                    self.set_port_flow(el, 0, value);
                    let rate = self.port_effort(el, 0);
                    self.define(d, rate, origin_of(g, el));
                } else {
                    self.set_port_effort(el, 0, value);
                    let rate = self.port_flow(el, 0);
                    self.define(d, rate, origin_of(g, el));
                }
            }
            ElementKind::R => {
                let b = e.bonds[0];
                let sets_effort = c.sets_effort(g, el, b);
                match &e.law {
                    Law::Equation { output, expr } => {
                        let v = self.map(expr, Some(el));
                        if *output == PortVariable::Effort {
                            self.set_port_effort(el, 0, v);
                        } else {
                            self.set_port_flow(el, 0, v);
                        }
                    }
                    _ => {
                        let r = self.law_value(el, "R").unwrap_or(Expr::Num(0.0));
                        if sets_effort {
                            let f = self.port_flow(el, 0);
                            self.set_port_effort(el, 0, bin(BinOp::Mul, r, f));
                        } else {
                            let ef = self.port_effort(el, 0);
                            self.set_port_flow(el, 0, bin(BinOp::Div, ef, r));
                        }
                    }
                }
            }
            ElementKind::TF | ElementKind::MTF => {
                let n = self.modulus(el, "n");
                if !c.sets_effort(g, el, e.bonds[0]) {
                    // Effort in at port 1: e2 = n e1, f1 = n f2.
                    let e1 = self.port_effort(el, 0);
                    let f2 = self.port_flow(el, 1);
                    self.set_port_effort(el, 1, times(n.clone(), e1));
                    self.set_port_flow(el, 0, times(n, f2));
                } else {
                    // Effort in at port 2: e1 = e2 / n, f2 = f1 / n.
                    let e2 = self.port_effort(el, 1);
                    let f1 = self.port_flow(el, 0);
                    self.set_port_effort(el, 0, over(e2, n.clone()));
                    self.set_port_flow(el, 1, over(f1, n));
                }
            }
            ElementKind::GY | ElementKind::MGY => {
                let r = self.modulus(el, "r");
                if c.sets_effort(g, el, e.bonds[0]) {
                    // Flow in at both ports: e2 = r f1, e1 = r f2.
                    let f1 = self.port_flow(el, 0);
                    let f2 = self.port_flow(el, 1);
                    self.set_port_effort(el, 1, times(r.clone(), f1));
                    self.set_port_effort(el, 0, times(r, f2));
                } else {
                    // Effort in at both ports: f1 = e2 / r, f2 = e1 / r.
                    let e1 = self.port_effort(el, 0);
                    let e2 = self.port_effort(el, 1);
                    self.set_port_flow(el, 0, over(e2, r.clone()));
                    self.set_port_flow(el, 1, over(e1, r));
                }
            }
            ElementKind::Zero | ElementKind::One => {
                let zero = e.kind == ElementKind::Zero;
                // The singular bond: the one bringing the effort (0) or the flow (1).
                let Some(&k) = e.bonds.iter().find(|&&b| c.sets_effort(g, el, b) != zero) else {
                    return;
                };
                let inward = |b: usize| g.bonds[b].to == el;
                let common = if zero {
                    var(self.bond_vars[k].effort)
                } else {
                    var(self.bond_vars[k].flow)
                };
                // Sum over bonds of sign * x = 0 (sign +1 into the junction), solved
                // for the singular bond's x.
                let terms: Vec<(bool, IrExpr)> = e
                    .bonds
                    .iter()
                    .filter(|&&b| b != k)
                    .map(|&b| {
                        let x = if zero {
                            self.bond_vars[b].flow
                        } else {
                            self.bond_vars[b].effort
                        };
                        (inward(b) != inward(k), var(x))
                    })
                    .collect();
                let sum = signed_sum(terms);
                let origin = origin_of(g, el);
                for &b in &e.bonds {
                    if b == k {
                        continue;
                    }
                    let v = if zero {
                        self.bond_vars[b].effort
                    } else {
                        self.bond_vars[b].flow
                    };
                    self.define(v, common.clone(), origin.clone());
                }
                let v = if zero {
                    self.bond_vars[k].flow
                } else {
                    self.bond_vars[k].effort
                };
                self.define(v, sum, origin);
            }
        }
    }
}

fn linear_reads_vars(e: &IrExpr) -> bool {
    let mut r = false;
    e.for_each_leaf(&mut |l| r |= matches!(l, Leaf::Var(_) | Leaf::State(_) | Leaf::Time));
    r
}

/// Evaluates an expression of parameters (and tables) only; anything else is NaN.
pub fn eval_fixed(e: &IrExpr, params: &[f64], consts: &[f64], tables: &[TableData]) -> f64 {
    let leaf = |l: &Leaf| match *l {
        Leaf::Param(i) => params.get(i).copied().unwrap_or(f64::NAN),
        Leaf::Const(i) => consts.get(i).copied().unwrap_or(f64::NAN),
        _ => f64::NAN,
    };
    let table = |i: usize, x: f64| match tables.get(i) {
        Some(t) if !t.xs.is_empty() => bgc_runtime::math::interpolate(&t.xs, &t.ys, x),
        _ => f64::NAN,
    };
    crate::expr::semantics::evaluate(e, &leaf, &table)
}

/// The states and bonds element `el`'s law reads, through signals transitively; its
/// own bonds and state (what any law reads) are not modulation.
fn modulating_sources(b: &Builder, el: ElementId) -> Vec<SignalSource> {
    let g = b.g;
    let law = &g.elements[el].law;
    let mut out: Vec<SignalSource> = Vec::new();
    let mut seen_signals = HashSet::new();
    let mut stack: Vec<&GExpr> = match law {
        Law::Linear(e) => vec![e],
        Law::Equation { expr, .. } => vec![expr],
        Law::None => vec![],
    };
    while let Some(e) = stack.pop() {
        e.for_each_leaf(&mut |q| {
            let s = match *q {
                Quantity::Signal(s) => {
                    if seen_signals.insert(s) {
                        stack.push(&g.signals[s].expr);
                    }
                    None
                }
                Quantity::Effort(bd) | Quantity::Flow(bd) => Some(SignalSource::Bond(bd)),
                Quantity::State(el) => b.state_of[el].map(SignalSource::State),
                Quantity::Integral(i) => Some(SignalSource::State(b.n_storage + i)),
                _ => None,
            };
            let own = match s {
                Some(SignalSource::Bond(bd)) => g.elements[el].bonds.contains(&bd),
                Some(SignalSource::State(st)) => b.state_of[el] == Some(st),
                None => true,
            };
            if let (Some(s), false) = (s, own) {
                if !out.contains(&s) {
                    out.push(s);
                }
            }
        });
    }
    // Through integrators too: an integrator's state is what is read, not its rate.
    out.sort_by_key(|s| match *s {
        SignalSource::State(i) => (0, i),
        SignalSource::Bond(i) => (1, i),
    });
    out
}

/// Tarjan's strongly connected components over `nodes`, following `deps` (edges to
/// what a node reads) restricted to `nodes`. Components come out dependencies first.
fn components(nodes: &[VarId], deps: &dyn Fn(VarId) -> Vec<VarId>) -> Vec<Vec<VarId>> {
    let set: HashSet<VarId> = nodes.iter().copied().collect();
    let mut index: HashMap<VarId, usize> = HashMap::new();
    let mut low: HashMap<VarId, usize> = HashMap::new();
    let mut on_stack = HashSet::new();
    let mut stack = Vec::new();
    let mut out = Vec::new();
    let mut counter = 0;
    // Iterative DFS: (node, its filtered deps, next dep position).
    for &root in nodes {
        if index.contains_key(&root) {
            continue;
        }
        let mut work: Vec<(VarId, Vec<VarId>, usize)> = Vec::new();
        let start = |v: VarId,
                     index: &mut HashMap<VarId, usize>,
                     low: &mut HashMap<VarId, usize>,
                     counter: &mut usize,
                     stack: &mut Vec<VarId>,
                     on_stack: &mut HashSet<VarId>| {
            index.insert(v, *counter);
            low.insert(v, *counter);
            *counter += 1;
            stack.push(v);
            on_stack.insert(v);
            let d: Vec<VarId> = deps(v).into_iter().filter(|u| set.contains(u)).collect();
            (v, d, 0)
        };
        work.push(start(
            root,
            &mut index,
            &mut low,
            &mut counter,
            &mut stack,
            &mut on_stack,
        ));
        while let Some(top) = work.last_mut() {
            let (v, ref d, ref mut pos) = *top;
            if *pos < d.len() {
                let u = d[*pos];
                *pos += 1;
                if !index.contains_key(&u) {
                    let frame = start(
                        u,
                        &mut index,
                        &mut low,
                        &mut counter,
                        &mut stack,
                        &mut on_stack,
                    );
                    work.push(frame);
                } else if on_stack.contains(&u) {
                    let l = low[&v].min(index[&u]);
                    low.insert(v, l);
                }
            } else {
                work.pop();
                if let Some(parent) = work.last() {
                    let p = parent.0;
                    let l = low[&p].min(low[&v]);
                    low.insert(p, l);
                }
                if low[&v] == index[&v] {
                    let mut comp = Vec::new();
                    loop {
                        let w = stack.pop().unwrap();
                        on_stack.remove(&w);
                        comp.push(w);
                        if w == v {
                            break;
                        }
                    }
                    comp.sort_unstable();
                    out.push(comp);
                }
            }
        }
    }
    out
}

/// Builds the system; the causality must be valid.
pub fn build(g: &Graph, c: &Causality) -> (Option<System>, Vec<Diagnostic>) {
    let mut b = Builder {
        g,
        c,
        vars: Vec::new(),
        names: HashSet::new(),
        defs: Vec::new(),
        bond_vars: Vec::new(),
        state_of: vec![None; g.elements.len()],
        n_storage: 0,
        signal_vars: Vec::new(),
        constants: Vec::new(),
        diags: Vec::new(),
    };

    // Names and states.
    let mut state_infos = Vec::new();
    for (el, e) in g.elements.iter().enumerate() {
        let (suffix, kind) = match e.kind {
            ElementKind::I => ("p", StateKind::Momentum),
            ElementKind::C => ("q", StateKind::Displacement),
            _ => continue,
        };
        b.state_of[el] = Some(state_infos.len());
        state_infos.push(StateInfo {
            name: format!("{}.{suffix}", e.name),
            kind,
            element: Some(el),
        });
    }
    b.n_storage = state_infos.len();
    for i in &g.integrators {
        state_infos.push(StateInfo {
            name: i.name.clone(),
            kind: StateKind::Integral,
            element: None,
        });
    }

    // Variables: bond efforts and flows (named after the 1-port when there is one).
    for (bi, bond) in g.bonds.iter().enumerate() {
        let base = [bond.to, bond.from]
            .into_iter()
            .find(|&el| {
                let k = g.elements[el].kind;
                !k.is_junction() && !k.is_two_port()
            })
            .map_or(bond.name.clone(), |el| g.elements[el].name.clone());
        let effort = b.new_var(&format!("e_{base}"), VarKind::Effort(bi));
        let flow = b.new_var(&format!("f_{base}"), VarKind::Flow(bi));
        b.bond_vars.push(BondVars { effort, flow });
    }
    let mut states: Vec<StateDef> = Vec::new();
    for (s, info) in state_infos.iter().enumerate() {
        let d = b.new_var(&format!("d_{}", info.name), VarKind::Derivative(s));
        let origin = match info.element {
            Some(el) => origin_of(g, el),
            None => {
                let i = &g.integrators[s - b.n_storage];
                Origin {
                    what: format!("integral {}", i.name),
                    span: Some(i.span),
                }
            }
        };
        states.push(StateDef {
            initial: Expr::Num(0.0),
            derivative: d,
            energy: None,
            origin,
        });
    }
    for s in &g.signals {
        let v = b.new_var(&format!("sig_{}", s.name), VarKind::Signal);
        b.signal_vars.push(v);
    }
    let output_vars: Vec<VarId> = g
        .outputs
        .iter()
        .enumerate()
        .map(|(i, o)| b.new_var(&format!("out_{}", o.name), VarKind::Output(i)))
        .collect();

    // Parameters.
    let params: Vec<ParamDef> = g
        .params
        .iter()
        .map(|p| ParamDef {
            default: b.map(&p.default, None),
        })
        .collect();

    // Definitions.
    for el in 0..g.elements.len() {
        b.element(el, &mut states);
    }
    for (i, s) in g.signals.iter().enumerate() {
        let e = b.map(&s.expr, None);
        let origin = Origin {
            what: format!("signal {}", s.name),
            span: Some(s.span),
        };
        b.define(b.signal_vars[i], e, origin);
    }
    for (i, integ) in g.integrators.iter().enumerate() {
        let s = b.n_storage + i;
        let rate = b.map(&integ.rate, None);
        b.define(states[s].derivative, rate, states[s].origin.clone());
        states[s].initial = b.map(&integ.initial, None);
    }
    for (el, e) in g.elements.iter().enumerate() {
        if let (Some(s), Some(init)) = (b.state_of[el], &e.initial) {
            states[s].initial = b.map(init, None);
        }
    }
    for (i, o) in g.outputs.iter().enumerate() {
        let e = b.map(&o.expr, None);
        let origin = Origin {
            what: format!("output {}", o.name),
            span: Some(o.span),
        };
        b.define(output_vars[i], e, origin);
    }
    for s in &states {
        if linear_reads_vars(&s.initial) {
            b.diags.push(Diagnostic::error(
                format!(
                    "the initial value of `{}` must depend on parameters only",
                    s.origin.what
                ),
                s.origin.span.unwrap_or_else(|| any_span(g)),
                "initial value set here",
            ));
        }
    }

    // Metadata.
    let tables: Vec<TableData> = g
        .tables
        .iter()
        .map(|t| TableData {
            name: t.name.clone(),
            xs: t.xs.clone(),
            ys: t.ys.clone(),
        })
        .collect();
    let mut values: Vec<f64> = Vec::new();
    let mut parameters = Vec::new();
    for (p, def) in g.params.iter().zip(&params) {
        let v = eval_fixed(&def.default, &values, &[], &tables);
        values.push(v);
        parameters.push(ParameterInfo {
            name: p.name.clone(),
            default: v,
            unit: p.unit.clone(),
        });
    }
    let elements: Vec<ElementInfo> = g
        .elements
        .iter()
        .enumerate()
        .map(|(el, e)| ElementInfo {
            name: e.name.clone(),
            kind: e.kind,
            bonds: e.bonds.clone(),
            modulated_by: modulating_sources(&b, el),
        })
        .collect();
    let info = ModelInfo {
        name: g.name.clone(),
        initial_condition: if g.initial_equilibrium {
            bgc_runtime::InitialCondition::Equilibrium
        } else {
            bgc_runtime::InitialCondition::Given
        },
        states: state_infos,
        parameters,
        elements,
        bonds: g
            .bonds
            .iter()
            .map(|bd| BondInfo {
                name: bd.name.clone(),
                from: bd.from,
                to: bd.to,
            })
            .collect(),
        groups: g
            .groups
            .iter()
            .map(|gr| {
                let mut seen = BTreeSet::new();
                GroupInfo {
                    name: gr.name.clone(),
                    elements: gr
                        .elements
                        .iter()
                        .copied()
                        .filter(|e| seen.insert(*e))
                        .collect(),
                }
            })
            .collect(),
        outputs: g.outputs.iter().map(|o| o.name.clone()).collect(),
    };

    for (v, d) in b.defs.iter().enumerate() {
        if d.is_none() {
            let what = match b.vars[v].kind {
                VarKind::Effort(bd) | VarKind::Flow(bd) => format!("bond `{}`", g.bonds[bd].name),
                _ => format!("`{}`", b.vars[v].name),
            };
            let span = match b.vars[v].kind {
                VarKind::Effort(bd) | VarKind::Flow(bd) => g.bonds[bd].span,
                _ => any_span(g),
            };
            b.diags.push(Diagnostic::error(
                format!("no equation computes `{}` of {what}", b.vars[v].name),
                span,
                "this variable is not determined",
            ));
        }
    }
    if crate::diagnostic::has_errors(&b.diags) {
        return (None, b.diags);
    }

    // Order.
    let Some((steps, output_steps)) = order(&mut b, &info, &states) else {
        return (None, b.diags);
    };

    // Hoist parameter-only sub-expressions out of the steps.
    let mut steps = steps;
    let mut output_steps = output_steps;
    for step in steps.iter_mut().chain(output_steps.iter_mut()) {
        match step {
            Step::Assign { var, expr, .. } => {
                let hint = b.vars[*var].name.clone();
                *expr = hoist(&mut b, expr, &hint);
            }
            Step::Linear {
                unknowns,
                matrix,
                rhs,
                ..
            } => {
                let hint = b.vars[unknowns[0]].name.clone();
                for row in matrix.iter_mut() {
                    for a in row.iter_mut() {
                        *a = hoist(&mut b, a, &hint);
                    }
                }
                for r in rhs.iter_mut() {
                    *r = hoist(&mut b, r, &hint);
                }
            }
        }
    }
    let system = System {
        info,
        params,
        constants: b.constants,
        states,
        vars: b.vars,
        steps,
        output_steps,
        bonds: b.bond_vars,
        outputs: output_vars,
        tables,
    };
    (Some(system), b.diags)
}

/// Replaces every maximal parameter-only sub-expression (not a bare leaf) by a constant.
fn hoist(b: &mut Builder, e: &IrExpr, hint: &str) -> IrExpr {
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
fn factors<'e>(e: &'e IrExpr, divides: bool, out: &mut Vec<(bool, &'e IrExpr)>) {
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
fn hoist_product(b: &mut Builder, e: &IrExpr, hint: &str) -> Option<IrExpr> {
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
fn expr_size(e: &IrExpr) -> usize {
    let mut n = 0;
    e.for_each_leaf(&mut |_| n += 1);
    // Leaves dominate; inner nodes are at most as many as leaves plus unary chains.
    2 * n + 1
}

fn deps_of(e: &IrExpr) -> Vec<VarId> {
    let mut d = Vec::new();
    e.for_each_leaf(&mut |l| {
        if let Leaf::Var(v) = l {
            if !d.contains(v) {
                d.push(*v);
            }
        }
    });
    d
}

/// A modeller's label for a variable, for messages.
fn label(b: &Builder, info: &ModelInfo, v: VarId) -> String {
    let what = b.defs[v]
        .as_ref()
        .map_or(String::new(), |d| d.origin.what.clone());
    let name = match b.vars[v].kind {
        VarKind::Effort(bd) => super::display::bond_var_label(info, bd, true),
        VarKind::Flow(bd) => super::display::bond_var_label(info, bd, false),
        _ => b.vars[v].name.clone(),
    };
    format!("`{name}` ({what})")
}

/// Orders the definitions (dependencies first), solving algebraic loops. Returns the
/// steps that the bond variables and derivatives need, and the rest (outputs).
fn order(b: &mut Builder, info: &ModelInfo, states: &[StateDef]) -> Option<(Vec<Step>, Vec<Step>)> {
    let n = b.vars.len();
    let deps: Vec<Vec<VarId>> = (0..n)
        .map(|v| b.defs[v].as_ref().map_or(Vec::new(), |d| deps_of(&d.expr)))
        .collect();
    let nodes: Vec<VarId> = (0..n).collect();
    let comps = components(&nodes, &|v| deps[v].clone());

    // What the derivative function needs.
    let mut needed = vec![false; n];
    let mut stack: Vec<VarId> = b
        .bond_vars
        .iter()
        .flat_map(|bv| [bv.effort, bv.flow])
        .chain(states.iter().map(|s| s.derivative))
        .collect();
    while let Some(v) = stack.pop() {
        if !std::mem::replace(&mut needed[v], true) {
            stack.extend(deps[v].iter().copied());
        }
    }

    let mut steps = Vec::new();
    let mut output_steps = Vec::new();
    let mut ok = true;
    for comp in comps {
        let cyclic = comp.len() > 1 || deps[comp[0]].contains(&comp[0]);
        let block = if !cyclic {
            let v = comp[0];
            let d = b.defs[v].as_ref().unwrap();
            vec![Step::Assign {
                var: v,
                expr: d.expr.clone(),
                origin: d.origin.clone(),
            }]
        } else {
            match solve_loop(b, info, &comp, &deps) {
                Some(s) => s,
                None => {
                    ok = false;
                    continue;
                }
            }
        };
        if comp.iter().any(|&v| needed[v]) {
            steps.extend(block);
        } else {
            output_steps.extend(block);
        }
    }
    ok.then_some((steps, output_steps))
}

/// An algebraic loop: tear it, express the rest through the tear variables, and solve
/// the tear equations when they are linear in the tear variables.
fn solve_loop(
    b: &mut Builder,
    info: &ModelInfo,
    comp: &[VarId],
    deps: &[Vec<VarId>],
) -> Option<Vec<Step>> {
    // Tear variables: greedily the most-read variable of each remaining cycle.
    let mut tears: Vec<VarId> = Vec::new();
    loop {
        let rest: Vec<VarId> = comp
            .iter()
            .copied()
            .filter(|v| !tears.contains(v))
            .collect();
        let sub = components(&rest, &|v| {
            deps[v]
                .iter()
                .copied()
                .filter(|u| !tears.contains(u))
                .collect()
        });
        let cyclic: Vec<Vec<VarId>> = sub
            .into_iter()
            .filter(|c| c.len() > 1 || deps[c[0]].contains(&c[0]))
            .collect();
        if cyclic.is_empty() {
            break;
        }
        for c in cyclic {
            let best = c
                .iter()
                .copied()
                .max_by_key(|&v| {
                    let readers = c.iter().filter(|&&w| deps[w].contains(&v)).count();
                    (readers, std::cmp::Reverse(v))
                })
                .unwrap();
            tears.push(best);
        }
    }
    tears.sort_unstable();
    let rest: Vec<VarId> = comp
        .iter()
        .copied()
        .filter(|v| !tears.contains(v))
        .collect();
    let mut rest_order: Vec<VarId> = components(&rest, &|v| {
        deps[v]
            .iter()
            .copied()
            .filter(|u| !tears.contains(u))
            .collect()
    })
    .into_iter()
    .flatten()
    .collect();

    // Substitute the non-tear variables into the tear equations.
    let mut subst: HashMap<VarId, IrExpr> = HashMap::new();
    let substitute = |e: &IrExpr, subst: &HashMap<VarId, IrExpr>| -> IrExpr {
        e.map_leaves(&mut |l| match l {
            Leaf::Var(u) if subst.contains_key(u) => subst[u].clone(),
            l => Expr::Leaf(*l),
        })
    };
    for &v in &rest_order {
        let e = substitute(&b.defs[v].as_ref().unwrap().expr, &subst);
        subst.insert(v, e);
    }
    // Substitution copies shared sub-expressions; when that grows too far, solve for
    // every variable of the loop instead (a larger but sparse-looking dense block).
    const MAX_SUBSTITUTED: usize = 2000;
    if subst.values().any(|e| expr_size(e) > MAX_SUBSTITUTED) {
        tears = comp.to_vec();
        rest_order.clear();
        subst.clear();
    }
    let mut matrix = Vec::new();
    let mut rhs = Vec::new();
    for (i, &t) in tears.iter().enumerate() {
        let e = substitute(&b.defs[t].as_ref().unwrap().expr, &subst);
        let Some(form) = linear::extract(&e, &tears) else {
            b.diags.push(nonlinear_loop(b, info, comp, deps));
            return None;
        };
        let row: Vec<IrExpr> = form
            .coef
            .into_iter()
            .enumerate()
            .map(|(j, a)| match (i == j, a) {
                (true, None) => Expr::Num(1.0),
                (false, None) => Expr::Num(0.0),
                (true, Some(a)) => linear::sub(Some(Expr::Num(1.0)), Some(a)).unwrap(),
                (false, Some(a)) => negate(a),
            })
            .collect();
        matrix.push(row);
        rhs.push(form.rest.unwrap_or(Expr::Num(0.0)));
    }
    let mut elements: Vec<String> = Vec::new();
    for &v in comp {
        if let Some(d) = &b.defs[v] {
            if !elements.contains(&d.origin.what) {
                elements.push(d.origin.what.clone());
            }
        }
    }
    let origin = Origin {
        what: format!("linear algebraic loop through {}", elements.join(", ")),
        span: b.defs[tears[0]].as_ref().and_then(|d| d.origin.span),
    };
    let mut steps = Vec::new();
    if tears.len() == 1 {
        // 1x1: solved symbolically.
        let a = matrix.pop().unwrap().pop().unwrap();
        let r = rhs.pop().unwrap();
        let expr = match a {
            Expr::Num(1.0) => r,
            a => bin(BinOp::Div, r, a),
        };
        steps.push(Step::Assign {
            var: tears[0],
            expr,
            origin,
        });
    } else {
        steps.push(Step::Linear {
            unknowns: tears.clone(),
            matrix,
            rhs,
            origin,
        });
    }
    for v in rest_order {
        let d = b.defs[v].as_ref().unwrap();
        steps.push(Step::Assign {
            var: v,
            expr: d.expr.clone(),
            origin: d.origin.clone(),
        });
    }
    Some(steps)
}

/// The error for a loop that is not linear: one cycle through it, in order.
fn nonlinear_loop(
    b: &Builder,
    info: &ModelInfo,
    comp: &[VarId],
    deps: &[Vec<VarId>],
) -> Diagnostic {
    // Shortest cycle through the first variable (breadth-first within the loop).
    let start = comp[0];
    let mut prev: HashMap<VarId, VarId> = HashMap::new();
    let mut queue = std::collections::VecDeque::from([start]);
    let mut cycle = vec![start];
    'search: while let Some(v) = queue.pop_front() {
        for &u in &deps[v] {
            if !comp.contains(&u) {
                continue;
            }
            if u == start {
                let mut path = vec![v];
                let mut w = v;
                while w != start {
                    w = prev[&w];
                    path.push(w);
                }
                path.reverse();
                cycle = path;
                break 'search;
            }
            if let std::collections::hash_map::Entry::Vacant(e) = prev.entry(u) {
                e.insert(v);
                queue.push_back(u);
            }
        }
    }
    let mut steps: Vec<String> = cycle.iter().map(|&v| label(b, info, v)).collect();
    steps.push(label(b, info, start));
    let span = b.defs[start]
        .as_ref()
        .and_then(|d| d.origin.span)
        .unwrap_or_else(|| any_span(b.g));
    let what = b.defs[start]
        .as_ref()
        .map_or(String::new(), |d| d.origin.what.clone());
    let mut d = Diagnostic::error(
        "algebraic loop that is not linear in its variables",
        span,
        format!("{what} is part of the loop"),
    );
    let mut seen = HashSet::new();
    for &v in &cycle {
        if let Some(def) = &b.defs[v] {
            if let Some(s) = def.origin.span {
                if seen.insert(def.origin.what.clone()) && s != span {
                    d = d.with_label(s, format!("{} is part of the loop", def.origin.what));
                }
            }
        }
        if let VarKind::Effort(bd) | VarKind::Flow(bd) = b.vars[v].kind {
            if seen.insert(format!("bond {bd}")) {
                d = d.with_label(b.g.bonds[bd].span, format!("bond `{}`", b.g.bonds[bd].name));
            }
        }
    }
    d.with_note(format!(
        "the cycle, each computed from the next: {}",
        steps.join(" <- ")
    ))
    .with_note(
        "break the loop with a storage element (a small parasitic C or I, as the thesis \
             does for stiff couplings), or write the laws on the loop so that they are linear \
             in the loop's variables",
    )
}
