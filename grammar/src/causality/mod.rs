//! Causality assignment (SCAP, the sequential causality assignment procedure).
//!
//! [`assign`] gives every bond a causal stroke: which of its two elements sets the
//! effort (the other one sets the flow). The procedure, after Karnopp, Margolis and
//! Rosenberg, in this order, propagating the consequences through 0/1-junctions,
//! TF/MTF and GY/MGY after every single step:
//!
//! 1. sources (Se, MSe impose the effort; Sf, MSf the flow);
//! 2. storage elements in integral causality (I takes the effort, C the flow);
//! 3. resistors with a nonlinear law, in the causal form their law is written in
//!    (`e = f(f)`: the R sets the effort; `f = g(e)`: it takes the effort);
//! 4. the remaining (linear) resistors, in resistance form (the R sets the effort);
//! 5. any bond still free (a junction structure with no element deciding it).
//!
//! Guarantees:
//! - Every bond gets a stroke, even when the graph has conflicts, so that the result can
//!   always be drawn (`bgc dot`); the diagnostics say where the assignment violates a
//!   constraint, and [`Causality::is_valid`] is false then.
//! - Diagnostics, each with the element's span and the spans of the bonds involved:
//!   two efforts on a 0-junction (two flows on a 1-junction), a junction that no bond
//!   decides, a source forced against its causality, a 2-port with inconsistent
//!   causality, a nonlinear law that the graph would need inverted, a law form that no
//!   causality allows, and every storage element left in derivative causality (with the
//!   states and sources it depends on, and the remedy).
//! - Derivative causality is data ([`StorageCausality::Derivative`]), not only a
//!   message, so that a later stage can resolve it (by differentiating the dependent
//!   state's constraint) instead of refusing the model.

use crate::diagnostic::Diagnostic;
use crate::elaborate::{BondId, ElementId, ElementKind, Graph, Law, PortVariable};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

// Per-bond and per-element tables of this stage, indexed by the graph's ids.
crate::index::indexes!(BondId => End, Option<ElementId>);
crate::index::indexes!(ElementId => Option<StorageCausality>);

/// One end of a bond.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum End {
    /// The element the half arrow leaves.
    From,
    /// The element the half arrow points at.
    To,
}

/// Causality of a storage element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum StorageCausality {
    /// The state is independent: `dp/dt = e` (I), `dq/dt = f` (C).
    Integral,
    /// The state is fixed by others: the I gets its flow, the C its effort imposed.
    Derivative,
}

/// A causal assignment of a graph.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Causality {
    /// For each bond, the end whose element sets the effort. The causal stroke is drawn
    /// at the other end (the element that receives the effort and sets the flow).
    pub effort_by: Vec<End>,
    /// For each element: `Some` for I and C, `None` for every other kind.
    pub storage: Vec<Option<StorageCausality>>,
    /// False when some constraint is violated (see the diagnostics of [`assign`]).
    pub valid: bool,
}

impl Causality {
    /// The element that computes the effort of bond `b`.
    pub fn effort_setter(&self, graph: &Graph, b: BondId) -> ElementId {
        end_element(graph, b, self.effort_by[b])
    }
    /// The element that computes the flow of bond `b`.
    pub fn flow_setter(&self, graph: &Graph, b: BondId) -> ElementId {
        end_element(graph, b, other_end(self.effort_by[b]))
    }
    /// The end where the causal stroke is drawn.
    pub fn stroke_end(&self, b: BondId) -> End {
        other_end(self.effort_by[b])
    }
    /// True when element `el` computes the effort on bond `b` (one of its bonds).
    pub fn sets_effort(&self, graph: &Graph, el: ElementId, b: BondId) -> bool {
        self.effort_setter(graph, b) == el
    }
    pub fn is_valid(&self) -> bool {
        self.valid
    }
    /// The storage elements in derivative causality.
    pub fn derivative_elements(&self) -> Vec<ElementId> {
        ElementId::all(self.storage.len())
            .filter(|&e| self.storage[e] == Some(StorageCausality::Derivative))
            .collect()
    }
}

fn other_end(end: End) -> End {
    match end {
        End::From => End::To,
        End::To => End::From,
    }
}

fn end_element(graph: &Graph, b: BondId, end: End) -> ElementId {
    match end {
        End::From => graph.bonds[b].from,
        End::To => graph.bonds[b].to,
    }
}

/// The element at the other end of bond `b` from `el`.
pub fn other_element(graph: &Graph, b: BondId, el: ElementId) -> ElementId {
    let bond = &graph.bonds[b];
    if bond.from == el {
        bond.to
    } else {
        bond.from
    }
}

/// `kind name`, as the modeller wrote it: `I mass`, `0-junction base`.
pub fn describe(graph: &Graph, el: ElementId) -> String {
    let e = &graph.elements[el];
    match e.kind {
        ElementKind::Zero => format!("0-junction `{}`", e.name),
        ElementKind::One => format!("1-junction `{}`", e.name),
        k => format!("{} `{}`", k.keyword(), e.name),
    }
}

/// The causal form a nonlinear law of a 1-port is written in, if it has one.
fn law_output(graph: &Graph, el: ElementId) -> Option<PortVariable> {
    match &graph.elements[el].law {
        Law::Equation { output, .. } => Some(*output),
        _ => None,
    }
}

/// The partial assignment while SCAP runs.
struct Scap<'g> {
    g: &'g Graph,
    /// Element that sets the effort of each bond, once decided.
    setter: Vec<Option<ElementId>>,
    /// The element whose rule or preference decided each bond (for messages).
    cause: Vec<Option<ElementId>>,
    queue: Vec<ElementId>,
}

impl<'g> Scap<'g> {
    fn set(&mut self, b: BondId, effort_setter: ElementId, cause: ElementId) {
        if self.setter[b].is_some() {
            return;
        }
        self.setter[b] = Some(effort_setter);
        self.cause[b] = Some(cause);
        self.queue.push(self.g.bonds[b].from);
        self.queue.push(self.g.bonds[b].to);
    }

    fn propagate(&mut self) {
        while let Some(el) = self.queue.pop() {
            self.apply_rule(el);
        }
    }

    /// The consequences of an element's causal constraint, given its decided bonds.
    fn apply_rule(&mut self, el: ElementId) {
        let g = self.g;
        let e = &g.elements[el];
        match e.kind {
            ElementKind::Zero | ElementKind::One => {
                // 0: exactly one bond where the neighbour sets the effort.
                // 1: exactly one bond where the junction sets the effort.
                let special = |s: ElementId| match e.kind {
                    ElementKind::Zero => s != el,
                    _ => s == el,
                };
                let mut n_special = 0;
                let mut free = Vec::new();
                for &b in &e.bonds {
                    match self.setter[b] {
                        Some(s) if special(s) => n_special += 1,
                        Some(_) => {}
                        None => free.push(b),
                    }
                }
                let ordinary = |b: BondId| match e.kind {
                    ElementKind::Zero => el,
                    _ => other_element(g, b, el),
                };
                let singular = |b: BondId| match e.kind {
                    ElementKind::Zero => other_element(g, b, el),
                    _ => el,
                };
                if n_special >= 1 {
                    for b in free {
                        self.set(b, ordinary(b), el);
                    }
                } else if free.len() == 1 {
                    self.set(free[0], singular(free[0]), el);
                }
            }
            k if k.is_two_port() && e.bonds.len() == 2 => {
                let (b1, b2) = (e.bonds[0], e.bonds[1]);
                // TF: sets the effort on exactly one port. GY: on both or neither.
                let gyrator = matches!(k, ElementKind::GY | ElementKind::MGY);
                for (known, unknown) in [(b1, b2), (b2, b1)] {
                    if let (Some(s), None) = (self.setter[known], self.setter[unknown]) {
                        let sets_known = s == el;
                        let sets_unknown = if gyrator { sets_known } else { !sets_known };
                        let who = if sets_unknown {
                            el
                        } else {
                            other_element(g, unknown, el)
                        };
                        self.set(unknown, who, el);
                    }
                }
            }
            _ => {}
        }
    }
}

/// Assigns causality by SCAP. Always returns a complete assignment; the diagnostics
/// (errors) say which constraints it violates.
pub fn assign(graph: &Graph) -> (Causality, Vec<Diagnostic>) {
    let g = graph;
    let mut scap = Scap {
        g,
        setter: vec![None; g.bonds.len()],
        cause: vec![None; g.bonds.len()],
        queue: Vec::new(),
    };
    let one_port_bond = |el: ElementId| g.elements[el].bonds.first().copied();

    // 1. Sources.
    for (el, e) in ElementId::all(g.elements.len()).zip(&g.elements) {
        let Some(b) = one_port_bond(el) else { continue };
        match e.kind {
            ElementKind::Se | ElementKind::MSe => scap.set(b, el, el),
            ElementKind::Sf | ElementKind::MSf => scap.set(b, other_element(g, b, el), el),
            _ => continue,
        }
        scap.propagate();
    }
    // 2. Storage in integral causality.
    for (el, e) in ElementId::all(g.elements.len()).zip(&g.elements) {
        let Some(b) = one_port_bond(el) else { continue };
        match e.kind {
            ElementKind::I => scap.set(b, other_element(g, b, el), el),
            ElementKind::C => scap.set(b, el, el),
            _ => continue,
        }
        scap.propagate();
    }
    // 3. Nonlinear resistors in the form they are written in; 4. the linear ones.
    for nonlinear in [true, false] {
        for (el, e) in ElementId::all(g.elements.len()).zip(&g.elements) {
            let Some(b) = one_port_bond(el) else { continue };
            if e.kind != ElementKind::R || law_output(g, el).is_some() != nonlinear {
                continue;
            }
            match law_output(g, el) {
                Some(PortVariable::Flow) => scap.set(b, other_element(g, b, el), el),
                _ => scap.set(b, el, el),
            }
            scap.propagate();
        }
    }
    // 5. Whatever is left: an arbitrary choice, propagated.
    for b in BondId::all(g.bonds.len()) {
        let from = g.bonds[b].from;
        scap.set(b, from, from);
        scap.propagate();
    }

    let effort_by: Vec<End> = BondId::all(g.bonds.len())
        .map(|b| {
            if scap.setter[b] == Some(g.bonds[b].from) {
                End::From
            } else {
                End::To
            }
        })
        .collect();
    let storage = ElementId::all(g.elements.len())
        .zip(&g.elements)
        .map(|(el, e)| {
            let b = *e.bonds.first()?;
            let sets_effort = effort_by_element(g, &effort_by, b) == el;
            match e.kind {
                ElementKind::I if sets_effort => Some(StorageCausality::Derivative),
                ElementKind::C if !sets_effort => Some(StorageCausality::Derivative),
                ElementKind::I | ElementKind::C => Some(StorageCausality::Integral),
                _ => None,
            }
        })
        .collect();
    let mut causality = Causality {
        effort_by,
        storage,
        valid: true,
    };
    let diagnostics = check(g, &causality, &scap.cause);
    causality.valid = diagnostics.is_empty();
    (causality, diagnostics)
}

fn effort_by_element(g: &Graph, effort_by: &[End], b: BondId) -> ElementId {
    end_element(g, b, effort_by[b])
}

/// Everything the assignment violates, element by element.
fn check(g: &Graph, c: &Causality, cause: &[Option<ElementId>]) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let bond_label = |b: BondId| -> String {
        let bond = &g.bonds[b];
        let setter = c.effort_setter(g, b);
        let mut s = format!(
            "bond `{}`: effort set by {}",
            bond.name,
            describe(g, setter)
        );
        // The cause is one of the bond's two elements: the one whose constraint or
        // preference decided the stroke.
        if let Some(k) = cause[b] {
            if k != setter {
                s.push_str(&format!(" (decided by {})", describe(g, k)));
            }
        }
        s
    };
    for (el, e) in ElementId::all(g.elements.len()).zip(&g.elements) {
        let name = describe(g, el);
        match e.kind {
            ElementKind::Zero | ElementKind::One => {
                let zero = e.kind == ElementKind::Zero;
                let special: Vec<BondId> = e
                    .bonds
                    .iter()
                    .copied()
                    .filter(|&b| (c.effort_setter(g, b) == el) != zero)
                    .collect();
                let (what, var) = if zero {
                    ("efforts", "effort")
                } else {
                    ("flows", "flow")
                };
                if special.len() > 1 {
                    let mut d = Diagnostic::error(
                        format!(
                            "causal conflict: {} {what} imposed on {name}",
                            special.len()
                        ),
                        e.span,
                        format!("exactly one bond may bring the {var} to this junction"),
                    );
                    for &b in &special {
                        let imposer = other_element(g, b, el);
                        d = d.with_label(
                            g.bonds[b].span,
                            format!(
                                "bond `{}` brings the {var} from {}",
                                g.bonds[b].name,
                                describe(g, imposer)
                            ),
                        );
                    }
                    let names: Vec<String> = special
                        .iter()
                        .map(|&b| format!("`{}`", g.bonds[b].name))
                        .collect();
                    out.push(d.with_note(format!(
                        "bonds {} each impose the {var}; change one of the elements that \
                         fix them (a source, or a storage element that would otherwise be \
                         in derivative causality), or connect them through an element that \
                         can take the {var}",
                        names.join(", ")
                    )));
                } else if special.is_empty() && !e.bonds.is_empty() {
                    let mut d = Diagnostic::error(
                        format!("causal conflict: no bond brings the {var} to {name}"),
                        e.span,
                        format!("every bond here takes the {var} from the junction"),
                    );
                    for &b in &e.bonds {
                        d = d.with_label(g.bonds[b].span, bond_label(b));
                    }
                    out.push(d.with_note(format!(
                        "the {} of every neighbour is fixed; one of them must be free to \
                         take the {var} instead",
                        if zero { "flow" } else { "effort" }
                    )));
                }
            }
            k if k.is_two_port() => {
                if e.bonds.len() != 2 {
                    continue;
                }
                let s1 = c.sets_effort(g, el, e.bonds[0]);
                let s2 = c.sets_effort(g, el, e.bonds[1]);
                let gyrator = matches!(k, ElementKind::GY | ElementKind::MGY);
                let ok = if gyrator { s1 == s2 } else { s1 != s2 };
                if !ok {
                    let need = if gyrator {
                        "flow in at both ports (efforts out) or effort in at both ports"
                    } else {
                        "effort in at one port and effort out at the other"
                    };
                    let mut d = Diagnostic::error(
                        format!("causal conflict: inconsistent causality at {name}"),
                        e.span,
                        format!("a {} needs {need}", k.keyword()),
                    );
                    for &b in &e.bonds {
                        d = d.with_label(g.bonds[b].span, bond_label(b));
                    }
                    out.push(d);
                }
                if let Law::Equation { .. } = e.law {
                    out.push(Diagnostic::error(
                        format!("{name} has a nonlinear law; a 2-port takes a modulus"),
                        e.span,
                        "write the modulus, e.g. `MTF t = cos(theta);`",
                    ));
                }
            }
            ElementKind::Se | ElementKind::MSe | ElementKind::Sf | ElementKind::MSf => {
                let Some(&b) = e.bonds.first() else { continue };
                let effort_source = matches!(k_of(g, el), ElementKind::Se | ElementKind::MSe);
                let sets = c.sets_effort(g, el, b);
                if sets != effort_source {
                    let (own, foreign) = if effort_source {
                        ("effort", "flow")
                    } else {
                        ("flow", "effort")
                    };
                    let by = if effort_source {
                        c.effort_setter(g, b)
                    } else {
                        c.flow_setter(g, b)
                    };
                    let junction = g.elements[by].kind;
                    let competing: Vec<BondId> = g.elements[by]
                        .bonds
                        .iter()
                        .copied()
                        .filter(|&o| o != b)
                        .filter(|&o| match junction {
                            ElementKind::Zero => !c.sets_effort(g, by, o),
                            _ => c.sets_effort(g, by, o),
                        })
                        .collect();
                    let same_kind = (effort_source && junction == ElementKind::Zero)
                        || (!effort_source && junction == ElementKind::One);
                    if same_kind && !competing.is_empty() {
                        let mut d = Diagnostic::error(
                            format!("causal conflict: two {own}s imposed on {}", describe(g, by)),
                            e.span,
                            format!("{name} imposes the {own} here"),
                        )
                        .with_label(
                            g.bonds[b].span,
                            format!("bond `{}` would bring a second {own}", g.bonds[b].name),
                        );
                        for &o in &competing {
                            d = d.with_label(
                                g.bonds[o].span,
                                format!(
                                    "bond `{}` already brings the {own} from {}",
                                    g.bonds[o].name,
                                    describe(g, other_element(g, o, by))
                                ),
                            );
                        }
                        out.push(d.with_note(format!(
                            "a {} has a single {own}: remove one of the sources, or join \
                             them through an element that can take the {own} (an R, or {})",
                            if junction == ElementKind::Zero {
                                "0-junction"
                            } else {
                                "1-junction"
                            },
                            if effort_source { "a C" } else { "an I" }
                        )));
                        continue;
                    }
                    let mut d = Diagnostic::error(
                        format!("causal conflict: {name} is forced against its causality"),
                        e.span,
                        format!("this source imposes the {own}, but it is made to take it"),
                    )
                    .with_label(
                        g.bonds[b].span,
                        format!(
                            "the {own} of bond `{}` is set by {}",
                            g.bonds[b].name,
                            describe(g, by)
                        ),
                    );
                    if g.elements[by].kind.is_junction() {
                        let (common, other) = if g.elements[by].kind == ElementKind::Zero {
                            ("effort", "flow")
                        } else {
                            ("flow", "effort")
                        };
                        d = d.with_note(format!(
                            "{} needs exactly one bond to bring its {common}; every other \
                             neighbour fixes its {other}, so this bond would have to bring \
                             it, which the source cannot",
                            describe(g, by)
                        ));
                    } else {
                        d = d.with_note(format!(
                            "{} imposes the {own} on this bond (by its own causality or \
                             what reaches it through the graph), which leaves the source \
                             only the {foreign}",
                            describe(g, by)
                        ));
                    }
                    out.push(d);
                }
                if let Law::Equation { output, .. } = &e.law {
                    let ok = (*output == PortVariable::Effort) == effort_source;
                    if !ok {
                        out.push(Diagnostic::error(
                            format!("{name}: a source's law gives what it imposes"),
                            e.span,
                            if effort_source {
                                "write `e = ...`"
                            } else {
                                "write `f = ...`"
                            },
                        ));
                    }
                }
            }
            ElementKind::I | ElementKind::C => {
                let Some(&b) = e.bonds.first() else { continue };
                if let Law::Equation { output, .. } = &e.law {
                    let (want, form) = if e.kind == ElementKind::I {
                        (PortVariable::Flow, "f = f(p, ...)")
                    } else {
                        (PortVariable::Effort, "e = f(q, ...)")
                    };
                    if *output != want {
                        out.push(Diagnostic::error(
                            format!("{name}: the law of a storage element gives its output from its state"),
                            e.span,
                            format!("write it as `{form}`"),
                        ));
                    }
                }
                if c.storage[el] == Some(StorageCausality::Derivative) {
                    out.push(derivative_diagnostic(g, c, el, b));
                }
            }
            ElementKind::R => {
                let Some(&b) = e.bonds.first() else { continue };
                if let Law::Equation { output, .. } = &e.law {
                    let sets = c.sets_effort(g, el, b);
                    let wrong = match output {
                        PortVariable::Effort => !sets,
                        PortVariable::Flow => sets,
                    };
                    if wrong {
                        let (written, imposed, rewrite) = match output {
                            PortVariable::Effort => ("e = f(f)", "effort", "f = g(e)"),
                            PortVariable::Flow => ("f = g(e)", "flow", "e = f(f)"),
                        };
                        let by = if *output == PortVariable::Effort {
                            c.effort_setter(g, b)
                        } else {
                            c.flow_setter(g, b)
                        };
                        out.push(
                            Diagnostic::error(
                                format!(
                                    "the law of {name} would have to be inverted: it is \
                                     written as `{written}` but the graph imposes the {imposed}"
                                ),
                                e.span,
                                format!("write it as `{rewrite}`"),
                            )
                            .with_label(
                                g.bonds[b].span,
                                format!(
                                    "the {imposed} of bond `{}` comes from {}",
                                    g.bonds[b].name,
                                    describe(g, by)
                                ),
                            )
                            .with_note(format!(
                                "the {imposed} there is fixed by {}; a nonlinear law is not \
                                 inverted automatically",
                                origins_text(
                                    g,
                                    c,
                                    match output {
                                        PortVariable::Effort => BondVar::Effort(b),
                                        PortVariable::Flow => BondVar::Flow(b),
                                    }
                                )
                            )),
                        );
                    }
                }
            }
            _ => {}
        }
    }
    out
}

fn origins_text(g: &Graph, c: &Causality, v: BondVar) -> String {
    let names: Vec<String> = structural_origins(g, c, v)
        .into_iter()
        .map(|o| describe(g, o))
        .collect();
    if names.is_empty() {
        "the junction structure".to_string()
    } else {
        names.join(", ")
    }
}

fn k_of(g: &Graph, el: ElementId) -> ElementKind {
    g.elements[el].kind
}

/// A variable of the power bonds: the effort or the flow of a bond.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BondVar {
    Effort(BondId),
    Flow(BondId),
}

impl BondVar {
    pub fn bond(self) -> BondId {
        match self {
            BondVar::Effort(b) | BondVar::Flow(b) => b,
        }
    }
}

/// The element that computes a bond variable under causality `c`.
pub fn computed_by(g: &Graph, c: &Causality, v: BondVar) -> ElementId {
    match v {
        BondVar::Effort(b) => c.effort_setter(g, b),
        BondVar::Flow(b) => c.flow_setter(g, b),
    }
}

/// The bond variables the computing element reads to compute `v` through the power
/// structure (junction sums, 2-port relations, resistor laws). Storage elements in
/// integral causality and sources read none (they start from a state or a source value);
/// signals that modulate laws are not included.
pub fn structural_inputs(g: &Graph, c: &Causality, v: BondVar) -> Vec<BondVar> {
    let el = computed_by(g, c, v);
    let e = &g.elements[el];
    let b = v.bond();
    let is_effort = matches!(v, BondVar::Effort(_));
    let others = || e.bonds.iter().copied().filter(move |&o| o != b);
    match e.kind {
        ElementKind::Zero => {
            // The effort comes from the bond that brings it; the flow of that bond is
            // the sum of the others.
            if is_effort {
                e.bonds
                    .iter()
                    .copied()
                    .filter(|&o| o != b && !c.sets_effort(g, el, o))
                    .map(BondVar::Effort)
                    .collect()
            } else {
                others().map(BondVar::Flow).collect()
            }
        }
        ElementKind::One => {
            if is_effort {
                others().map(BondVar::Effort).collect()
            } else {
                e.bonds
                    .iter()
                    .copied()
                    .filter(|&o| o != b && c.sets_effort(g, el, o))
                    .map(BondVar::Flow)
                    .collect()
            }
        }
        ElementKind::TF | ElementKind::MTF => others()
            .map(|o| {
                if is_effort {
                    BondVar::Effort(o)
                } else {
                    BondVar::Flow(o)
                }
            })
            .collect(),
        ElementKind::GY | ElementKind::MGY => others()
            .map(|o| {
                if is_effort {
                    BondVar::Flow(o)
                } else {
                    BondVar::Effort(o)
                }
            })
            .collect(),
        ElementKind::R => vec![if is_effort {
            BondVar::Flow(b)
        } else {
            BondVar::Effort(b)
        }],
        ElementKind::I if is_effort => vec![BondVar::Flow(b)],
        ElementKind::C if !is_effort => vec![BondVar::Effort(b)],
        _ => Vec::new(),
    }
}

/// The storage elements (in integral causality) and sources whose values reach `start`
/// through the power structure, found by walking [`structural_inputs`] backwards.
pub fn structural_origins(g: &Graph, c: &Causality, start: BondVar) -> BTreeSet<ElementId> {
    let mut seen = BTreeSet::new();
    let mut origins = BTreeSet::new();
    let mut stack = vec![start];
    while let Some(v) = stack.pop() {
        if !seen.insert(v) {
            continue;
        }
        let el = computed_by(g, c, v);
        let kind = g.elements[el].kind;
        let terminal = kind.is_source()
            || (kind.is_storage() && c.storage[el] == Some(StorageCausality::Integral));
        if terminal {
            origins.insert(el);
        } else {
            stack.extend(structural_inputs(g, c, v));
        }
    }
    origins
}

/// The 2-ports (TF, GY, MTF, MGY) the structural walk of [`structural_origins`] passes
/// through from `start`: the elements that couple a storage element in derivative
/// causality to the states it depends on, which the diagnostic names.
fn two_ports_on_the_way(g: &Graph, c: &Causality, start: BondVar) -> BTreeSet<ElementId> {
    let mut seen = BTreeSet::new();
    let mut two_ports = BTreeSet::new();
    let mut stack = vec![start];
    while let Some(v) = stack.pop() {
        if !seen.insert(v) {
            continue;
        }
        let el = computed_by(g, c, v);
        let kind = g.elements[el].kind;
        if kind.is_two_port() {
            two_ports.insert(el);
        }
        let terminal = kind.is_source()
            || (kind.is_storage() && c.storage[el] == Some(StorageCausality::Integral));
        if !terminal {
            stack.extend(structural_inputs(g, c, v));
        }
    }
    two_ports
}

fn state_name(g: &Graph, el: ElementId) -> String {
    let e = &g.elements[el];
    match e.kind {
        ElementKind::I => format!("{}.p", e.name),
        ElementKind::C => format!("{}.q", e.name),
        _ => e.name.clone(),
    }
}

fn derivative_diagnostic(g: &Graph, c: &Causality, el: ElementId, b: BondId) -> Diagnostic {
    let e = &g.elements[el];
    let (input, var) = match e.kind {
        ElementKind::I => (BondVar::Flow(b), "flow"),
        _ => (BondVar::Effort(b), "effort"),
    };
    let origins = structural_origins(g, c, input);
    let states: Vec<String> = origins
        .iter()
        .filter(|&&o| g.elements[o].kind.is_storage())
        .map(|&o| format!("`{}`", state_name(g, o)))
        .collect();
    let sources: Vec<String> = origins
        .iter()
        .filter(|&&o| g.elements[o].kind.is_source())
        .map(|&o| describe(g, o))
        .collect();
    let mut depends = Vec::new();
    if !states.is_empty() {
        depends.push(format!("the state(s) {}", states.join(", ")));
    }
    if !sources.is_empty() {
        depends.push(sources.join(", "));
    }
    let depends = if depends.is_empty() {
        "the rest of the graph".to_string()
    } else {
        depends.join(" and ")
    };
    let setter = if e.kind == ElementKind::I {
        c.flow_setter(g, b)
    } else {
        c.effort_setter(g, b)
    };
    let through: Vec<String> = two_ports_on_the_way(g, c, input)
        .into_iter()
        .map(|t| describe(g, t))
        .collect();
    let through_text = if through.is_empty() {
        String::new()
    } else {
        format!(" through {}", through.join(", "))
    };
    // Lumping only fits when other storage elements of the same kind impose the state:
    // name how many, so "the two inertias" is said only when there are two.
    let same_kind = origins
        .iter()
        .filter(|&&o| g.elements[o].kind == e.kind)
        .count();
    let lump = match (e.kind, same_kind) {
        (_, 0) => String::new(),
        (ElementKind::I, 1) => ", or lump the two inertias into one element".to_string(),
        (ElementKind::I, n) => format!(", or lump the {} inertias into one element", n + 1),
        (_, 1) => ", or lump the two compliances into one element".to_string(),
        (_, n) => format!(", or lump the {} compliances into one element", n + 1),
    };
    let reflected = if through.is_empty() || lump.is_empty() {
        ""
    } else {
        " (its parameter reflected through the 2-port's modulus)"
    };
    let (inertia_place, compliance_place) = match through.as_slice() {
        [] => (
            "the body it moves with".to_string(),
            "what fixes its effort".to_string(),
        ),
        [one] => (one.clone(), one.clone()),
        many => {
            let all = format!("the nearest of {}", many.join(", "));
            (all.clone(), all)
        }
    };
    let remedy = match e.kind {
        ElementKind::I => format!(
            "insert a stiff parasitic spring (a C, with a damper R if wanted) between this \
             inertia and {inertia_place}{lump}{reflected}"
        ),
        _ => format!(
            "insert a small parasitic mass (an I) or a resistor between this compliance and \
             {compliance_place}{lump}{reflected}"
        ),
    };
    Diagnostic::error(
        format!(
            "derivative causality: the state `{}` of {} is not independent",
            state_name(g, el),
            describe(g, el)
        ),
        e.span,
        format!("its {var} is imposed{through_text}, so its state depends on {depends}"),
    )
    .with_label(
        g.bonds[b].span,
        format!(
            "bond `{}`: the {var} comes from {}",
            g.bonds[b].name,
            describe(g, setter)
        ),
    )
    .with_note(format!("remedy: {remedy}"))
}

/// Plain-text rendering of diagnostics without source text (names, labels and notes);
/// for tests and for graphs that were not read from a file.
pub fn plain_text(diagnostics: &[Diagnostic]) -> String {
    let mut s = String::new();
    for d in diagnostics {
        let sev = if d.is_error() { "error" } else { "warning" };
        s.push_str(&format!(
            "{sev}: {}\n  = {}\n",
            d.message, d.primary.message
        ));
        for l in &d.secondary {
            s.push_str(&format!("  - {}\n", l.message));
        }
        for n in &d.notes {
            s.push_str(&format!("  note: {n}\n"));
        }
    }
    s
}
