//! The flat bond graph: what elaboration produces and causality consumes.
//!
//! Guarantees (established by elaboration, relied on by later stages):
//! - Submodels, loops, imports and beam constructs are expanded: every element,
//!   bond, parameter and signal has one hierarchical name (`front.tyre`, `frame.G`),
//!   unique within its kind.
//! - Every name in an expression is resolved to a [`Quantity`]; parameter defaults
//!   refer only to parameters, and in an order without cycles (`params` is sorted so
//!   that a default refers only to earlier parameters).
//! - Signals refer to each other without cycles; `signals` is in dependency order.
//! - Every bond joins two existing elements; every element has the number of bonds
//!   its kind needs (1-ports one, 2-ports two, junctions any), and the bonds of a
//!   2-port are in port order in [`Element::bonds`] (port 1 first).
//! - Tables are loaded, with strictly increasing abscissae.

use crate::diagnostic::Span;
use crate::expr::Expr;
pub use bgc_runtime::ElementKind;
use serde::{Deserialize, Serialize};

use crate::index::index_type;

// Each indexes the graph's vector of what it numbers, the runtime's metadata aligned
// with it, and per-item flags and names kept beside the graph (`Vec<bool>`,
// `Vec<String>`).
index_type!(
    /// A parameter: an index into [`Graph::params`] (and, in the same order, into the
    /// system's parameters and `ModelInfo::parameters`).
    ParamId => Param, bgc_runtime::ParameterInfo, bool, String
);
index_type!(
    /// An element: an index into [`Graph::elements`] (and `ModelInfo::elements`).
    ElementId => Element, bgc_runtime::ElementInfo, bool, String
);
index_type!(
    /// A bond: an index into [`Graph::bonds`] (and `ModelInfo::bonds`, the system's
    /// `bonds`).
    BondId => Bond, bgc_runtime::BondInfo, bool, String
);
index_type!(
    /// A signal: an index into [`Graph::signals`].
    SignalId => Signal, bool, String
);
index_type!(
    /// An `integral(...)`: an index into [`Graph::integrators`].
    IntegratorId => Integrator, bool, String
);
/// A table: an index into [`Graph::tables`]. A plain number, as in
/// [`Expr::Table`], which is shared with the system's tables.
pub type TableId = usize;

/// What a name in an expression denotes, once resolved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Quantity {
    Time,
    Param(ParamId),
    Signal(SignalId),
    /// The effort on a bond (also how `junction.e` of a 0-junction and
    /// `element.e` of a 1-port resolve).
    Effort(BondId),
    Flow(BondId),
    /// The state of a storage element: `p` of an I, `q` of a C.
    State(ElementId),
    /// The state of an `integral(rate, initial)`.
    Integral(IntegratorId),
    /// Inside an element's own law: the effort of its port (0 for a 1-port; 0 or 1
    /// for port 1 or 2 of a 2-port).
    OwnEffort(u8),
    OwnFlow(u8),
    /// Inside a storage element's own law: its state.
    OwnState,
}

pub type GExpr = Expr<Quantity>;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Graph {
    /// The model's name (the top-level `model` block).
    pub name: String,
    pub params: Vec<Param>,
    pub elements: Vec<Element>,
    pub bonds: Vec<Bond>,
    pub signals: Vec<Signal>,
    pub integrators: Vec<Integrator>,
    pub outputs: Vec<Output>,
    pub groups: Vec<Group>,
    pub tables: Vec<Table>,
    /// `init equilibrium;`: runs start from static equilibrium (the `init` values are
    /// the starting guess) unless the command line says otherwise.
    #[serde(default)]
    pub initial_equilibrium: bool,
    /// `units warn;`: dimensional contradictions are warnings (see `units`).
    #[serde(default)]
    pub units_warn: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub name: String,
    /// Refers only to earlier parameters.
    pub default: GExpr,
    pub unit: Option<String>,
    pub span: Span,
    /// What the declaration's comment says (`parse::comments`), as written.
    #[serde(default)]
    pub description: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Element {
    pub name: String,
    pub kind: ElementKind,
    pub law: Law,
    /// Bonds attached, in port order for 2-ports.
    pub bonds: Vec<BondId>,
    /// Initial state of a storage element (`None`: 0).
    pub initial: Option<GExpr>,
    pub span: Span,
    /// What the declaration's comment says (`parse::comments`), as written.
    #[serde(default)]
    pub description: Option<String>,
}

/// An element's constitutive law.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Law {
    /// Junctions have none.
    None,
    /// The linear form, by its characteristic value: source effort or flow, inertance
    /// `I` (`f = p / I`), compliance `C` (`e = q / C`), resistance `R` (`e = R f`),
    /// transformer modulus `n` (`e2 = n e1`, `f1 = n f2`), gyrator modulus `r`
    /// (`e2 = r f1`, `e1 = r f2`). For modulated elements the value may read signals,
    /// states and bond variables; for the others only parameters and time (sources).
    Linear(GExpr),
    /// A nonlinear law in one causal form: `output = expr`, the expression reading the
    /// element's other port variable(s) ([`Quantity::OwnEffort`] and friends) and any
    /// signal. `R: e = f(f)` needs flow in; `R: f = g(e)` needs effort in; `C: e =
    /// f(q, ...)` and `I: f = f(p, ...)` are integral causality.
    Equation { output: PortVariable, expr: GExpr },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PortVariable {
    Effort,
    Flow,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    /// As written, or generated as `from->to` (with a suffix when not unique).
    pub name: String,
    /// The element the half arrow leaves.
    pub from: ElementId,
    /// The element the half arrow points at.
    pub to: ElementId,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Signal {
    pub name: String,
    /// Refers only to earlier signals.
    pub expr: GExpr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Integrator {
    pub name: String,
    pub rate: GExpr,
    /// Parameters only.
    pub initial: GExpr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Output {
    pub name: String,
    pub expr: GExpr,
    pub span: Span,
    /// What the declaration's comment says (`parse::comments`), as written.
    #[serde(default)]
    pub description: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    pub name: String,
    pub elements: Vec<ElementId>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub name: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    /// `x unit, y unit` as written (`table v = "v.csv" [s, m/s];`).
    #[serde(default)]
    pub unit: Option<String>,
    /// A table file's header fields as written (`t [s]`, `v [m/s]`), with their spans
    /// in the file; empty for an inline table or a file without a header.
    #[serde(default)]
    pub header: Vec<(String, Span)>,
    pub span: Span,
}
