//! The elaborator proper (see the module documentation of [`super`] for the phases).

use super::graph::*;
use super::suggest::did_you_mean;
use super::table::parse_csv;
use crate::diagnostic::{has_errors, Diagnostic, FileId, Sources, Span};
use crate::expr::{semantics, Expr, Func};
use crate::parse::ast::{self, LawSyntax, Segment, Stmt, TableSource};
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::rc::Rc;

pub(super) type ScopeId = usize;

/// Most declarations (elements, parameters, loop iterations, ...) one model may expand
/// to; stops runaway loops and exponential instance trees.
const BUDGET: usize = 500_000;
/// Deepest chain of submodel instances.
const MAX_INSTANCE_DEPTH: usize = 64;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Entity {
    Const(f64),
    Param(ParamId),
    Signal(SignalId),
    Table(TableId),
    Element(ElementId),
    Bond(BondId),
    Group(usize),
    Scope(ScopeId),
}

impl Entity {
    fn what(&self) -> &'static str {
        match self {
            Entity::Const(_) => "a constant",
            Entity::Param(_) => "a parameter",
            Entity::Signal(_) => "a signal",
            Entity::Table(_) => "a table",
            Entity::Element(_) => "an element",
            Entity::Bond(_) => "a bond",
            Entity::Group(_) => "a group",
            Entity::Scope(_) => "a submodel instance",
        }
    }
}

#[derive(Clone, Debug)]
pub(super) struct Decl {
    pub entity: Entity,
    pub span: Span,
}

pub(super) struct ArgBinding {
    pub name: String,
    pub expr: ast::Expr,
    pub scope: ScopeId,
    pub span: Span,
    pub used: bool,
}

pub(super) enum ScopeKind {
    Global,
    Model,
    Instance {
        submodel: String,
        ports: Vec<ast::Ident>,
        span: Span,
        args: Vec<ArgBinding>,
    },
    /// All its junctions are ports.
    Beam,
    Loop,
}

pub(super) struct Scope {
    /// Prefix of the hierarchical names declared here (`front.`).
    pub prefix: String,
    pub names: HashMap<String, Decl>,
    /// Where a name not found here is looked up next.
    pub parent: Option<ScopeId>,
    /// Where declarations made while in this scope go (loop scopes declare into the
    /// scope around them).
    pub declare_into: ScopeId,
    pub kind: ScopeKind,
}

pub(super) enum Src<T> {
    Ast(ast::Expr, ScopeId),
    Built(T),
    Missing,
}

pub(super) struct PParam {
    pub name: String,
    pub src: Src<GExpr>,
    pub default: GExpr,
    pub unit: Option<String>,
    pub span: Span,
    pub used: bool,
}

pub(super) enum LawSrc {
    Ast(LawSyntax, ScopeId),
    Built(Law),
}

pub(super) struct PElement {
    pub name: String,
    pub kind: ElementKind,
    pub src: LawSrc,
    pub law: Law,
    /// (bond, explicit port)
    pub attached: Vec<(BondId, Option<u32>)>,
    pub bonds: Vec<BondId>,
    pub initial: Option<GExpr>,
    pub initial_span: Option<Span>,
    pub span: Span,
    pub law_span: Span,
}

pub(super) struct PBond {
    pub name: Option<String>,
    pub from: ElementId,
    pub to: ElementId,
    pub from_port: Option<u32>,
    pub to_port: Option<u32>,
    pub span: Span,
}

pub(super) struct PSignal {
    pub name: String,
    pub src: Src<GExpr>,
    pub expr: GExpr,
    pub span: Span,
}

pub(super) enum Member {
    Element(ElementId),
    Group(usize),
    Scope(ScopeId),
}

pub(super) struct PGroup {
    pub name: String,
    pub members: Vec<(Member, Span)>,
    pub pending: Vec<(ast::Path, ScopeId)>,
    pub span: Span,
}

struct PendingBond {
    name: Option<ast::Ident>,
    chain: Vec<ast::Path>,
    scope: ScopeId,
    span: Span,
}

struct POutput {
    name: String,
    src: (ast::Expr, ScopeId),
    span: Span,
}

struct PInit {
    target: ast::Path,
    expr: ast::Expr,
    scope: ScopeId,
    span: Span,
}

/// What an expression is allowed to read, and how own port variables resolve.
#[derive(Clone, Copy, PartialEq)]
enum Place {
    /// Parameter defaults, initial values: parameters and constants only (checked after
    /// resolution).
    Static,
    /// Signals and outputs: anything but own variables; may contain `integral`.
    Signal,
    /// An element's linear value (checked per kind after resolution).
    Value,
    /// An element's nonlinear law: own variables of this kind.
    Law(ElementKind),
}

struct Ctx {
    place: Place,
    /// Name for the next `integral(...)`.
    integral_name: Option<String>,
    owner: String,
    count: usize,
}

pub(super) struct El<'s> {
    pub sources: &'s mut Sources,
    pub diags: Vec<Diagnostic>,
    pub scopes: Vec<Scope>,
    submodels: HashMap<String, Rc<ast::Block>>,
    pub params: Vec<PParam>,
    pub elements: Vec<PElement>,
    pub bonds: Vec<PBond>,
    pub signals: Vec<PSignal>,
    integrators: Vec<Integrator>,
    outputs: Vec<POutput>,
    pub groups: Vec<PGroup>,
    pub tables: Vec<Table>,
    inits: Vec<PInit>,
    /// Where `init equilibrium;` was written, if it was.
    initial_equilibrium: Option<Span>,
    resolved_outputs: Vec<Output>,
    pending_bonds: Vec<PendingBond>,
    overrides: Vec<(String, f64, bool)>,
    budget: usize,
    budget_reported: bool,
    instance_stack: Vec<String>,
    reported_spans: HashSet<(Span, &'static str)>,
}

pub(super) fn run(
    sources: &mut Sources,
    main: FileId,
    consts: &[(String, f64)],
) -> (Option<Graph>, Vec<Diagnostic>) {
    let mut el = El {
        sources,
        diags: Vec::new(),
        scopes: vec![
            Scope {
                prefix: String::new(),
                names: HashMap::new(),
                parent: Some(1),
                declare_into: 0,
                kind: ScopeKind::Global,
            },
            // Built-in names, below the files' own (which may shadow them).
            Scope {
                prefix: String::new(),
                names: HashMap::from([(
                    "pi".to_string(),
                    Decl {
                        entity: Entity::Const(std::f64::consts::PI),
                        span: Span::new(main, 0, 0),
                    },
                )]),
                parent: None,
                declare_into: 1,
                kind: ScopeKind::Global,
            },
        ],
        submodels: HashMap::new(),
        params: Vec::new(),
        elements: Vec::new(),
        bonds: Vec::new(),
        signals: Vec::new(),
        integrators: Vec::new(),
        outputs: Vec::new(),
        groups: Vec::new(),
        tables: Vec::new(),
        inits: Vec::new(),
        initial_equilibrium: None,
        resolved_outputs: Vec::new(),
        pending_bonds: Vec::new(),
        overrides: consts.iter().map(|(n, v)| (n.clone(), *v, false)).collect(),
        budget: 0,
        budget_reported: false,
        instance_stack: Vec::new(),
        reported_spans: HashSet::new(),
    };
    let graph = el.run_all(main);
    let mut diags = std::mem::take(&mut el.diags);
    // In file order, so that a reader goes down the file once.
    diags.sort_by_key(|d| (d.primary.span.file, d.primary.span.start));
    if has_errors(&diags) {
        (None, diags)
    } else {
        (graph, diags)
    }
}

fn is_int(v: f64) -> bool {
    v.is_finite() && v == v.trunc() && v.abs() < 1e15
}

/// "a" or "an" before an element keyword, as it is read aloud.
fn article(kind: ElementKind) -> &'static str {
    match kind {
        ElementKind::C
        | ElementKind::TF
        | ElementKind::GY
        | ElementKind::Zero
        | ElementKind::One => "a",
        _ => "an",
    }
}

fn fmt_index(v: f64) -> String {
    format!("{}", v as i64)
}

/// Port variables by kind: (name, quantity in the element's own law).
fn own_variable(kind: ElementKind, name: &str) -> Option<Quantity> {
    match (kind, name) {
        (ElementKind::R | ElementKind::C | ElementKind::I, "e") => Some(Quantity::OwnEffort(0)),
        (ElementKind::R | ElementKind::C | ElementKind::I, "f") => Some(Quantity::OwnFlow(0)),
        (ElementKind::C, "q") | (ElementKind::I, "p") => Some(Quantity::OwnState),
        _ => None,
    }
}

impl El<'_> {
    pub fn error(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// Reports a diagnostic once per span and kind (a submodel body is elaborated once
    /// per instance; its problems are reported once).
    fn once(&mut self, span: Span, kind: &'static str, d: Diagnostic) {
        if self.reported_spans.insert((span, kind)) {
            self.diags.push(d);
        }
    }

    fn spend(&mut self, span: Span) -> bool {
        self.budget += 1;
        if self.budget > BUDGET {
            if !self.budget_reported {
                self.budget_reported = true;
                self.error(Diagnostic::error(
                    format!("the model expands to more than {BUDGET} declarations"),
                    span,
                    "expanding this",
                ));
            }
            return false;
        }
        true
    }

    fn file_dir(&self, file: FileId) -> PathBuf {
        self.sources
            .get(file)
            .path
            .parent()
            .map(|p| p.to_path_buf())
            .unwrap_or_default()
    }

    // ---------------------------------------------------------------- loading

    fn run_all(&mut self, main: FileId) -> Option<Graph> {
        // Parse the main file and everything it imports (each file once).
        let mut files: Vec<(FileId, ast::File)> = Vec::new();
        let mut seen: HashSet<PathBuf> = HashSet::new();
        let main_path = self.sources.get(main).path.clone();
        seen.insert(std::fs::canonicalize(&main_path).unwrap_or(main_path));
        let mut queue = vec![main];
        let mut parse_failed = false;
        while let Some(fid) = queue.pop() {
            let text = self.sources.get(fid).text.clone();
            let (ast, diags) = crate::parse::parse(fid, &text);
            self.diags.extend(diags);
            let Some(ast) = ast else {
                parse_failed = true;
                continue;
            };
            for item in &ast.items {
                if let ast::Item::Import { path, span } = item {
                    let full = self.file_dir(fid).join(path);
                    let key = std::fs::canonicalize(&full).unwrap_or_else(|_| full.clone());
                    if !seen.insert(key) {
                        continue;
                    }
                    match super::read_source(&full) {
                        Ok(text) => queue.push(self.sources.add(&full, text)),
                        Err(msg) => self.error(Diagnostic::error(
                            format!("cannot import `{path}`: {msg}"),
                            *span,
                            format!("looked for {}", full.display()),
                        )),
                    }
                }
            }
            files.push((fid, ast));
        }
        if parse_failed {
            return None;
        }
        // Imported files first, so that their consts are defined before the main
        // file's; the main file was parsed first.
        files.rotate_left(1);
        let mut model: Option<Rc<ast::Block>> = None;
        for (fid, file) in &files {
            for item in &file.items {
                match item {
                    ast::Item::Const(c) => self.declare_const(c, 0),
                    ast::Item::Submodel(b) => {
                        if let Some(prev) = self.submodels.get(&b.name.name) {
                            let prev = prev.name.span;
                            self.error(
                                Diagnostic::error(
                                    format!("duplicate submodel `{}`", b.name.name),
                                    b.name.span,
                                    "defined again here",
                                )
                                .with_label(prev, "first defined here"),
                            );
                        } else {
                            self.submodels
                                .insert(b.name.name.clone(), Rc::new(b.clone()));
                        }
                    }
                    ast::Item::Model(b) if *fid == main => {
                        if let Some(m) = &model {
                            let prev = m.name.span;
                            self.error(
                                Diagnostic::error(
                                    "a file may define only one model",
                                    b.name.span,
                                    "second model",
                                )
                                .with_label(prev, "first model"),
                            );
                        } else {
                            model = Some(Rc::new(b.clone()));
                        }
                    }
                    _ => {}
                }
            }
        }
        let Some(model) = model else {
            let end = self.sources.get(main).text.len();
            self.error(
                Diagnostic::error(
                    "no `model` in this file",
                    Span::new(main, 0, end.min(1)),
                    "expected `model name { ... }`",
                )
                .with_note(
                    "submodels alone cannot be elaborated; define a `model` that instantiates them",
                ),
            );
            return None;
        };
        let top = self.new_scope(String::new(), Some(0), ScopeKind::Model);
        self.declare_stmts(&model.body, top);
        for (name, _, used) in &self.overrides {
            if !used {
                let known: Vec<String> = self.scopes[0]
                    .names
                    .iter()
                    .chain(self.scopes[top].names.iter())
                    .filter(|(_, d)| matches!(d.entity, Entity::Const(_)))
                    .map(|(n, _)| n.clone())
                    .collect();
                let mut d = Diagnostic::error(
                    format!("unknown const `{name}` given on the command line"),
                    model.name.span,
                    format!("model `{}` has no const `{name}`", model.name.name),
                );
                if let Some(n) = did_you_mean(name, known.iter().map(String::as_str)) {
                    d = d.with_note(n);
                }
                if known.is_empty() {
                    d = d.with_note("this model declares no consts");
                }
                self.diags.push(d);
            }
        }
        self.connect();
        self.resolve_all();
        self.check_ports();
        self.assemble(&model.name.name)
    }

    pub fn new_scope(
        &mut self,
        prefix: String,
        parent: Option<ScopeId>,
        kind: ScopeKind,
    ) -> ScopeId {
        let id = self.scopes.len();
        self.scopes.push(Scope {
            prefix,
            names: HashMap::new(),
            parent,
            declare_into: id,
            kind,
        });
        id
    }

    // ---------------------------------------------------------------- declare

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

    fn prefix_of(&self, scope: ScopeId) -> String {
        self.scopes[self.scopes[scope].declare_into].prefix.clone()
    }

    /// `mass[2]`: the name with its compile-time indices evaluated.
    fn decl_name(&mut self, n: &ast::DeclName, scope: ScopeId) -> Option<String> {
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

    fn declare_const(&mut self, c: &ast::ConstDecl, scope: ScopeId) {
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

    fn declare_stmts(&mut self, stmts: &[Stmt], scope: ScopeId) {
        for s in stmts {
            if !self.spend(s.span()) {
                return;
            }
            self.declare_stmt(s, scope);
        }
    }

    fn declare_stmt(&mut self, s: &Stmt, scope: ScopeId) {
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
                let id = self.params.len();
                if let Some(full) = self.declare(scope, &n, Entity::Param(id), name.span) {
                    self.params.push(PParam {
                        name: full,
                        src,
                        default: Expr::Num(0.0),
                        unit: unit.clone(),
                        span: *span,
                        used: false,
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
                let id = self.signals.len();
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
            Stmt::Table { name, source, span } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                let full = format!("{}{}", self.prefix_of(scope), n);
                let rows = match source {
                    TableSource::File { path, span: ps } => self.load_csv(path, *ps, *span, &full),
                    TableSource::Inline(rows) => self.inline_table(rows, scope, *span, &full),
                };
                let id = self.tables.len();
                if self
                    .declare(scope, &n, Entity::Table(id), name.span)
                    .is_some()
                {
                    let (xs, ys) = rows.unwrap_or((vec![0.0], vec![0.0]));
                    self.tables.push(Table {
                        name: full,
                        xs,
                        ys,
                        span: *span,
                    });
                }
            }
            Stmt::Signal { name, expr, span } => {
                let Some(n) = self.decl_name(name, scope) else {
                    return;
                };
                let id = self.signals.len();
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
                self.outputs.push(POutput {
                    name: full,
                    src: (expr.clone(), scope),
                    span: *span,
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
                let id = self.elements.len();
                if let Some(full) = self.declare(scope, &n, Entity::Element(id), name.span) {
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
    fn instance_of(&self, scope: ScopeId) -> Option<Span> {
        match &self.scopes[self.scopes[scope].declare_into].kind {
            ScopeKind::Instance { span, .. } => Some(*span),
            _ => None,
        }
    }

    /// Takes the instance argument bound to `name`, if any.
    fn take_arg(&mut self, scope: ScopeId, name: &str) -> Option<(ast::Expr, ScopeId)> {
        let target = self.scopes[scope].declare_into;
        if let ScopeKind::Instance { args, .. } = &mut self.scopes[target].kind {
            if let Some(a) = args.iter_mut().find(|a| a.name == name && !a.used) {
                a.used = true;
                return Some((a.expr.clone(), a.scope));
            }
        }
        None
    }

    fn instantiate(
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
        if self.instance_stack.contains(&def.name.name)
            || self.instance_stack.len() >= MAX_INSTANCE_DEPTH
        {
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

    fn load_csv(
        &mut self,
        path: &str,
        path_span: Span,
        decl: Span,
        name: &str,
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let full = self.file_dir(path_span.file).join(path);
        match super::read_source(&full) {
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

    fn inline_table(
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

    // ---------------------------------------------------------------- names

    /// Looks a single name up through the scope chain.
    fn lookup(&self, scope: ScopeId, name: &str) -> Option<Decl> {
        let mut s = Some(scope);
        while let Some(id) = s {
            if let Some(d) = self.scopes[id].names.get(name) {
                return Some(d.clone());
            }
            s = self.scopes[id].parent;
        }
        None
    }

    /// Every name visible from `scope` (for "did you mean").
    fn visible(&self, scope: ScopeId) -> Vec<String> {
        let mut out = Vec::new();
        let mut s = Some(scope);
        while let Some(id) = s {
            out.extend(self.scopes[id].names.keys().cloned());
            s = self.scopes[id].parent;
        }
        out
    }

    fn unknown(&mut self, name: &str, span: Span, candidates: Vec<String>, context: &str) {
        let mut d = Diagnostic::error(
            format!("unknown name `{name}`{context}"),
            span,
            "not declared",
        );
        if let Some(s) = did_you_mean(name, candidates.iter().map(String::as_str)) {
            d = d.with_note(s);
        }
        if self
            .outputs
            .iter()
            .any(|o| o.name.rsplit('.').next() == Some(name))
        {
            d = d.with_note(format!(
                "`{name}` is an output; outputs cannot be read, declare a `signal` and output it"
            ));
        }
        self.once(span, "unknown", d);
    }

    /// Follows a dotted path as far as it names declared things. Returns the entity
    /// reached and how many segments that took. `for_bond`: members of an instance
    /// must be its ports.
    fn walk(
        &mut self,
        path: &ast::Path,
        scope: ScopeId,
        for_bond: bool,
    ) -> Option<(Entity, usize)> {
        let Some(Segment::Name(first)) = path.segments.first() else {
            self.error(Diagnostic::error(
                "a name cannot start with a number",
                path.span,
                "here",
            ));
            return None;
        };
        let name = self.decl_name(first, scope)?;
        let Some(decl) = self.lookup(scope, &name) else {
            let cands = self.visible(scope);
            self.unknown(&name, first.span, cands, "");
            return None;
        };
        let mut entity = decl.entity;
        let mut used = 1;
        while let (Entity::Scope(s), Some(seg)) = (entity, path.segments.get(used)) {
            let Segment::Name(n) = seg else { break };
            let key = self.decl_name(n, scope)?;
            let Some(d) = self.scopes[s].names.get(&key).cloned() else {
                let cands: Vec<String> = self.scopes[s].names.keys().cloned().collect();
                let owner = self.scopes[s].prefix.trim_end_matches('.').to_string();
                self.unknown(&key, n.span, cands, &format!(" in `{owner}`"));
                return None;
            };
            if for_bond {
                if let Entity::Element(e) = d.entity {
                    let (is_port, ports) = match &self.scopes[s].kind {
                        ScopeKind::Instance { ports, .. } => (
                            ports.iter().any(|p| p.name == key),
                            ports.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
                        ),
                        ScopeKind::Beam => (self.elements[e].kind.is_junction(), Vec::new()),
                        _ => (true, Vec::new()),
                    };
                    if !is_port {
                        let owner = self.scopes[s].prefix.trim_end_matches('.').to_string();
                        let mut d = Diagnostic::error(
                            format!("`{key}` is not a port of `{owner}`"),
                            n.span,
                            "not a port",
                        );
                        d = if ports.is_empty() {
                            d.with_note(
                                "a beam is bonded at its junctions (points, heave, pitch, modes)",
                            )
                        } else {
                            d.with_note(format!("its ports are: {}", ports.join(", ")))
                        };
                        self.error(d);
                        return None;
                    }
                }
            }
            entity = d.entity;
            used += 1;
        }
        Some((entity, used))
    }

    // ---------------------------------------------------------------- compile-time

    pub(super) fn const_eval(&mut self, e: &ast::Expr, scope: ScopeId) -> Option<f64> {
        use ast::ExprKind as K;
        match &e.kind {
            K::Num(v) => Some(*v),
            K::Neg(a) => Some(-self.const_eval(a, scope)?),
            K::Not(a) => Some(semantics::apply_not(self.const_eval(a, scope)?)),
            K::Bin(op, a, b) => {
                let x = self.const_eval(a, scope);
                let y = self.const_eval(b, scope);
                Some(semantics::apply_bin_known(*op, x?, y?))
            }
            K::Call(f, args) => {
                let vals: Vec<Option<f64>> =
                    args.iter().map(|a| self.const_eval(a, scope)).collect();
                if f.name == "if" && args.len() == 3 {
                    let v: Option<Vec<f64>> = vals.into_iter().collect();
                    let v = v?;
                    return Some(semantics::select(v[0], || v[1], || v[2]));
                }
                let Some(func) = Func::from_name(&f.name) else {
                    self.error(Diagnostic::error(
                        format!("`{}` cannot be evaluated at compile time", f.name),
                        f.span,
                        "not a compile-time function",
                    ));
                    return None;
                };
                if func.arity() != args.len() {
                    self.arity_error(func, f.span, args.len());
                    return None;
                }
                let v: Option<Vec<f64>> = vals.into_iter().collect();
                Some(semantics::apply_func(func, &v?))
            }
            K::Path(p) => {
                let (ent, used) = self.walk(p, scope, false)?;
                if used < p.segments.len() {
                    self.error(Diagnostic::error(
                        "a compile-time value must be a number, a `const` or a loop variable",
                        p.span,
                        "not a constant",
                    ));
                    return None;
                }
                match ent {
                    Entity::Const(v) => Some(v),
                    other => {
                        self.error(
                            Diagnostic::error(
                                format!("this must be known at compile time, but it is {}", other.what()),
                                p.span,
                                "not a `const`",
                            )
                            .with_note("loop bounds, indices, beam `modes` and inline tables need `const`s"),
                        );
                        None
                    }
                }
            }
        }
    }

    fn arity_error(&mut self, func: Func, span: Span, found: usize) {
        let n = func.arity();
        self.once(
            span,
            "arity",
            Diagnostic::error(
                format!(
                    "`{}` takes {n} argument{}, found {found}",
                    func.name(),
                    if n == 1 { "" } else { "s" }
                ),
                span,
                format!("called with {found}"),
            ),
        );
    }

    // ---------------------------------------------------------------- connect

    fn resolve_end(
        &mut self,
        path: &ast::Path,
        scope: ScopeId,
    ) -> Option<(ElementId, Option<u32>)> {
        let (ent, used) = self.walk(path, scope, true)?;
        let Entity::Element(el) = ent else {
            let mut d = Diagnostic::error(
                format!("a bond must join elements, but this is {}", ent.what()),
                path.span,
                "not an element",
            );
            if let Entity::Scope(s) = ent {
                let owner = self.scopes[s].prefix.clone();
                if let ScopeKind::Instance { ports, .. } = &self.scopes[s].kind {
                    let ports: Vec<String> = ports
                        .iter()
                        .map(|p| format!("`{owner}{}`", p.name))
                        .collect();
                    d = d.with_note(format!("bond to one of its ports: {}", ports.join(", ")));
                } else {
                    d = d.with_note(format!("bond to one of its junctions, e.g. `{owner}heave`"));
                }
            }
            self.error(d);
            return None;
        };
        match path.segments.get(used..).unwrap_or(&[]) {
            [] => Some((el, None)),
            [Segment::Port(n, sp)] => {
                if !self.elements[el].kind.is_two_port() {
                    self.error(Diagnostic::error(
                        format!(
                            "`{}` is {} {} and has no numbered ports",
                            self.elements[el].name,
                            article(self.elements[el].kind),
                            self.elements[el].kind.keyword()
                        ),
                        *sp,
                        "only TF, MTF, GY and MGY have ports 1 and 2",
                    ));
                    return None;
                }
                if *n != 1 && *n != 2 {
                    self.error(Diagnostic::error(
                        format!("a 2-port has ports 1 and 2, not {n}"),
                        *sp,
                        "no such port",
                    ));
                    return None;
                }
                Some((el, Some(*n)))
            }
            [s, ..] => {
                self.error(Diagnostic::error(
                    format!(
                        "`{}` is an element; a bond end is an element or a port `.1`/`.2`",
                        self.elements[el].name
                    ),
                    s.span(),
                    "unexpected",
                ));
                None
            }
        }
    }

    fn connect(&mut self) {
        let pending = std::mem::take(&mut self.pending_bonds);
        for pb in &pending {
            let mut written = pb.name.as_ref();
            if written.is_some() && pb.chain.len() > 2 {
                self.error(Diagnostic::error(
                    "a named bond joins exactly two elements",
                    pb.span,
                    "this chain makes several bonds",
                ));
                // Make the bonds anyway (unnamed), so that their ends do not also
                // report missing bonds.
                written = None;
            }
            let ends: Vec<Option<(ElementId, Option<u32>)>> = pb
                .chain
                .iter()
                .map(|p| self.resolve_end(p, pb.scope))
                .collect();
            for (i, w) in ends.windows(2).enumerate() {
                let (Some((a, ap)), Some((b, bp))) = (w[0], w[1]) else {
                    continue;
                };
                let span = pb.chain[i].span.to(pb.chain[i + 1].span);
                if a == b {
                    self.error(Diagnostic::error(
                        format!("bond from `{}` to itself", self.elements[a].name),
                        span,
                        "both ends are the same element",
                    ));
                    continue;
                }
                let id = self.bonds.len();
                let name = written.map(|n| format!("{}{}", self.prefix_of(pb.scope), n.name));
                if let Some(n) = written {
                    if self
                        .declare(pb.scope, &n.name, Entity::Bond(id), n.span)
                        .is_none()
                    {
                        continue;
                    }
                }
                self.bonds.push(PBond {
                    name,
                    from: a,
                    to: b,
                    from_port: ap,
                    to_port: bp,
                    span,
                });
            }
        }
        self.attach_bonds();
    }

    /// Attaches bonds to elements, puts 2-port bonds in port order, checks counts.
    pub fn attach_bonds(&mut self) {
        for (id, b) in self.bonds.iter().enumerate() {
            self.elements[b.from].attached.push((id, b.from_port));
            self.elements[b.to].attached.push((id, b.to_port));
        }
        for e in 0..self.elements.len() {
            let el = &self.elements[e];
            let kind = el.kind;
            let n = el.attached.len();
            let bonds: Vec<BondId> = el.attached.iter().map(|(b, _)| *b).collect();
            let attached = el.attached.clone();
            let el_name = el.name.clone();
            let el_span = el.span;
            if kind.is_junction() {
                self.elements[e].bonds = bonds;
                if n < 2 {
                    let d = Diagnostic::warning(
                        format!(
                            "{}-junction `{}` has {} bond{}",
                            kind.keyword(),
                            el_name,
                            n,
                            if n == 1 { "" } else { "s" }
                        ),
                        el_span,
                        "fewer than two bonds",
                    )
                    .with_note("a junction with fewer than two bonds does nothing; remove it or connect it");
                    let sp = el_span;
                    self.once(sp, "junction", d);
                }
                continue;
            }
            let want = if kind.is_two_port() { 2 } else { 1 };
            if n != want {
                let mut d = Diagnostic::error(
                    format!(
                        "{} `{}` has {} bond{}, but {} {} has {}",
                        kind.keyword(),
                        el_name,
                        n,
                        if n == 1 { "" } else { "s" },
                        article(kind),
                        kind.keyword(),
                        if want == 1 {
                            "exactly one"
                        } else {
                            "exactly two"
                        }
                    ),
                    el_span,
                    format!("{n} bond{}", if n == 1 { "" } else { "s" }),
                );
                for b in &bonds {
                    d = d.with_label(self.bonds[*b].span, "bond");
                }
                if n > want && !kind.is_two_port() {
                    d = d.with_note(format!(
                        "to connect `{}` to several places, bond it to a junction and bond the junction to them",
                        el_name
                    ));
                }
                let sp = el_span;
                self.once(sp, "count", d);
                self.elements[e].bonds = bonds;
                continue;
            }
            if !kind.is_two_port() {
                self.elements[e].bonds = bonds;
                continue;
            }
            // Port order of a 2-port.
            let (b0, p0) = attached[0];
            let (b1, p1) = attached[1];
            let into = |b: BondId| self.bonds[b].to == e;
            let order = match (p0, p1) {
                (Some(x), Some(y)) if x == y => None,
                (Some(1), _) | (_, Some(2)) => Some([b0, b1]),
                (Some(_), _) | (_, Some(_)) => Some([b1, b0]),
                (None, None) => match (into(b0), into(b1)) {
                    (true, false) => Some([b0, b1]),
                    (false, true) => Some([b1, b0]),
                    _ => None,
                },
            };
            match order {
                Some(o) => self.elements[e].bonds = o.to_vec(),
                None => {
                    let both_in = into(b0);
                    let msg = if p0.is_some() && p0 == p1 {
                        format!(
                            "both bonds of `{}` are on port {}",
                            el_name,
                            p0.unwrap_or(0)
                        )
                    } else {
                        format!(
                            "cannot tell port 1 from port 2 of `{}`: both bonds point {} it",
                            el_name,
                            if both_in { "into" } else { "out of" }
                        )
                    };
                    let d = Diagnostic::error(msg, el_span, "ambiguous ports")
                        .with_label(self.bonds[b0].span, "bond")
                        .with_label(self.bonds[b1].span, "bond")
                        .with_note(format!(
                            "write the port at a bond end: `{0}.1` and `{0}.2` (port 1 is normally the bond pointing into the 2-port)",
                            el_name.rsplit('.').next().unwrap_or(&el_name)
                        ));
                    let sp = el_span;
                    self.once(sp, "ports", d);
                    self.elements[e].bonds = vec![b0, b1];
                }
            }
        }
    }

    // ---------------------------------------------------------------- resolve

    fn resolve_all(&mut self) {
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
        for i in 0..self.elements.len() {
            self.resolve_law(i);
        }
        let mut resolved_outputs = Vec::new();
        for i in 0..self.outputs.len() {
            let (name, (expr, scope), span) = {
                let o = &self.outputs[i];
                (o.name.clone(), o.src.clone(), o.span)
            };
            let mut ctx = self.ctx(Place::Signal, &name);
            let expr = self.resolve(&expr, scope, &mut ctx);
            resolved_outputs.push(Output { name, expr, span });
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

    fn ctx(&self, place: Place, owner: &str) -> Ctx {
        Ctx {
            place,
            integral_name: None,
            owner: owner.to_string(),
            count: 0,
        }
    }

    fn resolve_init(&mut self, init: &PInit) {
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

    fn resolve_law(&mut self, i: ElementId) {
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
    fn resolve(&mut self, e: &ast::Expr, scope: ScopeId, ctx: &mut Ctx) -> GExpr {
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

    fn resolve_call(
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
                let id = self.integrators.len();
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

    fn resolve_path(&mut self, p: &ast::Path, scope: ScopeId, ctx: &mut Ctx) -> Option<GExpr> {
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

    fn element_variable(&mut self, el: ElementId, v: &str, span: Span) -> Option<GExpr> {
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
    fn classify(&self, e: &GExpr) -> (Option<String>, bool) {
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

    fn scan(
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
    fn static_check(&mut self, g: &GExpr, span: Span, what: &str) {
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
    fn value_check(&mut self, kind: ElementKind, name: &str, g: &GExpr, span: Span) {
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

    // ---------------------------------------------------------------- checks

    fn check_ports(&mut self) {
        for s in 0..self.scopes.len() {
            let ScopeKind::Instance {
                ports,
                span,
                submodel,
                ..
            } = &self.scopes[s].kind
            else {
                continue;
            };
            let prefix = self.scopes[s].prefix.clone();
            let (ports, span, submodel) = (ports.clone(), *span, submodel.clone());
            for p in ports {
                let Some(Decl {
                    entity: Entity::Element(e),
                    ..
                }) = self.scopes[s].names.get(&p.name).cloned()
                else {
                    continue;
                };
                let outside = self.elements[e].attached.iter().any(|(b, _)| {
                    let b = &self.bonds[*b];
                    let other = if b.from == e { b.to } else { b.from };
                    !self.elements[other].name.starts_with(&prefix)
                });
                if !outside {
                    self.error(
                        Diagnostic::error(
                            format!(
                                "port `{}` of `{}` is not connected",
                                p.name,
                                prefix.trim_end_matches('.')
                            ),
                            span,
                            format!("no bond to `{}{}`", prefix, p.name),
                        )
                        .with_label(p.span, format!("port of submodel `{submodel}`"))
                        .with_note(format!("bond it, e.g. `x -> {}{};`", prefix, p.name)),
                    );
                }
            }
        }
    }
}

impl El<'_> {
    fn assemble(&mut self, name: &str) -> Option<Graph> {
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
        let mut pmap = vec![0; self.params.len()];
        for (new, old) in param_order.iter().enumerate() {
            pmap[*old] = new;
        }
        let mut smap = vec![0; self.signals.len()];
        for (new, old) in signal_order.iter().enumerate() {
            smap[*old] = new;
        }
        let re = |e: &GExpr| -> GExpr {
            e.map_leaves(&mut |q| {
                Expr::Leaf(match *q {
                    Quantity::Param(p) => Quantity::Param(pmap[p]),
                    Quantity::Signal(s) => Quantity::Signal(smap[s]),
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
                })
                .collect(),
            groups,
            tables: self.tables.clone(),
            initial_equilibrium: self.initial_equilibrium.is_some(),
        };
        Some(graph)
    }

    /// Parameters in dependency order (a default refers only to earlier ones).
    fn order_params(&mut self) -> Option<Vec<ParamId>> {
        let deps: Vec<Vec<usize>> = self
            .params
            .iter()
            .map(|p| {
                let mut d = Vec::new();
                p.default.for_each_leaf(&mut |q| {
                    if let Quantity::Param(x) = q {
                        d.push(*x);
                    }
                });
                d
            })
            .collect();
        match topo_order(&deps) {
            Ok(o) => Some(o),
            Err(cycle) => {
                self.cycle_error("parameter", &cycle, |s, i| {
                    (s.params[i].name.clone(), s.params[i].span)
                });
                None
            }
        }
    }

    fn order_signals(&mut self) -> Option<Vec<SignalId>> {
        let deps: Vec<Vec<usize>> = self
            .signals
            .iter()
            .map(|s| {
                let mut d = Vec::new();
                s.expr.for_each_leaf(&mut |q| {
                    if let Quantity::Signal(x) = q {
                        d.push(*x);
                    }
                });
                d
            })
            .collect();
        match topo_order(&deps) {
            Ok(o) => Some(o),
            Err(cycle) => {
                self.cycle_error("signal", &cycle, |s, i| {
                    (s.signals[i].name.clone(), s.signals[i].span)
                });
                None
            }
        }
    }

    fn cycle_error(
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

    fn flatten_groups(&mut self) -> Vec<Group> {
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
                                (0..self.elements.len()).filter(|&e| {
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
fn topo_order(deps: &[Vec<usize>]) -> Result<Vec<usize>, Vec<usize>> {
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
