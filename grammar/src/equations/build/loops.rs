//! Equation building, loop tearing: algebraic loops torn, linear ones solved, nonlinear ones reported.

use super::*;

/// An algebraic loop: tear it, express the rest through the tear variables, and solve
/// the tear equations when they are linear in the tear variables.
pub(super) fn solve_loop(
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
pub(super) fn nonlinear_loop(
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
