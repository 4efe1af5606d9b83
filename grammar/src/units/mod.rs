//! Units and dimensions: the stage after elaboration that parses every `[unit]` and
//! checks that the model's equations are dimensionally consistent.
//!
//! Guarantees:
//! - Every unit text (parameters, table columns) is parsed ([`text::parse_unit`]) into
//!   a dimension over the SI base units with rational exponents; an unknown unit is a
//!   diagnostic at its location with a "did you mean".
//! - On every bond, effort × flow is a power (W): the checker knows a bond by its
//!   effort's dimension, its flow being W divided by it. A junction gives its bonds one
//!   effort dimension (0: common effort; 1: common flow, hence also common effort).
//!   Sources fix an effort or flow; I, C, R, TF and GY values (or nonlinear laws)
//!   relate their ports' dimensions: inertance effort·time/flow, compliance
//!   flow·time/effort, resistance effort/flow, TF modulus e2/e1, GY modulus e2/f1.
//!   Each domain falls out from the annotated parameters: N and m/s, N·m and rad/s,
//!   V and A, Pa and m^3/s.
//! - Expressions: `+ -`, `min`, `max`, `if` branches, comparisons and `atan2` need
//!   equal dimensions; `sin cos tan exp ln ...` take and give dimensionless values;
//!   `sqrt` halves exponents; `^` and `pow` take a constant (integer or rational)
//!   exponent of any base, or a dimensionless base; a literal factor of a product or
//!   quotient is a pure number (`2 * x`, `1 / k`), any other literal takes the
//!   dimension its place needs (`I mass = 2`, `x > 0.1`, `init q = -0.05`), as does
//!   a literal factor inside the argument of `sin`, `exp`, ... (`sin(10 * t)`); a table
//!   maps its x column's dimension to its y column's.
//! - Unannotated parameters (and every bond, signal, output and state) get the
//!   dimension the rest of the model implies; a parameter whose dimension nothing
//!   fixes is a warning. A contradiction is an error at the expression (or the
//!   declaration) naming both sides' dimensions. Equations are accepted in an order
//!   that blames the least structural one: junctions, then element laws, then
//!   parameter defaults, then expressions inside laws and signals, then initial
//!   values and outputs.
//! - [`check`] returns every diagnostic found; under [`UnitsPolicy::Warn`] the
//!   contradictions and unknown units are warnings, so a model under construction
//!   still compiles.

pub mod dim;
mod solve;
pub mod text;

use crate::diagnostic::{Diagnostic, Sources, Span};
use crate::elaborate::dump::{expr_string, law_string};
use crate::elaborate::{ElementKind, GExpr, Graph, Law, PortVariable, Quantity};
use crate::expr::{BinOp, Expr, Func};
pub use dim::{Dim, Rat};
use solve::{Form, Solver};
use std::sync::atomic::{AtomicBool, Ordering};
pub use text::{parse_unit, Unit, UnitError};

/// What a dimensional contradiction is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum UnitsPolicy {
    /// An error: the model does not compile (the default).
    #[default]
    Strict,
    /// A warning: for a model under construction (`bgc --unit-check warn`).
    Warn,
}

static WARN_BY_DEFAULT: AtomicBool = AtomicBool::new(false);

impl UnitsPolicy {
    /// The policy of this process (`bgc --unit-check warn` sets it before any command).
    pub fn process_default() -> UnitsPolicy {
        if WARN_BY_DEFAULT.load(Ordering::Relaxed) {
            UnitsPolicy::Warn
        } else {
            UnitsPolicy::Strict
        }
    }
    pub fn set_process_default(policy: UnitsPolicy) {
        WARN_BY_DEFAULT.store(policy == UnitsPolicy::Warn, Ordering::Relaxed);
    }
}

/// The checked dimension of every quantity (`None`: not fixed by the model).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dimensions {
    /// By `ParamId`: as annotated, or inferred.
    pub params: Vec<Option<Dim>>,
    /// By `BondId`.
    pub efforts: Vec<Option<Dim>>,
    pub flows: Vec<Option<Dim>>,
    /// By `ElementId`: the state of a storage element (`p` of an I, `q` of a C).
    pub states: Vec<Option<Dim>>,
    /// By `IntegratorId`.
    pub integrals: Vec<Option<Dim>>,
    /// By `SignalId`.
    pub signals: Vec<Option<Dim>>,
    /// In the graph's order of outputs.
    pub outputs: Vec<Option<Dim>>,
    /// Every unit text parsed and no equation contradicted another: the model's
    /// units check (under [`UnitsPolicy::Warn`] a model may compile without), so every
    /// bond's effort times flow is a power.
    pub consistent: bool,
}

/// One equation between dimensions, with what to say when it fails.
struct Check {
    lhs: Form,
    rhs: Form,
    /// What the left side is: an expression in backquotes, or a description.
    lhs_text: String,
    /// What the right side is, e.g. "the bond's effort".
    rhs_text: String,
    span: Span,
    /// Lower is accepted first (see the module doc).
    rank: u8,
}

/// Ends the right side's text when it must be dimensionless: the message then says
/// so instead of "is 1".
const DIMENSIONLESS: &str = " (dimensionless)";

const JUNCTION: u8 = 0;
const LAW: u8 = 1;
const DEFAULT: u8 = 2;
const INNER: u8 = 3;
const LATE: u8 = 4;

struct Checker<'g> {
    g: &'g Graph,
    unknowns: usize,
    checks: Vec<Check>,
    diags: Vec<Diagnostic>,
    params: Vec<Form>,
    param_annotated: Vec<bool>,
    efforts: Vec<Form>,
    integrals: Vec<Form>,
    signals: Vec<Form>,
    tables: Vec<(Form, Form)>,
    policy: UnitsPolicy,
}

/// Where the expression being read lives: the span to blame, and the element whose
/// own port variables (`e`, `f`, its state) it may read.
#[derive(Clone, Copy)]
struct Ctx {
    span: Span,
    element: Option<usize>,
    /// Inside the argument of `sin`, `exp`, ...: a literal factor there takes a
    /// dimension too (`sin(10 * t)`: 10 is in 1/s).
    loose: bool,
}

fn fixed(d: Dim) -> Form {
    Form::known(d)
}

/// The constant value of an exponent (`2`, `-1`, `1/2`), if it is one.
fn constant(e: &GExpr) -> Option<f64> {
    match e {
        Expr::Num(v) => Some(*v),
        Expr::Neg(a) => constant(a).map(|v| -v),
        Expr::Bin(op, a, b) => {
            let (a, b) = (constant(a)?, constant(b)?);
            match op {
                BinOp::Add => Some(a + b),
                BinOp::Sub => Some(a - b),
                BinOp::Mul => Some(a * b),
                BinOp::Div => Some(a / b),
                _ => None,
            }
        }
        _ => None,
    }
}

impl<'g> Checker<'g> {
    fn fresh(&mut self) -> Form {
        self.unknowns += 1;
        Form::var(self.unknowns - 1)
    }

    fn flow_of(&self, effort: &Form) -> Form {
        fixed(Dim::power()).div(effort)
    }

    fn state_of(&self, el: usize) -> Form {
        let e = &self.g.elements[el];
        let Some(b) = e.bonds.first() else {
            return Form::default();
        };
        let effort = &self.efforts[b.0];
        let port = if e.kind == ElementKind::I {
            effort.clone()
        } else {
            self.flow_of(effort)
        };
        port.times(Dim::time())
    }

    fn text(&self, e: &GExpr, ctx: Ctx) -> String {
        match ctx.element {
            Some(el) => law_string(self.g, self.g.elements[el].kind, e),
            None => expr_string(self.g, e),
        }
    }

    fn require(
        &mut self,
        lhs: Form,
        rhs: Form,
        lhs_text: String,
        rhs_text: String,
        span: Span,
        rank: u8,
    ) {
        self.checks.push(Check {
            lhs,
            rhs,
            lhs_text,
            rhs_text,
            span,
            rank,
        });
    }

    /// Two operands that must agree (`a + b`, `min(a, b)`, `a < b`).
    fn same(&mut self, a: &GExpr, fa: &Form, b: &GExpr, fb: &Form, ctx: Ctx) {
        let (ta, tb) = (self.text(a, ctx), self.text(b, ctx));
        self.require(
            fa.clone(),
            fb.clone(),
            format!("`{ta}`"),
            format!("`{tb}`"),
            ctx.span,
            INNER,
        );
    }

    /// `why`: what must be dimensionless, e.g. "the argument of `sin`".
    fn dimensionless(&mut self, a: &GExpr, fa: Form, why: &str, ctx: Ctx) {
        let t = self.text(a, ctx);
        self.require(
            fa,
            Form::default(),
            format!("`{t}`"),
            format!("{why}{DIMENSIONLESS}"),
            ctx.span,
            INNER,
        );
    }

    fn form(&mut self, e: &GExpr, ctx: Ctx) -> Form {
        match e {
            Expr::Num(_) => self.fresh(),
            Expr::Leaf(q) => self.leaf(q, ctx),
            Expr::Neg(a) => self.form(a, ctx),
            Expr::Not(a) => {
                self.form(a, ctx);
                Form::default()
            }
            Expr::Bin(op @ (BinOp::Mul | BinOp::Div), a, b) => {
                let (fa, fb) = (self.factor(a, ctx), self.factor(b, ctx));
                if *op == BinOp::Mul {
                    fa.mul(&fb)
                } else {
                    fa.div(&fb)
                }
            }
            Expr::Bin(BinOp::Pow, a, b) => {
                let fa = self.factor(a, ctx);
                self.power(a, fa, b, ctx)
            }
            Expr::Bin(op, a, b) => {
                let fa = self.form(a, ctx);
                let fb = self.form(b, ctx);
                match op {
                    BinOp::Add | BinOp::Sub => {
                        self.same(a, &fa, b, &fb, ctx);
                        fa
                    }
                    BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne => {
                        self.same(a, &fa, b, &fb, ctx);
                        Form::default()
                    }
                    _ => Form::default(),
                }
            }
            Expr::Call(f, args) => self.call(*f, args, ctx),
            Expr::If(c, a, b) => {
                self.form(c, ctx);
                let fa = self.form(a, ctx);
                let fb = self.form(b, ctx);
                self.same(a, &fa, b, &fb, ctx);
                fa
            }
            Expr::Table(t, x) => {
                let fx = self.form(x, ctx);
                let Some((tx, ty)) = self.tables.get(*t).cloned() else {
                    return Form::default();
                };
                let name = self.g.tables[*t].name.clone();
                let text = self.text(x, ctx);
                self.require(
                    fx,
                    tx,
                    format!("`{text}`"),
                    format!("the x column of table `{name}`"),
                    ctx.span,
                    INNER,
                );
                ty
            }
        }
    }

    /// A factor of a product or a base: a literal there is a pure number (`2 * x`,
    /// `1 / k`), where elsewhere it takes the dimension its place needs.
    fn factor(&mut self, e: &GExpr, ctx: Ctx) -> Form {
        if constant(e).is_some() && !ctx.loose {
            Form::default()
        } else {
            self.form(e, ctx)
        }
    }

    fn power(&mut self, a: &GExpr, fa: Form, b: &GExpr, ctx: Ctx) -> Form {
        if let Some(k) = constant(b).and_then(Rat::from_f64) {
            return fa.pow(k);
        }
        let fb = self.form(b, ctx);
        self.dimensionless(b, fb, "a variable exponent", ctx);
        self.dimensionless(a, fa, "the base of a variable exponent", ctx);
        Form::default()
    }

    fn call(&mut self, f: Func, args: &[GExpr], ctx: Ctx) -> Form {
        let transcendental = !matches!(
            f,
            Func::Sqrt
                | Func::Abs
                | Func::Floor
                | Func::Ceil
                | Func::Sign
                | Func::Min
                | Func::Max
                | Func::Atan2
                | Func::Pow
                | Func::BeamShape
        );
        let inner = Ctx {
            loose: ctx.loose || transcendental,
            ..ctx
        };
        let forms: Vec<Form> = args.iter().map(|a| self.form(a, inner)).collect();
        let (Some(fa), Some(a)) = (forms.first().cloned(), args.first()) else {
            return Form::default();
        };
        match f {
            Func::Sin
            | Func::Cos
            | Func::Tan
            | Func::Sinh
            | Func::Cosh
            | Func::Tanh
            | Func::Exp
            | Func::Ln
            | Func::Log10
            | Func::Asin
            | Func::Acos
            | Func::Atan
            | Func::Sat => {
                let why = format!("the argument of `{}`", f.name());
                self.dimensionless(a, fa, &why, ctx);
                Form::default()
            }
            Func::Sqrt => fa.pow(Rat::new(1, 2)),
            Func::Abs | Func::Floor | Func::Ceil => fa,
            Func::Sign => Form::default(),
            Func::Min | Func::Max | Func::Atan2 => {
                if let (Some(b), Some(fb)) = (args.get(1), forms.get(1)) {
                    self.same(a, &fa, b, fb, ctx);
                }
                if f == Func::Atan2 {
                    Form::default()
                } else {
                    fa
                }
            }
            Func::Pow => match (args.get(1), forms.get(1)) {
                (Some(b), Some(_)) => {
                    if let Some(k) = constant(b).and_then(Rat::from_f64) {
                        fa.pow(k)
                    } else {
                        let fb = forms[1].clone();
                        self.dimensionless(b, fb, "a variable exponent", ctx);
                        self.dimensionless(a, fa, "the base of a variable exponent", ctx);
                        Form::default()
                    }
                }
                _ => Form::default(),
            },
            Func::BeamRoot => {
                self.dimensionless(a, fa, "a mode number", ctx);
                Form::default()
            }
            Func::BeamShape => {
                self.dimensionless(a, fa, "a mode number", ctx);
                if let (Some(s), Some(l)) = (args.get(1), args.get(2)) {
                    let (fs, fl) = (forms[1].clone(), forms[2].clone());
                    self.same(s, &fs, l, &fl, ctx);
                }
                Form::default()
            }
        }
    }

    fn leaf(&mut self, q: &Quantity, ctx: Ctx) -> Form {
        let own_bond = |k: u8| {
            ctx.element
                .and_then(|el| self.g.elements[el].bonds.get(k as usize))
                .map(|b| b.0)
        };
        match q {
            Quantity::Time => fixed(Dim::time()),
            Quantity::Param(p) => self.params[p.0].clone(),
            Quantity::Signal(s) => self.signals.get(s.0).cloned().unwrap_or_default(),
            Quantity::Effort(b) => self.efforts[b.0].clone(),
            Quantity::Flow(b) => self.flow_of(&self.efforts[b.0]),
            Quantity::State(el) => self.state_of(el.0),
            Quantity::Integral(i) => self.integrals[i.0].clone(),
            Quantity::OwnEffort(k) => {
                own_bond(*k).map_or_else(Form::default, |b| self.efforts[b].clone())
            }
            Quantity::OwnFlow(k) => {
                own_bond(*k).map_or_else(Form::default, |b| self.flow_of(&self.efforts[b]))
            }
            Quantity::OwnState => ctx
                .element
                .map_or_else(Form::default, |el| self.state_of(el)),
        }
    }
}

/// A table's `x unit, y unit`.
fn table_units(text: &str) -> Result<(Unit, Unit), UnitError> {
    let Some((x, y)) = text.split_once(',') else {
        return Err(UnitError {
            message: "a table's unit names both columns: `[x unit, y unit]`".into(),
            start: 0,
            end: text.len(),
            note: None,
        });
    };
    let shift = |mut e: UnitError, by: usize| {
        e.start += by;
        e.end += by;
        e
    };
    let xu = parse_unit(x)?;
    let yu = parse_unit(y).map_err(|e| shift(e, x.len() + 1))?;
    Ok((xu, yu))
}

/// A unit written in a table file's header (`v [m/s]`): the unit, its text and where.
struct HeaderUnit {
    unit: Unit,
    text: String,
    name: String,
    span: Span,
}

/// The units a table file's two-field header gives its columns (`t [s], v [m/s]`);
/// a unit that does not parse is a diagnostic at its place in the file.
fn header_units(
    t: &crate::elaborate::Table,
    policy: UnitsPolicy,
    diags: &mut Vec<Diagnostic>,
) -> [Option<HeaderUnit>; 2] {
    let mut out = [None, None];
    if t.header.len() != 2 {
        return out;
    }
    for (i, (field, span)) in t.header.iter().enumerate() {
        let (name, Some(text)) = bgc_runtime::text::split_unit(field) else {
            continue;
        };
        // The unit sits just before the field's closing `]`.
        let end = span.end as usize - 1;
        let at = Span::new(span.file, end - text.len(), end);
        match parse_unit(&text) {
            Ok(unit) => {
                out[i] = Some(HeaderUnit {
                    unit,
                    text,
                    name,
                    span: at,
                })
            }
            Err(e) => {
                let place = Span::new(
                    at.file,
                    at.start as usize + e.start,
                    at.start as usize + e.end.max(e.start + 1),
                );
                let message = format!("table `{}`: {}", t.name, e.message);
                let mut d = match policy {
                    UnitsPolicy::Strict => Diagnostic::error(message, place, "in this unit"),
                    UnitsPolicy::Warn => Diagnostic::warning(message, place, "in this unit"),
                };
                if let Some(n) = e.note {
                    d = d.with_note(n);
                }
                diags.push(d);
            }
        }
    }
    out
}

/// The diagnostic when a table file's header gives column `i` another unit than the
/// declaration (another dimension, or the same dimension at another scale: the numbers
/// would be read as something they are not).
fn header_mismatch(
    t: &crate::elaborate::Table,
    i: usize,
    header: &HeaderUnit,
    declared: &Unit,
    declared_text: &str,
    policy: UnitsPolicy,
) -> Option<Diagnostic> {
    let column = ["x (first)", "y (second)"][i];
    let why = if header.unit.dim != declared.dim {
        format!(
            "is {} where the declaration's `{declared_text}` is {}",
            header.unit.dim, declared.dim
        )
    } else if (header.unit.scale / declared.scale - 1.0).abs() > 1e-12 {
        // Six significant digits: the factor, not its last binary digits.
        let factor = header.unit.scale / declared.scale;
        format!("is {factor:.6e} times the declaration's `{declared_text}`")
    } else {
        return None;
    };
    let message = format!(
        "table `{}`: the file's header gives the {column} column `{}` the unit `{}`, which {why}",
        t.name, header.name, header.text
    );
    let d = match policy {
        UnitsPolicy::Strict => Diagnostic::error(message, header.span, "the file's unit"),
        UnitsPolicy::Warn => Diagnostic::warning(message, header.span, "the file's unit"),
    };
    Some(
        d.with_label(t.span, format!("declared `{declared_text}` here"))
            .with_note(format!(
                "write `{declared_text}` in the file's header if its numbers are in it, \
                 or convert the column (the values are used as written)"
            )),
    )
}

/// Where `unit` is written inside the declaration at `span` (the declaration itself
/// when it cannot be found).
fn unit_span(sources: &Sources, span: Span, unit: &str) -> Span {
    let Some(file) = sources.files.get(span.file.0 as usize) else {
        return span;
    };
    let decl = file
        .text
        .get(span.start as usize..span.end as usize)
        .unwrap_or("");
    match decl.rfind(unit) {
        Some(i) if !unit.is_empty() => {
            let start = span.start as usize + i;
            Span::new(span.file, start, start + unit.len())
        }
        _ => span,
    }
}

/// The diagnostic for a unit that does not parse.
fn unit_diagnostic(
    sources: &Sources,
    span: Span,
    unit: &str,
    e: &UnitError,
    policy: UnitsPolicy,
) -> Diagnostic {
    let at = unit_span(sources, span, unit);
    let at = if at == span {
        span
    } else {
        Span::new(
            at.file,
            at.start as usize + e.start,
            at.start as usize + e.end.max(e.start + 1),
        )
    };
    let mut d = match policy {
        UnitsPolicy::Strict => Diagnostic::error(e.message.clone(), at, "in this unit"),
        UnitsPolicy::Warn => Diagnostic::warning(e.message.clone(), at, "in this unit"),
    };
    if let Some(n) = &e.note {
        d = d.with_note(n.clone());
    }
    d
}

fn show(f: &Form) -> String {
    match f.dim() {
        Some(d) => d.to_string(),
        None => "of a dimension the model does not fix".to_string(),
    }
}

/// Checks the dimensions of `g` (see the module doc); `sources` locates unit texts.
/// `policy` is the caller's; the model's own `units warn;` relaxes it.
pub fn check(g: &Graph, sources: &Sources, policy: UnitsPolicy) -> (Dimensions, Vec<Diagnostic>) {
    let policy = if g.units_warn {
        UnitsPolicy::Warn
    } else {
        policy
    };
    let mut c = Checker {
        g,
        unknowns: 0,
        checks: Vec::new(),
        diags: Vec::new(),
        params: Vec::new(),
        param_annotated: Vec::new(),
        efforts: Vec::new(),
        integrals: Vec::new(),
        signals: Vec::new(),
        tables: Vec::new(),
        policy,
    };
    for p in &g.params {
        let annotated = p.unit.as_deref().map(|u| (u, parse_unit(u)));
        let form = match annotated {
            Some((_, Ok(u))) => fixed(u.dim),
            Some((text, Err(ref e))) => {
                c.diags
                    .push(unit_diagnostic(sources, p.span, text, e, policy));
                c.fresh()
            }
            None => c.fresh(),
        };
        c.param_annotated
            .push(matches!(annotated, Some((_, Ok(_)))));
        c.params.push(form);
    }
    for _ in &g.bonds {
        let e = c.fresh();
        c.efforts.push(e);
    }
    for _ in &g.integrators {
        let i = c.fresh();
        c.integrals.push(i);
    }
    for t in &g.tables {
        let columns = t.unit.as_deref().map(|u| (u, table_units(u)));
        let header = header_units(t, policy, &mut c.diags);
        let pair = match columns {
            Some((text, Ok((x, y)))) => {
                let declared: Vec<&str> = text.split(',').map(str::trim).collect();
                for (i, (unit, declared_unit)) in [x, y].iter().zip(&declared).enumerate() {
                    if let Some(h) = &header[i] {
                        if let Some(d) = header_mismatch(t, i, h, unit, declared_unit, policy) {
                            c.diags.push(d);
                        }
                    }
                }
                (fixed(x.dim), fixed(y.dim))
            }
            Some((text, Err(e))) => {
                c.diags
                    .push(unit_diagnostic(sources, t.span, text, &e, policy));
                (c.fresh(), c.fresh())
            }
            // Undeclared: the file's header, where it gives a unit, is the declaration.
            None => {
                let [x, y] = header.map(|h| h.map(|h| fixed(h.unit.dim)));
                (
                    x.unwrap_or_else(|| c.fresh()),
                    y.unwrap_or_else(|| c.fresh()),
                )
            }
        };
        c.tables.push(pair);
    }
    for s in &g.signals {
        let ctx = Ctx {
            span: s.span,
            element: None,
            loose: false,
        };
        let f = c.form(&s.expr, ctx);
        c.signals.push(f);
    }
    // Signals first: laws read them (the order of acceptance is by rank, not here).
    c.junctions();
    c.laws();
    c.defaults();
    for (i, it) in g.integrators.iter().enumerate() {
        let ctx = Ctx {
            span: it.span,
            element: None,
            loose: false,
        };
        let rate = c.form(&it.rate, ctx);
        let text = expr_string(g, &it.rate);
        let me = c.integrals[i].clone();
        c.require(
            rate.times(Dim::time()),
            me.clone(),
            format!("`{text}` times time"),
            format!("`integral[{}]`", it.name),
            it.span,
            INNER,
        );
        if !matches!(it.initial, Expr::Num(_)) {
            let fi = c.form(&it.initial, ctx);
            let text = expr_string(g, &it.initial);
            c.require(
                fi,
                me,
                format!("`{text}`"),
                format!("the integral `{}`", it.name),
                it.span,
                LATE,
            );
        }
    }
    for (i, el) in g.elements.iter().enumerate() {
        if let Some(init) = &el.initial {
            if matches!(init, Expr::Num(_)) {
                continue;
            }
            let ctx = Ctx {
                span: el.span,
                element: None,
                loose: false,
            };
            let fi = c.form(init, ctx);
            let text = expr_string(g, init);
            let state = c.state_of(i);
            c.require(
                fi,
                state,
                format!("`{text}`"),
                format!("the initial state of `{}`", el.name),
                el.span,
                LATE,
            );
        }
    }
    let outputs: Vec<Form> = g
        .outputs
        .iter()
        .map(|o| {
            c.form(
                &o.expr,
                Ctx {
                    span: o.span,
                    element: None,
                    loose: false,
                },
            )
        })
        .collect();
    c.solve(outputs)
}

impl Checker<'_> {
    fn junctions(&mut self) {
        for el in &self.g.elements {
            if !matches!(el.kind, ElementKind::Zero | ElementKind::One) {
                continue;
            }
            for pair in el.bonds.windows(2) {
                let (a, b) = (pair[0].0, pair[1].0);
                let (fa, fb) = (self.efforts[a].clone(), self.efforts[b].clone());
                let ta = format!("the effort on bond `{}`", self.g.bonds[a].name);
                let tb = format!("the effort on bond `{}`", self.g.bonds[b].name);
                self.require(fa, fb, ta, tb, el.span, JUNCTION);
            }
        }
    }

    fn laws(&mut self) {
        for (i, el) in self.g.elements.iter().enumerate() {
            let ctx = Ctx {
                span: el.span,
                element: Some(i),
                loose: false,
            };
            let bond = |k: usize| el.bonds.get(k).map(|b| b.0);
            let (Some(b0), b1) = (bond(0), bond(1)) else {
                continue;
            };
            let e0 = self.efforts[b0].clone();
            let f0 = self.flow_of(&e0);
            let name0 = &self.g.bonds[b0].name;
            let (value, expected, what) = match (&el.law, el.kind) {
                (Law::None, _) => continue,
                (Law::Linear(v), ElementKind::Se | ElementKind::MSe) => {
                    (v, e0.clone(), format!("the effort on bond `{name0}`"))
                }
                (Law::Linear(v), ElementKind::Sf | ElementKind::MSf) => (
                    v,
                    f0.clone(),
                    format!("the flow on bond `{name0}` (W / its effort, so that effort × flow is a power)"),
                ),
                (Law::Linear(v), ElementKind::I) => (
                    v,
                    e0.times(Dim::time()).div(&f0),
                    format!("the inertance of I `{}` (effort·time/flow)", el.name),
                ),
                (Law::Linear(v), ElementKind::C) => (
                    v,
                    f0.times(Dim::time()).div(&e0),
                    format!("the compliance of C `{}` (flow·time/effort)", el.name),
                ),
                (Law::Linear(v), ElementKind::R) => (
                    v,
                    e0.div(&f0),
                    format!("the resistance of R `{}` (effort/flow)", el.name),
                ),
                (Law::Linear(v), ElementKind::TF | ElementKind::MTF) => {
                    let Some(b1) = b1 else { continue };
                    (
                        v,
                        self.efforts[b1].div(&e0),
                        format!("the modulus of {:?} `{}` (effort on port 2 / effort on port 1)", el.kind, el.name),
                    )
                }
                (Law::Linear(v), ElementKind::GY | ElementKind::MGY) => {
                    let Some(b1) = b1 else { continue };
                    (
                        v,
                        self.efforts[b1].div(&f0),
                        format!("the modulus of {:?} `{}` (effort on port 2 / flow on port 1)", el.kind, el.name),
                    )
                }
                (Law::Linear(_), _) => continue,
                (Law::Equation { output, expr }, _) => match output {
                    PortVariable::Effort => (expr, e0.clone(), format!("the effort on bond `{name0}`")),
                    PortVariable::Flow => (expr, f0.clone(), format!("the flow on bond `{name0}`")),
                },
            };
            let fv = self.form(value, ctx);
            let text = self.text(value, ctx);
            self.require(fv, expected, format!("`{text}`"), what, el.span, LAW);
        }
    }

    fn defaults(&mut self) {
        for (i, p) in self.g.params.iter().enumerate() {
            if constant(&p.default).is_some() {
                continue;
            }
            let ctx = Ctx {
                span: p.span,
                element: None,
                loose: false,
            };
            let f = self.form(&p.default, ctx);
            let text = expr_string(self.g, &p.default);
            let what = match &p.unit {
                Some(u) if self.param_annotated[i] => {
                    format!("parameter `{}`, declared [{u}],", p.name)
                }
                _ => format!("parameter `{}`", p.name),
            };
            let me = self.params[i].clone();
            self.require(f, me, format!("`{text}`"), what, p.span, DEFAULT);
        }
    }

    fn solve(mut self, outputs: Vec<Form>) -> (Dimensions, Vec<Diagnostic>) {
        let mut checks = std::mem::take(&mut self.checks);
        checks.sort_by_key(|c| c.rank);
        let mut solver = Solver::default();
        for c in &checks {
            if solver.equate(&c.lhs, &c.rhs).is_ok() {
                continue;
            }
            let (l, r) = (solver.reduce(&c.lhs), solver.reduce(&c.rhs));
            let message = match c.rhs_text.strip_suffix(DIMENSIONLESS) {
                Some(what) => format!(
                    "{} is {} but {what} must be dimensionless",
                    c.lhs_text,
                    show(&l)
                ),
                None => format!(
                    "{} is {} but {} is {}",
                    c.lhs_text,
                    show(&l),
                    c.rhs_text,
                    show(&r)
                ),
            };
            let label = "dimensions do not match";
            self.diags.push(match self.policy {
                UnitsPolicy::Strict => Diagnostic::error(message, c.span, label),
                UnitsPolicy::Warn => Diagnostic::warning(message, c.span, label),
            });
        }
        // Only unknown units and contradictions were reported so far.
        let consistent = self.diags.is_empty();
        let dim = |f: &Form| solver.reduce(f).dim();
        for (i, p) in self.g.params.iter().enumerate() {
            if !self.param_annotated[i] && p.unit.is_none() && dim(&self.params[i]).is_none() {
                self.diags.push(
                    Diagnostic::warning(
                        format!(
                            "parameter `{}` has no unit, and the model does not fix its dimension",
                            p.name
                        ),
                        p.span,
                        "no unit",
                    )
                    .with_note(
                        "write its unit after the value, e.g. `[N/m]`, or `[1]` for a ratio",
                    ),
                );
            }
        }
        let dims = Dimensions {
            params: self.params.iter().map(dim).collect(),
            efforts: self.efforts.iter().map(dim).collect(),
            flows: self.efforts.iter().map(|e| dim(&self.flow_of(e))).collect(),
            states: (0..self.g.elements.len())
                .map(|i| match self.g.elements[i].kind {
                    ElementKind::I | ElementKind::C => dim(&self.state_of(i)),
                    _ => None,
                })
                .collect(),
            integrals: self.integrals.iter().map(dim).collect(),
            signals: self.signals.iter().map(dim).collect(),
            outputs: outputs.iter().map(dim).collect(),
            consistent,
        };
        (dims, self.diags)
    }
}

/// Fills `info.units` (states, outputs, parameters, bonds) from the checked dimensions.
pub fn annotate(info: &mut bgc_runtime::ModelInfo, g: &Graph, dims: &Dimensions) {
    let text = |d: Option<&Option<Dim>>| d.copied().flatten().map(|d| d.to_string());
    let states = info
        .states
        .iter()
        .map(|s| match s.element {
            Some(el) => text(dims.states.get(el)),
            None => g
                .integrators
                .iter()
                .position(|i| s.name == i.name)
                .and_then(|i| text(dims.integrals.get(i))),
        })
        .collect();
    let outputs = info
        .outputs
        .iter()
        .map(|o| {
            g.outputs
                .iter()
                .position(|go| &go.name == o)
                .and_then(|i| text(dims.outputs.get(i)))
        })
        .collect();
    let parameters = g
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| p.unit.clone().or_else(|| text(dims.params.get(i))))
        .collect();
    let bonds = (0..info.bonds.len())
        .map(|b| bgc_runtime::BondUnits {
            effort: text(dims.efforts.get(b)),
            flow: text(dims.flows.get(b)),
        })
        .collect();
    info.units = bgc_runtime::QuantityUnits {
        states,
        outputs,
        parameters,
        bonds,
    };
}
