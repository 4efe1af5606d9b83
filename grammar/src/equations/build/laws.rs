//! Equation building, laws: one defining expression per variable (element laws, junction sums,
//! 2-port relations, signals, outputs).

use super::*;

impl<'g> Builder<'g> {
    pub(super) fn new_var(&mut self, base: &str, kind: VarKind) -> VarId {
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
        VarId(self.vars.len() - 1)
    }

    pub(super) fn define(&mut self, v: VarId, expr: IrExpr, origin: Origin) {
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

    pub(super) fn intern_constant(&mut self, expr: IrExpr, name: &str) -> ConstId {
        if let Some(i) = self.constants.iter().position(|c| c.expr == expr) {
            return ConstId(i);
        }
        let clean = sanitize(&format!("c_{name}"));
        let mut name = clean.clone();
        let mut k = 2;
        // Distinct from every constant, variable and parameter: the listing shows them
        // side by side (the truck has a parameter `c_m`).
        let taken = |n: &str| {
            self.constants.iter().any(|c| c.name == n)
                || self.names.contains(n)
                || self
                    .g
                    .params
                    .iter()
                    .any(|p| p.name == n || sanitize(&p.name) == n)
        };
        while taken(&name) {
            name = format!("{clean}_{k}");
            k += 1;
        }
        self.constants.push(ConstDef { name, expr });
        ConstId(self.constants.len() - 1)
    }

    /// The state of `integral(...)` number `i`: after every storage element's.
    pub(super) fn integral_state(&self, i: IntegratorId) -> StateId {
        StateId(self.n_storage + i.0)
    }

    /// Whether port `k` of `el` has the element's standard orientation: into a passive
    /// 1-port and into port 1 of a 2-port, out of a source and out of port 2.
    pub(super) fn standard(&self, el: ElementId, k: usize) -> bool {
        let e = &self.g.elements[el];
        let bond = &self.g.bonds[e.bonds[k]];
        let outward = e.kind.is_source() || (e.kind.is_two_port() && k == 1);
        if outward {
            bond.from == el
        } else {
            bond.to == el
        }
    }

    pub(super) fn port_effort(&self, el: ElementId, k: usize) -> IrExpr {
        let v = var(self.bond_vars[self.g.elements[el].bonds[k]].effort);
        if self.standard(el, k) {
            v
        } else {
            negate(v)
        }
    }

    pub(super) fn port_flow(&self, el: ElementId, k: usize) -> IrExpr {
        var(self.bond_vars[self.g.elements[el].bonds[k]].flow)
    }

    pub(super) fn set_port_effort(&mut self, el: ElementId, k: usize, expr: IrExpr) {
        let expr = if self.standard(el, k) {
            expr
        } else {
            negate(expr)
        };
        let v = self.bond_vars[self.g.elements[el].bonds[k]].effort;
        self.define(v, expr, origin_of(self.g, el));
    }

    pub(super) fn set_port_flow(&mut self, el: ElementId, k: usize, expr: IrExpr) {
        let v = self.bond_vars[self.g.elements[el].bonds[k]].flow;
        self.define(v, expr, origin_of(self.g, el));
    }

    /// Maps a graph expression; `ctx` is the element whose own port variables and state
    /// `OwnEffort`, `OwnFlow` and `OwnState` denote.
    pub(super) fn map(&mut self, e: &GExpr, ctx: Option<ElementId>) -> IrExpr {
        let mut bad = Vec::new();
        let out = e.map_leaves(&mut |q: &Quantity| -> IrExpr {
            match *q {
                Quantity::Time => Expr::Leaf(Leaf::Time),
                Quantity::Param(i) => Expr::Leaf(Leaf::Param(i)),
                Quantity::Signal(s) => var(self.signal_vars[s.0]),
                Quantity::Effort(b) => var(self.bond_vars[b].effort),
                Quantity::Flow(b) => var(self.bond_vars[b].flow),
                Quantity::State(el) => match self.state_of.get(el.0).copied().flatten() {
                    Some(s) => Expr::Leaf(Leaf::State(s)),
                    None => {
                        bad.push(format!("the state of `{}`", self.g.elements[el].name));
                        Expr::Num(f64::NAN)
                    }
                },
                Quantity::Integral(i) => Expr::Leaf(Leaf::State(self.integral_state(i))),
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
    pub(super) fn law_value(&mut self, el: ElementId, role: &str) -> Option<IrExpr> {
        let e = &self.g.elements[el];
        let Law::Linear(v) = &e.law else { return None };
        let v = self.map(v, Some(el));
        Some(self.hoisted(v, &format!("{}_{role}", e.name)))
    }

    pub(super) fn hoisted(&mut self, v: IrExpr, name: &str) -> IrExpr {
        if parameter_only(&v) && !matches!(v, Expr::Leaf(_)) {
            Expr::Leaf(Leaf::Const(self.intern_constant(v, name)))
        } else {
            v
        }
    }

    /// The law's output expression: the linear value or the nonlinear expression.
    pub(super) fn source_value(&mut self, el: ElementId) -> IrExpr {
        match &self.g.elements[el].law {
            Law::Linear(_) => self.law_value(el, "value").unwrap(),
            Law::Equation { expr, .. } => self.map(expr, Some(el)),
            Law::None => Expr::Num(0.0),
        }
    }

    /// The modulus of a 2-port: a constant, a leaf, or (modulated) a temporary computed
    /// once and read by both port relations.
    pub(super) fn modulus(&mut self, el: ElementId, letter: &str) -> IrExpr {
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

    pub(super) fn element(&mut self, el: ElementId, states: &mut [StateDef]) {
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
                let inward = |b: BondId| g.bonds[b].to == el;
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

pub(super) fn linear_reads_vars(e: &IrExpr) -> bool {
    let mut r = false;
    e.for_each_leaf(&mut |l| r |= matches!(l, Leaf::Var(_) | Leaf::State(_) | Leaf::Time));
    r
}
