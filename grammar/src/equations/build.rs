//! From a graph and its causality to a [`System`]: one defining expression per
//! variable (element laws, junction sums, 2-port relations, signals, outputs), then
//! ordered (with algebraic loops solved) and parameter-only sub-expressions hoisted.
//!
//! [`build`] is the orchestrator; each phase it calls lives in its own file beside
//! this one: `laws`, `info` (metadata), `scc`, `order`, `loops` (tearing), `hoist`.

mod hoist;
mod info;
mod laws;
mod loops;
mod order;
mod scc;

use hoist::*;
use info::*;
use laws::linear_reads_vars;
use loops::*;
use order::*;
use scc::*;

use super::ir::*;
use super::linear;
use crate::causality::{self, Causality, StorageCausality};
use crate::diagnostic::{Diagnostic, FileId, Span};
use crate::elaborate::{
    ElementId, ElementKind, GExpr, Graph, IntegratorId, Law, PortVariable, Quantity,
};
use crate::expr::{BinOp, Expr};
use crate::ident::sanitize;
use bgc_runtime::{
    BondInfo, ElementInfo, GroupInfo, ModelInfo, ParameterInfo, SignalSource, StateInfo, StateKind,
};
use std::collections::{BTreeSet, HashMap, HashSet};

struct Def {
    expr: IrExpr,
    origin: Origin,
}

// The builder's tables: per variable, per element.
crate::index::indexes!(VarId => Option<Def>, Vec<VarId>, bool);
crate::index::indexes!(ElementId => Option<StateId>);

struct Builder<'g> {
    g: &'g Graph,
    c: &'g Causality,
    vars: Vec<VarDef>,
    names: HashSet<String>,
    defs: Vec<Option<Def>>,
    bond_vars: Vec<BondVars>,
    /// Element -> its state (I and C), or `None`.
    state_of: Vec<Option<StateId>>,
    /// Number of storage states (integrators come after them).
    n_storage: usize,
    signal_vars: Vec<VarId>,
    constants: Vec<ConstDef>,
    diags: Vec<Diagnostic>,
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

/// Evaluates an expression of parameters (and tables) only; anything else is NaN.
pub fn eval_fixed(e: &IrExpr, params: &[f64], consts: &[f64], tables: &[TableData]) -> f64 {
    let leaf = |l: &Leaf| match *l {
        Leaf::Param(i) => params.get(i.0).copied().unwrap_or(f64::NAN),
        Leaf::Const(i) => consts.get(i.0).copied().unwrap_or(f64::NAN),
        _ => f64::NAN,
    };
    let table = |i: usize, x: f64| match tables.get(i) {
        Some(t) if !t.xs.is_empty() => bgc_runtime::math::interpolate(&t.xs, &t.ys, x),
        _ => f64::NAN,
    };
    crate::expr::semantics::evaluate(e, &leaf, &table)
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
    for (el, e) in ElementId::all(g.elements.len()).zip(&g.elements) {
        let (suffix, kind) = match e.kind {
            ElementKind::I => ("p", StateKind::Momentum),
            ElementKind::C => ("q", StateKind::Displacement),
            _ => continue,
        };
        b.state_of[el] = Some(StateId(state_infos.len()));
        state_infos.push(StateInfo {
            name: format!("{}.{suffix}", e.name),
            kind,
            element: Some(el.0),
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
    for (bi, bond) in BondId::all(g.bonds.len()).zip(&g.bonds) {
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
    for (s, info) in StateId::all(state_infos.len()).zip(&state_infos) {
        let d = b.new_var(&format!("d_{}", info.name), VarKind::Derivative(s));
        let origin = match info.element {
            Some(el) => origin_of(g, ElementId(el)),
            None => {
                let i = &g.integrators[s.0 - b.n_storage];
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
    for el in ElementId::all(g.elements.len()) {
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
        let s = b.integral_state(IntegratorId(i));
        let rate = b.map(&integ.rate, None);
        b.define(states[s].derivative, rate, states[s].origin.clone());
        states[s].initial = b.map(&integ.initial, None);
    }
    for (el, e) in ElementId::all(g.elements.len()).zip(&g.elements) {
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
        if !v.is_finite() {
            b.diags.push(
                Diagnostic::error(
                    format!("the default of parameter `{}` is {v}, not a finite number", p.name),
                    p.span,
                    "declared here",
                )
                .with_note("a default must evaluate to a finite value (check for 0/0, a division by zero or an overflow)"),
            );
        }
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
            bonds: e.bonds.iter().map(|b| b.0).collect(),
            modulated_by: modulating_sources(&b, ElementId(el)),
        })
        .collect();
    let info = ModelInfo {
        name: g.name.clone(),
        units: Default::default(),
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
                from: bd.from.0,
                to: bd.to.0,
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
                        .map(|e| e.0)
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
