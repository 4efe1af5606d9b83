//! The structural sparsity pattern of a system's Jacobian `d dx_i / d x_j`.
//!
//! Guarantee: the pattern is a superset of every entry the Jacobian can make
//! nonzero. Dependence is followed through every leaf of every step in order (both
//! branches and the condition of an `if`, every cell of a linear block, whose
//! unknowns all depend on everything the block reads), so it never misses an entry;
//! it may keep one that is zero at every point (`x - x`), which costs a stored zero.

use super::ir::{IrExpr, Leaf, StateId, Step, System};
use bgc_runtime::sparsity::Pattern;

/// The most dependence entries (over all variables) worth tracking: beyond this the
/// Jacobian is treated as dense (the pattern would save little and cost much memory).
pub const MAX_DEPENDENCE_ENTRIES: usize = 50_000_000;

/// The pattern of `system`'s Jacobian, computed from `steps` (the system's own, or a
/// folded copy of them; folding only removes dependence). `None` when the dependence
/// sets grow beyond [`MAX_DEPENDENCE_ENTRIES`].
pub fn jacobian_pattern(system: &System, steps: &[Step]) -> Option<Pattern> {
    let mut deps: Vec<Vec<usize>> = vec![Vec::new(); system.vars.len()];
    let mut total = 0usize;
    let mut gathered: Vec<usize> = Vec::new();
    for step in steps {
        gathered.clear();
        let mut collect = |e: &IrExpr| {
            e.for_each_leaf(&mut |l| match *l {
                Leaf::State(StateId(s)) => gathered.push(s),
                Leaf::Var(v) => gathered.extend_from_slice(&deps[v.0]),
                Leaf::Time | Leaf::Param(_) | Leaf::Const(_) => {}
            })
        };
        let defined = match step {
            Step::Assign { var, expr, .. } => {
                collect(expr);
                std::slice::from_ref(var)
            }
            Step::Linear {
                unknowns,
                matrix,
                rhs,
                ..
            } => {
                matrix.iter().flatten().for_each(&mut collect);
                rhs.iter().for_each(&mut collect);
                unknowns.as_slice()
            }
        };
        gathered.sort_unstable();
        gathered.dedup();
        for v in defined {
            total += gathered.len();
            if total > MAX_DEPENDENCE_ENTRIES {
                return None;
            }
            deps[v.0] = gathered.clone();
        }
    }
    let rows: Vec<&[usize]> = system
        .states
        .iter()
        .map(|s| deps.get(s.derivative.0).map_or(&[][..], |d| d.as_slice()))
        .collect();
    Some(Pattern::from_rows(&rows))
}
