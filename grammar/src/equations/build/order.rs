//! Equation building, ordering: the definitions in dependency order, loops handed to tearing.

use super::*;

pub(super) fn deps_of(e: &IrExpr) -> Vec<VarId> {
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
pub(super) fn label(b: &Builder, info: &ModelInfo, v: VarId) -> String {
    let what = b.defs[v]
        .as_ref()
        .map_or(String::new(), |d| d.origin.what.clone());
    let name = match b.vars[v].kind {
        VarKind::Effort(bd) => crate::equations::display::bond_var_label(info, bd.0, true),
        VarKind::Flow(bd) => crate::equations::display::bond_var_label(info, bd.0, false),
        _ => b.vars[v].name.clone(),
    };
    format!("`{name}` ({what})")
}

/// Orders the definitions (dependencies first), solving algebraic loops. Returns the
/// steps that the bond variables and derivatives need, and the rest (outputs).
pub(super) fn order(
    b: &mut Builder,
    info: &ModelInfo,
    states: &[StateDef],
) -> Option<(Vec<Step>, Vec<Step>)> {
    let n = b.vars.len();
    let deps: Vec<Vec<VarId>> = VarId::all(n)
        .map(|v| b.defs[v].as_ref().map_or(Vec::new(), |d| deps_of(&d.expr)))
        .collect();
    let nodes: Vec<VarId> = VarId::all(n).collect();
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
