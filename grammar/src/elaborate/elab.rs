//! The elaborator proper (see the module documentation of [`super`] for the phases):
//! its state ([`El`]), the entry point and the loading of files. Each phase lives in
//! its own file beside this one, as an `impl El` block; the diagnostics' wording stays
//! with the phase that reports it.

mod assemble;
mod checks;
mod compile_time;
mod connect;
mod declare;
mod names;
mod resolve;

use super::graph::*;
use super::table::{parse_csv, CsvTable};
use crate::diagnostic::{has_errors, Diagnostic, FileId, Sources, Span};
use crate::expr::{semantics, Expr, Func};
use crate::parse::ast::{self, LawSyntax, Segment, Stmt, TableSource};
use bgc_runtime::suggest::did_you_mean;
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::rc::Rc;

// The elaborator's tables, numbered as the graph will be.
crate::index::indexes!(ParamId => PParam);
crate::index::indexes!(ElementId => PElement);
crate::index::indexes!(BondId => PBond);
crate::index::indexes!(SignalId => PSignal);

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
    pub description: Option<String>,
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
    pub description: Option<String>,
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
    description: Option<String>,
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
    /// `units warn;` in the model block.
    units_warn: bool,
    resolved_outputs: Vec<Output>,
    pending_bonds: Vec<PendingBond>,
    overrides: Vec<(String, f64, bool)>,
    budget: usize,
    budget_reported: bool,
    instance_stack: Vec<String>,
    reported_spans: HashSet<(Span, &'static str)>,
    /// The descriptions read from the comments, by declaring statement (a statement in
    /// a loop or a submodel declares many times).
    descriptions: HashMap<Span, Option<String>>,
    /// Reads imports and tables under the policy and the size limits.
    pub reader: super::read::Reader,
}

pub(super) fn run(
    sources: &mut Sources,
    main: FileId,
    consts: &[(String, f64)],
    policy: super::ReadPolicy,
) -> (Option<Graph>, Vec<Diagnostic>) {
    let reader = super::read::Reader::new(policy, &sources.get(main).path);
    let mut el = El {
        reader,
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
        units_warn: false,
        resolved_outputs: Vec::new(),
        descriptions: HashMap::new(),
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
        // Model text read so far (the main file and imports), against the limit.
        let mut model_bytes = self.sources.get(main).text.len() as u64;
        if model_bytes > super::MAX_MODEL_BYTES {
            self.error(Diagnostic::error(
                format!(
                    "the model is {model_bytes} bytes, more than the {} MiB a model may hold \
                     (the model file and its imports together)",
                    super::MAX_MODEL_BYTES >> 20
                ),
                Span::new(main, 0, 0),
                "this file",
            ));
            return None;
        }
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
                    let kind = super::read::FileKind::Model { used: model_bytes };
                    match self.reader.read(&full, kind) {
                        Ok(text) => {
                            model_bytes += text.len() as u64;
                            queue.push(self.sources.add(&full, text));
                        }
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
}
