//! Elaboration phase, declare: walk the statements, evaluate `const`s and loop bounds, unroll loops,
//! instantiate submodels and beams, load tables, name every declared thing.

use super::*;

impl El<'_> {
    /// What the comments around the statement at `span` say of what it declares.
    fn description(&mut self, span: Span) -> Option<String> {
        let sources = &self.sources;
        self.descriptions
            .entry(span)
            .or_insert_with(|| {
                crate::parse::comments::doc_comment(
                    &sources.get(span.file).text,
                    span.start as usize,
                    span.end as usize,
                )
            })
            .clone()
    }

    /// Declares `name` in the scope that `scope` declares into. Returns the full
    /// hierarchical name, or None for a duplicate (reported).
    pub fn declare(
        &mut self,
        scope: ScopeId,
        name: &str,
        entity: Entity,
        span: Span,
    ) -> Option<String> {
        let target = self.scopes[scope].declare_into;
        // Only values can shadow: an element or group named `t` is no value, and
        // using it as one is reported where it is used.
        let is_value = matches!(
            entity,
            Entity::Param(_) | Entity::Signal(_) | Entity::Const(_) | Entity::Table(_)
        );
        if is_value && self.shadows_builtin(name, span) {
            return None;
        }
        if let Some(prev) = self.scopes[target].names.get(name) {
            let prev = prev.span;
            let full = format!("{}{}", self.scopes[target].prefix, name);
            self.once(
                span,
                "dup",
                Diagnostic::error(
                    format!("duplicate name `{full}`"),
                    span,
                    "declared again here",
                )
                .with_label(prev, "first declared here"),
            );
            return None;
        }
        self.scopes[target]
            .names
            .insert(name.to_string(), Decl { entity, span });
        Some(format!("{}{}", self.scopes[target].prefix, name))
    }

    /// Reports a declaration named like a built-in (`t`, `pi`, a function): it would
    /// silently change what every use of the name means.
    pub(super) fn shadows_builtin(&mut self, name: &str, span: Span) -> bool {
        let Some(meaning) = builtin_meaning(name) else {
            return false;
        };
        self.once(
            span,
            "builtin",
            Diagnostic::error(
                format!("`{name}` is {meaning}; a declaration cannot take its name"),
                span,
                "would shadow the built-in",
            )
            .with_note("choose another name"),
        );
        true
    }

    pub(super) fn prefix_of(&self, scope: ScopeId) -> String {
        self.scopes[self.scopes[scope].declare_into].prefix.clone()
    }

    /// `mass[2]`: the name with its compile-time indices evaluated.
    pub(super) fn decl_name(&mut self, n: &ast::DeclName, scope: ScopeId) -> Option<String> {
        let mut s = n.ident.name.clone();
        for ix in &n.indices {
            let v = self.const_eval(ix, scope)?;
            if !is_int(v) {
                self.error(Diagnostic::error(
                    format!("an index must be a whole number, found {v}"),
                    ix.span,
                    "not a whole number",
                ));
                return None;
            }
            s.push('[');
            s.push_str(&fmt_index(v));
            s.push(']');
        }
        Some(s)
    }

    pub(super) fn declare_const(&mut self, c: &ast::ConstDecl, scope: ScopeId) {
        // Consts of a file or of the model itself, not of loop bodies or submodels.
        let overridable = matches!(
            self.scopes[scope].kind,
            ScopeKind::Global | ScopeKind::Model
        );
        let value = match self
            .overrides
            .iter_mut()
            .find(|(n, _, _)| overridable && *n == c.name.name)
        {
            Some((_, v, used)) => {
                *used = true;
                Some(*v)
            }
            None => self.const_eval(&c.value, scope),
        };
        if let Some(v) = value.filter(|v| !v.is_finite()) {
            self.error(
                Diagnostic::error(
                    format!("const `{}` is {v}, not a finite number", c.name.name),
                    c.value.span,
                    "evaluates to a value that is not finite",
                )
                .with_note("check for 0/0, a division by zero or an overflow"),
            );
        }
        if let Some(v) = value {
            // A const in a loop body is local to the iteration.
            let target = if matches!(self.scopes[scope].kind, ScopeKind::Loop) {
                let t = self.scopes[scope].declare_into;
                self.scopes[scope].declare_into = scope;
                let r = self.declare(scope, &c.name.name, Entity::Const(v), c.name.span);
                self.scopes[scope].declare_into = t;
                r
            } else {
                self.declare(scope, &c.name.name, Entity::Const(v), c.name.span)
            };
            let _ = target;
        }
    }

    pub(super) fn declare_stmts(&mut self, stmts: &[Stmt], scope: ScopeId) {
        for s in stmts {
            if !self.spend(s.span()) {
                return;
            }
            self.declare_stmt(s, scope);
        }
    }

    pub(super) fn declare_stmt(&mut self, s: &Stmt, scope: ScopeId) {
        match s {
            Stmt::Param {
                name,
                default,
                unit,
                span,
            } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                // A parameter bound by the instance takes the bound expression (in the
                // scope of the instance statement) as its default.
                let src = match self.take_arg(scope, &n) {
                    Some((e, sc)) => Src::Ast(e, sc),
                    None => Src::Ast(default.clone(), scope),
                };
                let id = ParamId(self.params.len());
                if let Some(full) = self.declare(scope, &n, Entity::Param(id), name.span) {
                    let description = self.description(*span);
                    self.params.push(PParam {
                        name: full,
                        src,
                        default: Expr::Num(0.0),
                        unit: unit.clone(),
                        span: *span,
                        used: false,
                        description,
                    });
                }
            }
            Stmt::Input { name, span } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                let src = match self.take_arg(scope, &n) {
                    Some((e, sc)) => Src::Ast(e, sc),
                    None => {
                        let inst = self.instance_of(scope);
                        let mut d = Diagnostic::error(
                            format!("input `{n}` is not bound"),
                            *span,
                            "declared here",
                        );
                        d = match inst {
                            Some(sp) => {
                                d.with_label(sp, format!("this instance does not give `{n} = ...`"))
                            }
                            None => d.with_note(
                                "only a submodel has inputs; in the model use a `signal`",
                            ),
                        };
                        self.error(d);
                        Src::Missing
                    }
                };
                let id = SignalId(self.signals.len());
                if let Some(full) = self.declare(scope, &n, Entity::Signal(id), name.span) {
                    self.signals.push(PSignal {
                        name: full,
                        src,
                        expr: Expr::Num(0.0),
                        span: *span,
                    });
                }
            }
            Stmt::Const(c) => self.declare_const(c, scope),
            Stmt::Table {
                name,
                source,
                unit,
                span,
            } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                let full = format!("{}{}", self.prefix_of(scope), n);
                let rows = match source {
                    TableSource::File { path, span: ps } => self.load_csv(path, *ps, *span, &full),
                    TableSource::Inline(rows) => {
                        self.inline_table(rows, scope, *span, &full)
                            .map(|(xs, ys)| CsvTable {
                                xs,
                                ys,
                                header: Vec::new(),
                            })
                    }
                };
                let id = self.tables.len();
                if self
                    .declare(scope, &n, Entity::Table(id), name.span)
                    .is_some()
                {
                    let rows = rows.unwrap_or(CsvTable {
                        xs: vec![0.0],
                        ys: vec![0.0],
                        header: Vec::new(),
                    });
                    self.tables.push(Table {
                        name: full,
                        xs: rows.xs,
                        ys: rows.ys,
                        unit: unit.clone(),
                        header: rows.header,
                        span: *span,
                    });
                }
            }
            Stmt::Signal { name, expr, span } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                let id = SignalId(self.signals.len());
                if let Some(full) = self.declare(scope, &n, Entity::Signal(id), name.span) {
                    self.signals.push(PSignal {
                        name: full,
                        src: Src::Ast(expr.clone(), scope),
                        expr: Expr::Num(0.0),
                        span: *span,
                    });
                }
            }
            Stmt::Output { name, expr, span } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                let full = format!("{}{}", self.prefix_of(scope), n);
                if full == "time" {
                    // The CSV's first column is the time; a second `time` column could
                    // not be told apart (nor selected with `--columns`).
                    self.error(
                        Diagnostic::error(
                            "an output cannot be named `time`",
                            name.span,
                            "the name of the time column of the results",
                        )
                        .with_note("choose another name, e.g. `output time_s = ...;`"),
                    );
                    return;
                }
                if let Some(prev) = self.outputs.iter().find(|o| o.name == full) {
                    let prev = prev.span;
                    self.once(
                        *span,
                        "dup",
                        Diagnostic::error(
                            format!("duplicate output `{full}`"),
                            name.span,
                            "declared again here",
                        )
                        .with_label(prev, "first declared here"),
                    );
                    return;
                }
                let description = self.description(*span);
                self.outputs.push(POutput {
                    name: full,
                    src: (expr.clone(), scope),
                    span: *span,
                    description,
                });
            }
            Stmt::InitEquilibrium { span } => {
                if let Some(at) = self.instance_of(scope) {
                    self.diags.push(
                        Diagnostic::error(
                            "`init equilibrium` inside a submodel",
                            *span,
                            "the start of a run belongs to the whole model",
                        )
                        .with_label(at, "in this instance")
                        .with_note("write `init equilibrium;` in the `model` block"),
                    );
                } else if let Some(first) = self.initial_equilibrium {
                    self.diags.push(
                        Diagnostic::warning(
                            "`init equilibrium` is written twice",
                            *span,
                            "written again here",
                        )
                        .with_label(first, "first written here"),
                    );
                } else {
                    self.initial_equilibrium = Some(*span);
                }
            }
            Stmt::Units { warn, span } => {
                if let Some(at) = self.instance_of(scope) {
                    self.diags.push(
                        Diagnostic::error(
                            "`units` inside a submodel",
                            *span,
                            "the units policy belongs to the whole model",
                        )
                        .with_label(at, "in this instance")
                        .with_note("write `units warn;` in the `model` block"),
                    );
                } else {
                    self.units_warn = *warn;
                }
            }
            Stmt::Init { target, expr, span } => self.inits.push(PInit {
                target: target.clone(),
                expr: expr.clone(),
                scope,
                span: *span,
            }),
            Stmt::Group {
                name,
                members,
                span,
            } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                let id = self.groups.len();
                if let Some(full) = self.declare(scope, &n, Entity::Group(id), name.span) {
                    self.groups.push(PGroup {
                        name: full,
                        members: Vec::new(),
                        pending: members.iter().map(|m| (m.clone(), scope)).collect(),
                        span: *span,
                    });
                }
            }
            Stmt::For {
                var,
                from,
                to,
                inclusive,
                body,
                span,
            } => {
                let (Some(a), Some(b)) = (self.const_eval(from, scope), self.const_eval(to, scope))
                else {
                    return;
                };
                for (v, e) in [(a, from), (b, to)] {
                    if !is_int(v) {
                        self.error(Diagnostic::error(
                            format!("a loop bound must be a whole number, found {v}"),
                            e.span,
                            "not a whole number",
                        ));
                        return;
                    }
                }
                let (a, b) = (a as i64, if *inclusive { b as i64 } else { b as i64 - 1 });
                if b.saturating_sub(a) > BUDGET as i64 {
                    self.error(Diagnostic::error(
                        format!("the loop runs {} times", b - a + 1),
                        *span,
                        "too many iterations",
                    ));
                    return;
                }
                if self.shadows_builtin(&var.name, var.span) {
                    return;
                }
                let into = self.scopes[scope].declare_into;
                for i in a..=b {
                    if !self.spend(*span) {
                        return;
                    }
                    let ls = self.new_scope(String::new(), Some(scope), ScopeKind::Loop);
                    self.scopes[ls].declare_into = into;
                    self.scopes[ls].names.insert(
                        var.name.clone(),
                        Decl {
                            entity: Entity::Const(i as f64),
                            span: var.span,
                        },
                    );
                    self.declare_stmts(body, ls);
                }
            }
            Stmt::Beam {
                name,
                args,
                points,
                span,
            } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                self.expand_beam(&n, name.span, args, points, *span, scope);
            }
            Stmt::Element {
                kind,
                kind_span: _,
                name,
                law,
                span,
            } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                let id = ElementId(self.elements.len());
                if let Some(full) = self.declare(scope, &n, Entity::Element(id), name.span) {
                    let description = self.description(*span);
                    self.elements.push(PElement {
                        name: full,
                        kind: *kind,
                        src: LawSrc::Ast(law.clone(), scope),
                        law: Law::None,
                        attached: Vec::new(),
                        bonds: Vec::new(),
                        initial: None,
                        initial_span: None,
                        span: name.span,
                        law_span: *span,
                        description,
                    });
                }
            }
            Stmt::Instance {
                submodel,
                name,
                args,
                span,
            } => self.instantiate(submodel, name, args, *span, scope),
            Stmt::Bond { name, chain, span } => self.pending_bonds.push(PendingBond {
                name: name.clone(),
                chain: chain.clone(),
                scope,
                span: *span,
            }),
        }
    }

    /// The span of the instance statement whose body `scope` is in.
    pub(super) fn instance_of(&self, scope: ScopeId) -> Option<Span> {
        match &self.scopes[self.scopes[scope].declare_into].kind {
            ScopeKind::Instance { span, .. } => Some(*span),
            _ => None,
        }
    }

    /// Takes the instance argument bound to `name`, if any.
    pub(super) fn take_arg(&mut self, scope: ScopeId, name: &str) -> Option<(ast::Expr, ScopeId)> {
        let target = self.scopes[scope].declare_into;
        if let ScopeKind::Instance { args, .. } = &mut self.scopes[target].kind {
            if let Some(a) = args.iter_mut().find(|a| a.name == name && !a.used) {
                a.used = true;
                return Some((a.expr.clone(), a.scope));
            }
        }
        None
    }

    pub(super) fn instantiate(
        &mut self,
        submodel: &ast::Ident,
        name: &ast::DeclName,
        args: &[ast::Arg],
        span: Span,
        scope: ScopeId,
    ) {
        let Some(n) = self.decl_name(name, scope) else {
            return;
        };
        let Some(def) = self.submodels.get(&submodel.name).cloned() else {
            let mut d = Diagnostic::error(
                format!("unknown submodel `{}`", submodel.name),
                submodel.span,
                "no submodel of this name",
            );
            let names: Vec<String> = self.submodels.keys().cloned().collect();
            if let Some(s) = did_you_mean(&submodel.name, names.iter().map(String::as_str)) {
                d = d.with_note(s);
            } else {
                d = d.with_note("submodels are defined with `submodel name(ports) { ... }`, here or in an imported file");
            }
            self.once(submodel.span, "unknown-submodel", d);
            return;
        };
        if self.instance_stack.contains(&def.name.name) {
            let mut chain = self.instance_stack.clone();
            chain.push(def.name.name.clone());
            self.once(
                span,
                "recursive",
                Diagnostic::error(
                    format!("submodel `{}` contains itself", def.name.name),
                    span,
                    "instantiated inside itself",
                )
                .with_note(format!("instances: {}", chain.join(" -> "))),
            );
            return;
        }
        if self.instance_stack.len() >= MAX_INSTANCE_DEPTH {
            let outer = self.instance_stack.first().cloned().unwrap_or_default();
            self.once(
                span,
                "recursive",
                Diagnostic::error(
                    format!(
                        "submodels are nested more than {MAX_INSTANCE_DEPTH} deep: the depth \
                         limit was reached at `{}`",
                        def.name.name
                    ),
                    span,
                    format!("instance {} levels deep", MAX_INSTANCE_DEPTH + 1),
                )
                .with_note(format!(
                    "the nesting starts at `{outer}` and goes on to `{}`; flatten some levels \
                     (the chain has no cycle)",
                    self.instance_stack.last().cloned().unwrap_or_default()
                )),
            );
            return;
        }
        let mut seen_args: HashMap<&str, Span> = HashMap::new();
        for a in args {
            if let Some(prev) = seen_args.insert(&a.name.name, a.name.span) {
                self.error(
                    Diagnostic::error(
                        format!("`{}` is bound twice", a.name.name),
                        a.name.span,
                        "bound again",
                    )
                    .with_label(prev, "first bound here"),
                );
            }
        }
        let prefix = format!("{}{}.", self.prefix_of(scope), n);
        let inst = self.new_scope(
            prefix,
            Some(0),
            ScopeKind::Instance {
                submodel: def.name.name.clone(),
                ports: def.ports.clone(),
                span,
                args: args
                    .iter()
                    .map(|a| ArgBinding {
                        name: a.name.name.clone(),
                        expr: a.value.clone(),
                        scope,
                        span: a.name.span,
                        used: false,
                    })
                    .collect(),
            },
        );
        if self
            .declare(scope, &n, Entity::Scope(inst), name.span)
            .is_none()
        {
            return;
        }
        self.instance_stack.push(def.name.name.clone());
        self.declare_stmts(&def.body, inst);
        self.instance_stack.pop();
        // Arguments that bound nothing.
        let mut unbound = Vec::new();
        if let ScopeKind::Instance { args, .. } = &self.scopes[inst].kind {
            for a in args {
                if !a.used {
                    unbound.push((a.name.clone(), a.span));
                }
            }
        }
        let bindable: Vec<String> = def
            .body
            .iter()
            .filter_map(|s| match s {
                Stmt::Param { name, .. } | Stmt::Input { name, .. } => {
                    Some(name.ident.name.clone())
                }
                _ => None,
            })
            .collect();
        for (a, sp) in unbound {
            if seen_args.get(a.as_str()) != Some(&sp) {
                continue; // the duplicate binding, reported above
            }
            let mut d = Diagnostic::error(
                format!(
                    "submodel `{}` has no parameter or input `{a}`",
                    def.name.name
                ),
                sp,
                "unknown argument",
            );
            if let Some(s) = did_you_mean(&a, bindable.iter().map(String::as_str)) {
                d = d.with_note(s);
            } else if !bindable.is_empty() {
                d = d.with_note(format!("it has: {}", bindable.join(", ")));
            }
            self.error(d);
        }
        // Every port names an element of the submodel.
        for p in &def.ports {
            let ok = matches!(
                self.scopes[inst].names.get(&p.name).map(|d| d.entity),
                Some(Entity::Element(_))
            );
            if !ok {
                let names: Vec<String> = self.scopes[inst]
                    .names
                    .iter()
                    .filter(|(_, d)| matches!(d.entity, Entity::Element(_)))
                    .map(|(n, _)| n.clone())
                    .collect();
                let mut d = Diagnostic::error(
                    format!(
                        "port `{}` of submodel `{}` is not an element inside it",
                        p.name, def.name.name
                    ),
                    p.span,
                    "no element of this name in the submodel",
                );
                if let Some(s) = did_you_mean(&p.name, names.iter().map(String::as_str)) {
                    d = d.with_note(s);
                }
                self.once(p.span, "port", d);
            }
        }
    }

    pub(super) fn load_csv(
        &mut self,
        path: &str,
        path_span: Span,
        decl: Span,
        name: &str,
    ) -> Option<CsvTable> {
        let full = self.file_dir(path_span.file).join(path);
        match self
            .reader
            .read(&full, crate::elaborate::read::FileKind::Table)
        {
            Err(msg) => {
                self.once(
                    path_span,
                    "csv",
                    Diagnostic::error(
                        format!("cannot read table `{name}` from `{path}`: {msg}"),
                        path_span,
                        format!("looked for {}", full.display()),
                    )
                    .with_note("the path is relative to the file that declares the table"),
                );
                None
            }
            Ok(text) => {
                // The same CSV used by several instances is read once.
                let existing = self
                    .sources
                    .files
                    .iter()
                    .position(|f| f.path == full && f.text == text)
                    .map(|i| FileId(i as u32));
                let fid = existing.unwrap_or_else(|| self.sources.add(&full, text.clone()));
                match parse_csv(fid, &text, decl, name) {
                    Ok(t) => Some(t),
                    Err(ds) => {
                        for d in ds {
                            let sp = d.primary.span;
                            self.once(sp, "csv", d);
                        }
                        None
                    }
                }
            }
        }
    }

    pub(super) fn inline_table(
        &mut self,
        rows: &[(ast::Expr, ast::Expr)],
        scope: ScopeId,
        decl: Span,
        name: &str,
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let mut xs: Vec<f64> = Vec::new();
        let mut ys = Vec::new();
        let mut ok = true;
        for (x, y) in rows {
            let (Some(xv), Some(yv)) = (self.const_eval(x, scope), self.const_eval(y, scope))
            else {
                ok = false;
                continue;
            };
            if let Some(&px) = xs.last() {
                if xv <= px {
                    self.once(
                        x.span,
                        "table",
                        Diagnostic::error(
                            format!("table `{name}`: the first column must increase, but {xv} follows {px}"),
                            x.span,
                            "not greater than the row before",
                        ),
                    );
                    ok = false;
                    continue;
                }
            }
            xs.push(xv);
            ys.push(yv);
        }
        if xs.is_empty() && ok {
            self.once(
                decl,
                "table",
                Diagnostic::error(format!("table `{name}` has no rows"), decl, "empty table"),
            );
            ok = false;
        }
        ok.then_some((xs, ys))
    }
}

/// What a built-in name means, if `name` is one: declaring it would silently change
/// the meaning of every use (`param t` would freeze time, `table sin` would be ignored
/// in favour of the function).
fn builtin_meaning(name: &str) -> Option<String> {
    match name {
        "t" => Some("the simulation time".to_string()),
        "pi" => Some("the built-in constant π".to_string()),
        _ => crate::expr::Func::from_name(name).map(|f| {
            format!(
                "a built-in function of {} argument{}",
                f.arity(),
                if f.arity() == 1 { "" } else { "s" }
            )
        }),
    }
}
