//! Elaboration phase, order and assemble: unused declarations, parameters and signals
//! in dependency order (cycles are errors), groups flattened, the `Graph` built.

use super::*;

impl El<'_> {
    pub(super) fn assemble(&mut self, name: &str) -> Option<Graph> {
        // Unused parameters (one warning per declaration).
        for i in 0..self.params.len() {
            // `t_end` is read by the simulator (the default end time), not by the graph.
            if !self.params[i].used && self.params[i].name != "t_end" {
                let p = &self.params[i];
                let d = Diagnostic::warning(
                    format!("parameter `{}` is never used", p.name),
                    p.span,
                    "unused",
                );
                let sp = p.span;
                self.once(sp, "unused", d);
            }
        }
        let param_order = self.order_params()?;
        let signal_order = self.order_signals()?;
        let groups = self.flatten_groups();
        // Old id -> new id.
        let mut pmap = vec![ParamId(0); self.params.len()];
        for (new, old) in param_order.iter().enumerate() {
            pmap[old.0] = ParamId(new);
        }
        let mut smap = vec![SignalId(0); self.signals.len()];
        for (new, old) in signal_order.iter().enumerate() {
            smap[old.0] = SignalId(new);
        }
        let re = |e: &GExpr| -> GExpr {
            e.map_leaves(&mut |q| {
                Expr::Leaf(match *q {
                    Quantity::Param(p) => Quantity::Param(pmap[p.0]),
                    Quantity::Signal(s) => Quantity::Signal(smap[s.0]),
                    other => other,
                })
            })
        };
        // Bond names: as written, or `from->to` made unique.
        let mut names: HashSet<String> = self.bonds.iter().filter_map(|b| b.name.clone()).collect();
        let mut bonds = Vec::new();
        for b in &self.bonds {
            let name = match &b.name {
                Some(n) => n.clone(),
                None => {
                    let base = format!(
                        "{}->{}",
                        self.elements[b.from].name, self.elements[b.to].name
                    );
                    let mut n = base.clone();
                    let mut k = 2;
                    while names.contains(&n) {
                        n = format!("{base}#{k}");
                        k += 1;
                    }
                    names.insert(n.clone());
                    n
                }
            };
            bonds.push(Bond {
                name,
                from: b.from,
                to: b.to,
                span: b.span,
            });
        }
        let law = |l: &Law| match l {
            Law::None => Law::None,
            Law::Linear(e) => Law::Linear(re(e)),
            Law::Equation { output, expr } => Law::Equation {
                output: *output,
                expr: re(expr),
            },
        };
        let graph = Graph {
            name: name.to_string(),
            params: param_order
                .iter()
                .map(|&i| {
                    let p = &self.params[i];
                    Param {
                        name: p.name.clone(),
                        default: re(&p.default),
                        unit: p.unit.clone(),
                        span: p.span,
                        description: p.description.clone(),
                    }
                })
                .collect(),
            elements: self
                .elements
                .iter()
                .map(|e| Element {
                    name: e.name.clone(),
                    kind: e.kind,
                    law: law(&e.law),
                    bonds: e.bonds.clone(),
                    initial: e.initial.as_ref().map(&re),
                    span: e.span,
                    description: e.description.clone(),
                })
                .collect(),
            bonds,
            signals: signal_order
                .iter()
                .map(|&i| {
                    let s = &self.signals[i];
                    Signal {
                        name: s.name.clone(),
                        expr: re(&s.expr),
                        span: s.span,
                    }
                })
                .collect(),
            integrators: self
                .integrators
                .iter()
                .map(|i| Integrator {
                    name: i.name.clone(),
                    rate: re(&i.rate),
                    initial: re(&i.initial),
                    span: i.span,
                })
                .collect(),
            outputs: self
                .resolved_outputs
                .iter()
                .map(|o| Output {
                    name: o.name.clone(),
                    expr: re(&o.expr),
                    span: o.span,
                    description: o.description.clone(),
                })
                .collect(),
            groups,
            tables: self.tables.clone(),
            initial_equilibrium: self.initial_equilibrium.is_some(),
            units_warn: self.units_warn,
        };
        Some(graph)
    }

    /// Parameters in dependency order (a default refers only to earlier ones).
    pub(super) fn order_params(&mut self) -> Option<Vec<ParamId>> {
        let deps: Vec<Vec<usize>> = self
            .params
            .iter()
            .map(|p| {
                let mut d = Vec::new();
                p.default.for_each_leaf(&mut |q| {
                    if let Quantity::Param(x) = q {
                        d.push(x.0);
                    }
                });
                d
            })
            .collect();
        match topo_order(&deps) {
            Ok(o) => Some(o.into_iter().map(ParamId).collect()),
            Err(cycle) => {
                self.cycle_error("parameter", &cycle, |s, i| {
                    (s.params[i].name.clone(), s.params[i].span)
                });
                None
            }
        }
    }

    pub(super) fn order_signals(&mut self) -> Option<Vec<SignalId>> {
        let deps: Vec<Vec<usize>> = self
            .signals
            .iter()
            .map(|s| {
                let mut d = Vec::new();
                s.expr.for_each_leaf(&mut |q| {
                    if let Quantity::Signal(x) = q {
                        d.push(x.0);
                    }
                });
                d
            })
            .collect();
        match topo_order(&deps) {
            Ok(o) => Some(o.into_iter().map(SignalId).collect()),
            Err(cycle) => {
                self.cycle_error("signal", &cycle, |s, i| {
                    (s.signals[i].name.clone(), s.signals[i].span)
                });
                None
            }
        }
    }

    pub(super) fn cycle_error(
        &mut self,
        what: &str,
        cycle: &[usize],
        info: impl Fn(&Self, usize) -> (String, Span),
    ) {
        let (first, span) = info(self, cycle[0]);
        let mut names: Vec<String> = cycle.iter().map(|&i| info(self, i).0).collect();
        names.push(first.clone());
        let mut d = if cycle.len() == 1 {
            Diagnostic::error(
                format!("{what} `{first}` depends on itself"),
                span,
                "refers to itself",
            )
        } else {
            Diagnostic::error(
                format!("{what}s depend on each other in a cycle"),
                span,
                format!("`{first}` is in the cycle"),
            )
        };
        for &i in &cycle[1..] {
            let (n, s) = info(self, i);
            d = d.with_label(s, format!("`{n}`"));
        }
        d = d.with_note(format!("cycle: {}", names.join(" -> ")));
        self.error(d);
    }

    pub(super) fn flatten_groups(&mut self) -> Vec<Group> {
        let mut out = Vec::new();
        for g in 0..self.groups.len() {
            let mut elements = Vec::new();
            let mut seen_groups = HashSet::new();
            let mut stack = vec![g];
            let mut cyclic = false;
            while let Some(x) = stack.pop() {
                if !seen_groups.insert(x) {
                    if x == g {
                        cyclic = true;
                    }
                    continue;
                }
                for (m, _) in &self.groups[x].members {
                    match m {
                        Member::Element(e) => elements.push(*e),
                        Member::Group(y) => stack.push(*y),
                        Member::Scope(s) => {
                            let prefix = &self.scopes[*s].prefix;
                            elements.extend(
                                ElementId::all(self.elements.len()).filter(|&e| {
                                    self.elements[e].name.starts_with(prefix.as_str())
                                }),
                            );
                        }
                    }
                }
            }
            if cyclic {
                let sp = self.groups[g].span;
                let d = Diagnostic::error(
                    format!("group `{}` contains itself", self.groups[g].name),
                    sp,
                    "through the groups it lists",
                );
                self.once(sp, "group", d);
            }
            let mut unique = HashSet::new();
            elements.retain(|e| unique.insert(*e));
            out.push(Group {
                name: self.groups[g].name.clone(),
                elements,
                span: self.groups[g].span,
            });
        }
        out
    }
}

/// Topological order of nodes whose dependencies are `deps[i]` (each dependency comes
/// before its dependants), or one cycle in dependency order. Iterative, so deep chains
/// do not exhaust the stack.
pub(super) fn topo_order(deps: &[Vec<usize>]) -> Result<Vec<usize>, Vec<usize>> {
    // 0 unvisited, 1 on the stack, 2 done
    let mut state = vec![0u8; deps.len()];
    let mut order = Vec::with_capacity(deps.len());
    for root in 0..deps.len() {
        if state[root] != 0 {
            continue;
        }
        let mut stack: Vec<(usize, usize)> = vec![(root, 0)];
        state[root] = 1;
        while let Some(&mut (node, ref mut next)) = stack.last_mut() {
            if let Some(&d) = deps[node].get(*next) {
                *next += 1;
                match state[d] {
                    0 => {
                        state[d] = 1;
                        stack.push((d, 0));
                    }
                    1 => {
                        let pos = stack.iter().position(|(n, _)| *n == d).unwrap_or(0);
                        return Err(stack[pos..].iter().map(|(n, _)| *n).collect());
                    }
                    _ => {}
                }
            } else {
                state[node] = 2;
                order.push(node);
                stack.pop();
            }
        }
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::topo_order;

    #[test]
    fn topo_orders_and_finds_cycles() {
        let deps = vec![vec![1], vec![2], vec![]];
        assert_eq!(topo_order(&deps).unwrap(), vec![2, 1, 0]);
        let cyc = vec![vec![1], vec![2], vec![0]];
        let c = topo_order(&cyc).unwrap_err();
        assert_eq!(c.len(), 3);
        assert_eq!(topo_order(&[vec![0]]).unwrap_err(), vec![0]);
    }
}
