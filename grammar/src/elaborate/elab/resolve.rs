//! Elaboration phase, resolve: every expression to `Quantity` leaves, and what each kind of expression
//! may read.

use super::*;

impl El<'_> {
    pub(super) fn resolve_all(&mut self) {
        for i in 0..self.params.len() {
            match std::mem::replace(&mut self.params[i].src, Src::Missing) {
                Src::Ast(e, sc) => {
                    let mut ctx = self.ctx(Place::Static, &self.params[i].name.clone());
                    let g = self.resolve(&e, sc, &mut ctx);
                    self.static_check(&g, e.span, "a parameter's default");
                    self.params[i].default = g;
                }
                Src::Built(g) => self.params[i].default = g,
                Src::Missing => {}
            }
        }
        for i in 0..self.signals.len() {
            if let Src::Ast(e, sc) = std::mem::replace(&mut self.signals[i].src, Src::Missing) {
                let mut ctx = self.ctx(Place::Signal, &self.signals[i].name.clone());
                if matches!(&e.kind, ast::ExprKind::Call(f, _) if f.name == "integral") {
                    ctx.integral_name = Some(self.signals[i].name.clone());
                }
                self.signals[i].expr = self.resolve(&e, sc, &mut ctx);
            }
        }
        for i in ElementId::all(self.elements.len()) {
            self.resolve_law(i);
        }
        let mut resolved_outputs = Vec::new();
        for i in 0..self.outputs.len() {
            let (name, (expr, scope), span, description) = {
                let o = &self.outputs[i];
                (o.name.clone(), o.src.clone(), o.span, o.description.clone())
            };
            let mut ctx = self.ctx(Place::Signal, &name);
            let expr = self.resolve(&expr, scope, &mut ctx);
            resolved_outputs.push(Output {
                name,
                expr,
                span,
                description,
            });
        }
        self.resolved_outputs = resolved_outputs;
        let inits = std::mem::take(&mut self.inits);
        for init in &inits {
            self.resolve_init(init);
        }
        for g in 0..self.groups.len() {
            let pending = std::mem::take(&mut self.groups[g].pending);
            for (p, sc) in pending {
                let Some((ent, used)) = self.walk(&p, sc, false) else {
                    continue;
                };
                let m = match ent {
                    _ if used < p.segments.len() => None,
                    Entity::Element(e) => Some(Member::Element(e)),
                    Entity::Group(x) => Some(Member::Group(x)),
                    Entity::Scope(s) => Some(Member::Scope(s)),
                    _ => None,
                };
                match m {
                    Some(m) => self.groups[g].members.push((m, p.span)),
                    None => self.error(Diagnostic::error(
                        "a group lists elements, groups or submodel instances",
                        p.span,
                        format!(
                            "this is {}",
                            if used < p.segments.len() {
                                "not a name of one"
                            } else {
                                ent.what()
                            }
                        ),
                    )),
                }
            }
        }
    }

    pub(super) fn ctx(&self, place: Place, owner: &str) -> Ctx {
        Ctx {
            place,
            integral_name: None,
            owner: owner.to_string(),
            count: 0,
        }
    }

    pub(super) fn resolve_init(&mut self, init: &PInit) {
        let Some((ent, used)) = self.walk(&init.target, init.scope, false) else {
            return;
        };
        let rest = &init.target.segments[used..];
        let el = match (ent, rest) {
            (Entity::Element(e), [Segment::Name(n)]) if n.indices.is_empty() => {
                let k = self.elements[e].kind;
                let var = n.ident.name.as_str();
                if (k == ElementKind::I && var == "p") || (k == ElementKind::C && var == "q") {
                    Some(e)
                } else {
                    None
                }
            }
            _ => None,
        };
        let Some(e) = el else {
            self.error(
                Diagnostic::error("`init` sets the state of an I (`name.p`) or a C (`name.q`)", init.target.span, "not a state")
                    .with_note("the initial value of an integral is its second argument: `integral(rate, initial)`"),
            );
            return;
        };
        let mut ctx = self.ctx(Place::Static, &self.elements[e].name.clone());
        let g = self.resolve(&init.expr, init.scope, &mut ctx);
        self.static_check(&g, init.expr.span, "an initial value");
        if let Some(prev) = self.elements[e].initial_span {
            self.once(
                init.span,
                "init",
                Diagnostic::error(
                    format!("`{}` is initialised twice", self.elements[e].name),
                    init.span,
                    "again here",
                )
                .with_label(prev, "first here"),
            );
            return;
        }
        self.elements[e].initial = Some(g);
        self.elements[e].initial_span = Some(init.span);
    }

    pub(super) fn resolve_law(&mut self, i: ElementId) {
        // A built law (beam expansion) is moved over as it is (taking `src` out once,
        // so the law is not lost to a second replace).
        let (law, sc) = match std::mem::replace(&mut self.elements[i].src, LawSrc::Built(Law::None))
        {
            LawSrc::Ast(law, sc) => (law, sc),
            LawSrc::Built(l) => {
                self.elements[i].law = l;
                return;
            }
        };
        let kind = self.elements[i].kind;
        let name = self.elements[i].name.clone();
        let span = self.elements[i].law_span;
        let short = name.rsplit('.').next().unwrap_or(&name).to_string();
        match law {
            LawSyntax::None => {
                if !kind.is_junction() {
                    self.once(
                        span,
                        "law",
                        Diagnostic::error(
                            format!("{} `{name}` needs a value", kind.keyword()),
                            span,
                            "no law",
                        )
                        .with_note(format!("for example `{} {short} = 1;`", kind.keyword())),
                    );
                }
            }
            LawSyntax::Linear(e) => {
                if kind.is_junction() {
                    self.once(
                        span,
                        "law",
                        Diagnostic::error("a junction has no law", e.span, "remove this"),
                    );
                    return;
                }
                let mut ctx = self.ctx(Place::Value, &name);
                let g = self.resolve(&e, sc, &mut ctx);
                self.value_check(kind, &name, &g, e.span);
                self.elements[i].law = Law::Linear(g);
            }
            LawSyntax::Equation { output, expr } => {
                if !matches!(kind, ElementKind::R | ElementKind::C | ElementKind::I) {
                    self.once(
                        span,
                        "law",
                        Diagnostic::error(
                            format!(
                                "{} {} takes its value after `=`, not a law `: {} = ...`",
                                article(kind),
                                kind.keyword(),
                                output.name
                            ),
                            output.span,
                            "only R, C and I have nonlinear laws",
                        )
                        .with_note(format!(
                            "a value that depends on signals belongs to a modulated element: {}",
                            match kind {
                                ElementKind::Se | ElementKind::MSe => "`MSe name = ...`",
                                ElementKind::Sf | ElementKind::MSf => "`MSf name = ...`",
                                ElementKind::TF | ElementKind::MTF => "`MTF name = ...`",
                                _ => "`MGY name = ...`",
                            }
                        )),
                    );
                    return;
                }
                let out = match (kind, output.name.as_str()) {
                    (ElementKind::R | ElementKind::C, "e") => Some(PortVariable::Effort),
                    (ElementKind::R | ElementKind::I, "f") => Some(PortVariable::Flow),
                    _ => None,
                };
                let Some(out) = out else {
                    let hint = match kind {
                        ElementKind::C => "a C law gives its effort: `C name: e = f(q, ...)`",
                        ElementKind::I => "an I law gives its flow: `I name: f = f(p, ...)`",
                        _ => "an R law gives `e = f(f, ...)` or `f = g(e, ...)`",
                    };
                    self.once(
                        output.span,
                        "law",
                        Diagnostic::error(
                            format!(
                                "{} `{name}` cannot define `{}`",
                                kind.keyword(),
                                output.name
                            ),
                            output.span,
                            "not allowed here",
                        )
                        .with_note(hint),
                    );
                    return;
                };
                let mut ctx = self.ctx(Place::Law(kind), &name);
                let g = self.resolve(&expr, sc, &mut ctx);
                let mut reads_output = false;
                g.for_each_leaf(&mut |q| {
                    if (out == PortVariable::Effort && *q == Quantity::OwnEffort(0))
                        || (out == PortVariable::Flow && *q == Quantity::OwnFlow(0))
                    {
                        reads_output = true;
                    }
                });
                if reads_output {
                    self.once(
                        expr.span,
                        "law",
                        Diagnostic::error(
                            format!("the law of `{name}` defines `{0}` and cannot read `{0}`", output.name),
                            expr.span,
                            "reads its own output",
                        )
                        .with_note("write the law in explicit form: output = expression of the other variables"),
                    );
                }
                self.elements[i].law = Law::Equation {
                    output: out,
                    expr: g,
                };
            }
        }
    }

    /// Resolves an expression; on errors reports them and stands in 0.
    pub(super) fn resolve(&mut self, e: &ast::Expr, scope: ScopeId, ctx: &mut Ctx) -> GExpr {
        use ast::ExprKind as K;
        match &e.kind {
            K::Num(v) => Expr::Num(*v),
            K::Neg(a) => Expr::Neg(Box::new(self.resolve(a, scope, ctx))),
            K::Not(a) => Expr::Not(Box::new(self.resolve(a, scope, ctx))),
            K::Bin(op, a, b) => {
                let x = self.resolve(a, scope, ctx);
                let y = self.resolve(b, scope, ctx);
                Expr::bin(*op, x, y)
            }
            K::Call(f, args) => self.resolve_call(f, args, e.span, scope, ctx),
            K::Path(p) => self.resolve_path(p, scope, ctx).unwrap_or(Expr::Num(0.0)),
        }
    }

    pub(super) fn resolve_call(
        &mut self,
        f: &ast::Ident,
        args: &[ast::Expr],
        span: Span,
        scope: ScopeId,
        ctx: &mut Ctx,
    ) -> GExpr {
        let zero = Expr::Num(0.0);
        match f.name.as_str() {
            "if" => {
                if args.len() != 3 {
                    self.once(
                        f.span,
                        "arity",
                        Diagnostic::error(
                            format!("`if` takes 3 arguments, found {}", args.len()),
                            f.span,
                            "if(condition, then, else)",
                        ),
                    );
                    return zero;
                }
                let c = self.resolve(&args[0], scope, ctx);
                let a = self.resolve(&args[1], scope, ctx);
                let b = self.resolve(&args[2], scope, ctx);
                return Expr::If(Box::new(c), Box::new(a), Box::new(b));
            }
            "integral" => {
                if ctx.place != Place::Signal {
                    self.error(
                        Diagnostic::error(
                            "`integral` may only appear in a signal or an output",
                            f.span,
                            "not allowed here",
                        )
                        .with_note("define `signal x = integral(rate, initial);` and use `x` here"),
                    );
                    return zero;
                }
                if args.len() != 2 {
                    self.once(
                        f.span,
                        "arity",
                        Diagnostic::error(
                            format!("`integral` takes 2 arguments, found {}", args.len()),
                            f.span,
                            "integral(rate, initial)",
                        ),
                    );
                    return zero;
                }
                let name = ctx.integral_name.take().unwrap_or_else(|| {
                    ctx.count += 1;
                    format!("{}#{}", ctx.owner, ctx.count)
                });
                let rate = self.resolve(&args[0], scope, ctx);
                let mut ictx = self.ctx(Place::Static, &name);
                let initial = self.resolve(&args[1], scope, &mut ictx);
                self.static_check(&initial, args[1].span, "the initial value of an integral");
                let id = IntegratorId(self.integrators.len());
                self.integrators.push(Integrator {
                    name,
                    rate,
                    initial,
                    span,
                });
                return Expr::Leaf(Quantity::Integral(id));
            }
            _ => {}
        }
        if let Some(func) = Func::from_name(&f.name) {
            if func.arity() != args.len() {
                self.arity_error(func, f.span, args.len());
                return zero;
            }
            let a = args.iter().map(|a| self.resolve(a, scope, ctx)).collect();
            return Expr::Call(func, a);
        }
        match self.lookup(scope, &f.name).map(|d| d.entity) {
            Some(Entity::Table(t)) => {
                if args.len() != 1 {
                    self.once(
                        f.span,
                        "arity",
                        Diagnostic::error(
                            format!("table `{}` takes 1 argument, found {}", f.name, args.len()),
                            f.span,
                            format!("called with {}", args.len()),
                        ),
                    );
                    return zero;
                }
                let a = self.resolve(&args[0], scope, ctx);
                Expr::Table(t, Box::new(a))
            }
            Some(other) => {
                self.error(Diagnostic::error(
                    format!(
                        "`{}` is {}, not a function or a table",
                        f.name,
                        other.what()
                    ),
                    f.span,
                    "called here",
                ));
                zero
            }
            None => {
                let mut cands: Vec<String> =
                    Func::ALL.iter().map(|f| f.name().to_string()).collect();
                cands.push("if".into());
                cands.push("integral".into());
                for n in self.visible(scope) {
                    if matches!(
                        self.lookup(scope, &n).map(|d| d.entity),
                        Some(Entity::Table(_))
                    ) {
                        cands.push(n);
                    }
                }
                let mut d = Diagnostic::error(
                    format!("unknown function `{}`", f.name),
                    f.span,
                    "not a function or table",
                );
                if let Some(s) = did_you_mean(&f.name, cands.iter().map(String::as_str)) {
                    d = d.with_note(s);
                }
                self.once(f.span, "unknown", d);
                zero
            }
        }
    }

    pub(super) fn resolve_path(
        &mut self,
        p: &ast::Path,
        scope: ScopeId,
        ctx: &mut Ctx,
    ) -> Option<GExpr> {
        // The element's own variables, then declared names, then time.
        if let [Segment::Name(n)] = p.segments.as_slice() {
            if n.indices.is_empty() {
                if let Place::Law(kind) = ctx.place {
                    if let Some(q) = own_variable(kind, &n.ident.name) {
                        return Some(Expr::Leaf(q));
                    }
                }
                if n.ident.name == "t" && self.lookup(scope, "t").is_none() {
                    return Some(Expr::Leaf(Quantity::Time));
                }
            }
        }
        let (ent, used) = self.walk(p, scope, false)?;
        let rest = &p.segments[used..];
        let var = match rest {
            [] => None,
            [Segment::Name(n)] if n.indices.is_empty() => Some((n.ident.name.as_str(), n.span)),
            [s, ..] => {
                self.error(Diagnostic::error(
                    format!("{} has no member here", ent.what()),
                    s.span(),
                    "unexpected",
                ));
                return None;
            }
        };
        match (ent, var) {
            (Entity::Const(v), None) => Some(Expr::Num(v)),
            (Entity::Param(id), None) => {
                self.params[id].used = true;
                Some(Expr::Leaf(Quantity::Param(id)))
            }
            (Entity::Signal(id), None) => Some(Expr::Leaf(Quantity::Signal(id))),
            (Entity::Bond(b), Some(("e", _))) => Some(Expr::Leaf(Quantity::Effort(b))),
            (Entity::Bond(b), Some(("f", _))) => Some(Expr::Leaf(Quantity::Flow(b))),
            (Entity::Element(el), Some((v, vs))) => self.element_variable(el, v, vs),
            (Entity::Table(_), None) => {
                self.error(Diagnostic::error(
                    "a table is called like a function",
                    p.span,
                    "write `name(x)`",
                ));
                None
            }
            (Entity::Element(el), None) => {
                let k = self.elements[el].kind;
                let hint = match k {
                    ElementKind::I => "`.p` (momentum), `.e` or `.f`",
                    ElementKind::C => "`.q` (displacement), `.e` or `.f`",
                    ElementKind::Zero => "`.e` (the common effort)",
                    ElementKind::One => "`.f` (the common flow)",
                    _ if k.is_two_port() => "`.e1`, `.f1`, `.e2` or `.f2`",
                    _ => "`.e` or `.f`",
                };
                self.error(Diagnostic::error(
                    format!("`{}` is an element, not a value", self.elements[el].name),
                    p.span,
                    format!("use {hint}"),
                ));
                None
            }
            (ent, v) => {
                let msg = match v {
                    Some((v, _)) => format!("{} has no `.{v}`", ent.what()),
                    None => format!("{} is not a value", ent.what()),
                };
                let mut d = Diagnostic::error(msg, p.span, "here");
                if matches!(ent, Entity::Bond(_)) {
                    d = d.with_note("a bond has `.e` and `.f`");
                }
                self.error(d);
                None
            }
        }
    }

    pub(super) fn element_variable(&mut self, el: ElementId, v: &str, span: Span) -> Option<GExpr> {
        let e = &self.elements[el];
        let kind = e.kind;
        let name = e.name.clone();
        let bond = |i: usize| e.bonds.get(i).copied();
        let q = match (kind, v) {
            (ElementKind::I, "p") | (ElementKind::C, "q") => Some(Quantity::State(el)),
            (ElementKind::Zero, "e") | (ElementKind::One, "f") => {
                let Some(b) = bond(0) else {
                    self.error(Diagnostic::error(
                        format!("junction `{name}` has no bonds, so no `.{v}`"),
                        span,
                        "unconnected junction",
                    ));
                    return None;
                };
                Some(if v == "e" {
                    Quantity::Effort(b)
                } else {
                    Quantity::Flow(b)
                })
            }
            (ElementKind::Zero, "f") | (ElementKind::One, "e") => {
                let d = Diagnostic::error(
                    format!(
                        "a {}-junction has one {} but a different {} on every bond",
                        kind.keyword(),
                        if kind == ElementKind::Zero {
                            "effort"
                        } else {
                            "flow"
                        },
                        if kind == ElementKind::Zero {
                            "flow"
                        } else {
                            "effort"
                        }
                    ),
                    span,
                    format!("`{name}.{v}` is ambiguous"),
                )
                .with_note(format!("name the bond (`b: {name} -> x;`) and use `b.{v}`"));
                self.error(d);
                return None;
            }
            (_, "e" | "f") if !kind.is_junction() && !kind.is_two_port() => {
                let b = bond(0)?; // a missing bond is reported by the bond count check
                Some(if v == "e" {
                    Quantity::Effort(b)
                } else {
                    Quantity::Flow(b)
                })
            }
            (_, "e1" | "f1" | "e2" | "f2") if kind.is_two_port() => {
                let b = bond(if v.ends_with('1') { 0 } else { 1 })?;
                Some(if v.starts_with('e') {
                    Quantity::Effort(b)
                } else {
                    Quantity::Flow(b)
                })
            }
            _ => None,
        };
        match q {
            Some(q) => Some(Expr::Leaf(q)),
            None => {
                let hint = match kind {
                    ElementKind::I => "`.p`, `.e`, `.f`",
                    ElementKind::C => "`.q`, `.e`, `.f`",
                    ElementKind::Zero => "`.e`",
                    ElementKind::One => "`.f`",
                    _ if kind.is_two_port() => "`.e1`, `.f1`, `.e2`, `.f2`",
                    _ => "`.e`, `.f`",
                };
                self.error(Diagnostic::error(
                    format!("{} `{name}` has no `.{v}`", kind.keyword()),
                    span,
                    format!("it has {hint}"),
                ));
                None
            }
        }
    }

    /// What an expression reads beyond parameters: the first dynamic quantity (state,
    /// bond variable, integral), found through signals, and whether it reads time.
    pub(super) fn classify(&self, e: &GExpr) -> (Option<String>, bool) {
        let mut dynamic = None;
        let mut time = false;
        let mut queue: Vec<(SignalId, Option<String>)> = Vec::new();
        self.scan(e, None, &mut queue, &mut dynamic, &mut time);
        let mut visited = HashSet::new();
        while let Some((s, _)) = queue.pop() {
            if visited.insert(s) {
                let via = Some(self.signals[s].name.clone());
                self.scan(
                    &self.signals[s].expr,
                    via,
                    &mut queue,
                    &mut dynamic,
                    &mut time,
                );
            }
        }
        (dynamic, time)
    }

    pub(super) fn scan(
        &self,
        e: &GExpr,
        via: Option<String>,
        queue: &mut Vec<(SignalId, Option<String>)>,
        dynamic: &mut Option<String>,
        time: &mut bool,
    ) {
        let through = via
            .map(|v| format!(" (through signal `{v}`)"))
            .unwrap_or_default();
        e.for_each_leaf(&mut |q| {
            let found = match q {
                Quantity::Time => {
                    *time = true;
                    None
                }
                Quantity::Signal(s) => {
                    queue.push((*s, None));
                    None
                }
                Quantity::State(el) => Some(format!("the state of `{}`", self.elements[*el].name)),
                Quantity::Effort(b) | Quantity::Flow(b) => {
                    let b = &self.bonds[*b];
                    Some(format!(
                        "the bond {} -> {}",
                        self.elements[b.from].name, self.elements[b.to].name
                    ))
                }
                Quantity::Integral(i) => {
                    Some(format!("the integral `{}`", self.integrators[*i].name))
                }
                _ => None,
            };
            if let (Some(f), None) = (found, dynamic.as_ref()) {
                *dynamic = Some(format!("{f}{through}"));
            }
        });
    }

    /// Parameter defaults and initial values read only parameters and constants.
    pub(super) fn static_check(&mut self, g: &GExpr, span: Span, what: &str) {
        let mut bad: Option<&'static str> = None;
        g.for_each_leaf(&mut |q| match q {
            Quantity::Param(_) => {}
            Quantity::Time => {
                bad.get_or_insert("time `t`");
            }
            Quantity::Signal(_) => {
                bad.get_or_insert("a signal");
            }
            _ => {
                bad.get_or_insert("a state or bond variable");
            }
        });
        if let Some(b) = bad {
            self.once(
                span,
                "static",
                Diagnostic::error(format!("{what} may use only parameters and constants, but this reads {b}"), span, "not a parameter expression")
                    .with_note("parameters are fixed before the simulation starts; use an `input` to pass a signal into a submodel"),
            );
        }
    }

    /// The value of a linear element: constant for non-modulated kinds.
    pub(super) fn value_check(&mut self, kind: ElementKind, name: &str, g: &GExpr, span: Span) {
        if matches!(
            kind,
            ElementKind::MSe | ElementKind::MSf | ElementKind::MTF | ElementKind::MGY
        ) {
            return;
        }
        let (dynamic, time) = self.classify(g);
        let modulated = match kind {
            ElementKind::Se => Some("MSe"),
            ElementKind::Sf => Some("MSf"),
            ElementKind::TF => Some("MTF"),
            ElementKind::GY => Some("MGY"),
            _ => None,
        };
        let time_ok = kind.is_source();
        let reason = match (&dynamic, time && !time_ok) {
            (Some(d), _) => d.clone(),
            (None, true) => "time `t`".to_string(),
            (None, false) => return,
        };
        let short = name.rsplit('.').next().unwrap_or(name);
        let d = match modulated {
            Some(m) => Diagnostic::error(
                format!(
                    "the value of {} `{name}` reads {reason}: use {m}",
                    kind.keyword()
                ),
                span,
                format!(
                    "{} {} value may use only parameters{}",
                    article(kind),
                    kind.keyword(),
                    if time_ok { " and time" } else { "" }
                ),
            )
            .with_note(format!(
                "write `{m} {short} = ...;` for a modulated {}",
                kind.keyword()
            )),
            None => Diagnostic::error(
                format!("the value of {} `{name}` reads {reason}", kind.keyword()),
                span,
                "a linear law's value may use only parameters",
            )
            .with_note(format!(
                "write a nonlinear law instead, e.g. `{} {short}: {} = ...;`",
                kind.keyword(),
                if kind == ElementKind::I { "f" } else { "e" }
            )),
        };
        self.once(span, "value", d);
    }
}
