//! Causal equations: from a graph with assigned causality to the ordered assignments
//! of the [`ir`].
//!
//! [`derive`] runs causality assignment ([`crate::causality::assign`]) and, when it
//! has no errors, [`derive_with`]. Guarantees of the result, beyond those of [`ir`]:
//! - Every element contributes the relations of its kind (brief conventions): I `f =
//!   p / I`, `dp/dt = e`; C `e = q / C`, `dq/dt = f`; R `e = R f` or `f = e / R` as
//!   its causality says, or its nonlinear law in the form written; TF/MTF `e2 = n e1`,
//!   `f1 = n f2` (or the inverse pair); GY/MGY `e2 = r f1`, `e1 = r f2` (or `f1 = e2 /
//!   r`, `f2 = e1 / r`); a 0-junction copies the effort it receives and solves its flow
//!   sum, a 1-junction the dual, each sum signed by the bonds' half arrows.
//! - Port orientation: laws are written for a port's standard orientation (half arrow
//!   into an I, C, R and into port 1 of a 2-port; out of a source and out of port 2).
//!   When a bond points the other way, the element's port effort is the bond's effort
//!   negated and its flow is the bond's flow, so power bookkeeping stays right.
//! - Algebraic loops (cycles among the assignments) are torn: the fewest variables
//!   found greedily (the most-read one of every remaining cycle) become the unknowns,
//!   the rest of the loop is substituted into their equations, and when those are
//!   linear in the unknowns they become one `Step::Linear` (a 1x1 one is solved
//!   symbolically), followed by the rest of the loop in order. A loop that is not
//!   linear is an error naming one cycle of it, variable by variable, in order. (When
//!   substitution would build very large expressions, every variable of the loop is
//!   an unknown instead.)
//! - States: storage elements in element order (`mass.p`, `spring.q`), then the
//!   integrators. Linear I and C have closed-form energy `p^2 / (2 I)`, `q^2 / (2 C)`.
//! - Parameter-only sub-expressions of the steps and energies are constants
//!   (`c_spring_C`); parameter defaults are evaluated into `info.parameters`.

mod build;
mod display;
pub mod ir;
pub mod linear;
pub mod samples;
pub mod sparsity;
mod valid;

pub use build::eval_fixed;
pub use display::bond_var_label;
pub use ir::*;

use crate::causality::{self, Causality};
use crate::diagnostic::{has_errors, Diagnostic};
use crate::elaborate::Graph;

/// Causality and equations of a graph: the system, or every error found.
pub fn derive(graph: &Graph) -> (Option<System>, Vec<Diagnostic>) {
    let (c, mut diagnostics) = causality::assign(graph);
    if has_errors(&diagnostics) {
        return (None, diagnostics);
    }
    let (system, more) = derive_with(graph, &c);
    diagnostics.extend(more);
    (system, diagnostics)
}

/// Equations for a given causality; an invalid one gives its diagnostics and no
/// system.
pub fn derive_with(graph: &Graph, causality: &Causality) -> (Option<System>, Vec<Diagnostic>) {
    if !causality.is_valid() {
        return (None, causality::assign(graph).1);
    }
    let (system, diagnostics) = build::build(graph, causality);
    if let Some(s) = &system {
        debug_assert_eq!(
            s.validate(),
            Ok(()),
            "the equation builder broke a guarantee of the IR"
        );
    }
    (system, diagnostics)
}
