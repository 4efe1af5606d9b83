//! The equation IR: ordered causal assignments over named variables. What code
//! generation and the interpreter consume.
//!
//! Guarantees:
//! - `steps` in order compute every bond's effort and flow exactly once and every
//!   state's derivative; a step reads only parameters, constants, states, time and
//!   variables assigned by earlier steps.
//! - `params[i].default` reads only parameters `< i`; `constants[i].expr` reads only
//!   parameters and constants `< i`; `states[i].initial` reads parameters and
//!   constants. Nothing in `steps` depends on parameters alone (such sub-expressions
//!   are hoisted into `constants`), so evaluating the steps is the per-call cost.
//! - `output_steps` come after `steps` and may read anything they computed.
//! - `info` names everything, aligned index for index with `params`, `states`,
//!   `bonds` and `outputs`.

use crate::diagnostic::Span;
pub use crate::elaborate::graph::{BondId, ParamId};
use crate::expr::Expr;
use crate::index::index_type;
use bgc_runtime::ModelInfo;
use serde::{Deserialize, Serialize};

index_type!(
    /// A variable: an index into [`System::vars`].
    VarId => VarDef
);
index_type!(
    /// A state of the system: an index into [`System::states`] (and
    /// `ModelInfo::states`, the state vector). Not the element that holds it.
    StateId => StateDef, bgc_runtime::StateInfo
);
crate::index::indexes!(BondId => BondVars);

index_type!(
    /// A hoisted constant: an index into [`System::constants`].
    ConstId => ConstDef
);

/// What an expression of the system reads. Parameters are numbered as in the graph
/// ([`ParamId`]); bonds ([`BondId`], in [`VarKind`]) too.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Leaf {
    Time,
    Param(ParamId),
    Const(ConstId),
    State(StateId),
    Var(VarId),
}

pub type IrExpr = Expr<Leaf>;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct System {
    pub info: ModelInfo,
    pub params: Vec<ParamDef>,
    pub constants: Vec<ConstDef>,
    pub states: Vec<StateDef>,
    pub vars: Vec<VarDef>,
    pub steps: Vec<Step>,
    pub output_steps: Vec<Step>,
    /// The variables holding each bond's effort and flow, aligned with `info.bonds`.
    pub bonds: Vec<BondVars>,
    /// The variable holding each output, aligned with `info.outputs`.
    pub outputs: Vec<VarId>,
    pub tables: Vec<TableData>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamDef {
    pub default: IrExpr,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConstDef {
    /// A readable name for generated code (`c_frame_G_mode1_modulus`).
    pub name: String,
    pub expr: IrExpr,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateDef {
    pub initial: IrExpr,
    /// The variable that holds `dx_i/dt` after the steps.
    pub derivative: VarId,
    /// Stored energy in closed form (linear I and C), reading this state, parameters
    /// and constants.
    pub energy: Option<IrExpr>,
    pub origin: Origin,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VarDef {
    /// A readable, unique identifier (`e_mass`, `f_front_tyre`, `sig_kappa`), valid
    /// as a Rust identifier after `bgc_codegen` sanitises it.
    pub name: String,
    pub kind: VarKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum VarKind {
    Effort(BondId),
    Flow(BondId),
    Derivative(StateId),
    Signal,
    /// The output with this index in `ModelInfo::outputs`.
    Output(usize),
    /// An intermediate (a junction sum, a modulus).
    Temp,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Step {
    Assign {
        var: VarId,
        expr: IrExpr,
        origin: Origin,
    },
    /// An algebraic loop that is linear in its unknowns: solve `matrix * u = rhs`
    /// (row-major, `unknowns.len()` square) by a small dense solve.
    Linear {
        unknowns: Vec<VarId>,
        matrix: Vec<Vec<IrExpr>>,
        rhs: Vec<IrExpr>,
        origin: Origin,
    },
}

/// Where an assignment came from, for messages and comments in generated code.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Origin {
    /// What the modeller wrote: "I mass", "0-junction frame.G", "signal kappa".
    pub what: String,
    pub span: Option<Span>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondVars {
    pub effort: VarId,
    pub flow: VarId,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableData {
    pub name: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
}
