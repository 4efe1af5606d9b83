//! Parsing: `.bg` text to a syntax tree with spans.
//!
//! Guarantees: [`parse`] never panics and terminates on any input (binary data,
//! truncated files, megabytes of text). Bracket nesting deeper than [`MAX_NESTING`] and
//! expressions deeper than [`MAX_EXPR_DEPTH`] are refused with a diagnostic before they
//! can exhaust the stack of this or a later stage. A syntax error names what was
//! expected at the position where parsing stopped. On success every node carries the
//! span of its text.

pub mod ast;
pub mod comments;

use crate::diagnostic::{Diagnostic, FileId, Span};
use crate::expr::BinOp;
use ast::*;
use bgc_runtime::ElementKind;
use pest::iterators::Pair;
use pest::Parser as _;

#[derive(pest_derive::Parser)]
#[grammar = "../bg.pest"]
struct BgParser;

/// Deepest nesting of `(`, `[` and `{` accepted.
pub const MAX_NESTING: usize = 256;
/// Deepest expression tree accepted (operator chains count: `1+1+...+1` is a chain of
/// that many operations). Later stages walk expressions recursively; this bound keeps
/// them far from the stack limit.
pub const MAX_EXPR_DEPTH: usize = 256;

/// Parses one file. Returns the syntax tree when there was no syntax error, and every
/// diagnostic found.
pub fn parse(file: FileId, text: &str) -> (Option<ast::File>, Vec<Diagnostic>) {
    if let Some(diag) = check_nesting(file, text) {
        return (None, vec![diag]);
    }
    crate::diagnostic::with_big_stack(file, || parse_unchecked(file, text))
}

fn parse_unchecked(file: FileId, text: &str) -> (Option<ast::File>, Vec<Diagnostic>) {
    match BgParser::parse(Rule::file, text) {
        Ok(mut pairs) => {
            let mut b = Builder {
                file,
                diags: Vec::new(),
                too_deep_reported: false,
            };
            let items = match pairs.next() {
                Some(p) => b.file(p),
                None => Vec::new(),
            };
            let ok = b.diags.iter().all(|d| !d.is_error());
            (ok.then_some(ast::File { items }), b.diags)
        }
        Err(e) => (None, recover(file, text, e)),
    }
}

/// Input larger than this gets only its first syntax error (recovery re-parses).
const RECOVERY_MAX_LEN: usize = 1 << 20;
/// Most syntax errors reported for one file.
const RECOVERY_MAX_ERRORS: usize = 20;

/// After a syntax error, blanks the statement that failed (keeping line breaks, so
/// positions stay) and parses again, to report the later syntax errors of the file
/// too. Stops when the file parses, the error does not move forward, or at the
/// limits above.
fn recover(file: FileId, text: &str, first: pest::error::Error<Rule>) -> Vec<Diagnostic> {
    let mut diags = vec![syntax_error(file, text, &first)];
    if text.len() > RECOVERY_MAX_LEN {
        return diags;
    }
    let mut buf: Vec<u8> = text.as_bytes().to_vec();
    let mut err = first;
    let mut last = None;
    while diags.len() < RECOVERY_MAX_ERRORS {
        let pos = match err.location {
            pest::error::InputLocation::Pos(p) => p,
            pest::error::InputLocation::Span((p, _)) => p,
        };
        if pos >= buf.len() || last.is_some_and(|l| pos <= l) {
            break;
        }
        last = Some(pos);
        // From the start of the failing statement to its `;` (or before the `}` that
        // closes its block).
        let start = buf[..pos]
            .iter()
            .rposition(|c| matches!(c, b';' | b'{' | b'}'))
            .map_or(0, |i| i + 1);
        let end = match buf[pos..].iter().position(|c| matches!(c, b';' | b'}')) {
            Some(i) if buf[pos + i] == b';' => pos + i + 1,
            // An unfinished statement before a `}`: drop the statement, keep the `}`.
            Some(0) if buf[start..pos].iter().any(|c| !c.is_ascii_whitespace()) => pos,
            Some(0) => pos + 1,
            Some(i) => pos + i,
            None => buf.len(),
        };
        for c in &mut buf[start..end] {
            if *c != b'\n' {
                *c = b' ';
            }
        }
        // Blanking whole bytes of ASCII keeps UTF-8 valid only if no multi-byte
        // character was cut: a non-ASCII byte becomes a space, as does the rest of it.
        let Ok(again) = std::str::from_utf8(&buf) else {
            break;
        };
        match BgParser::parse(Rule::file, again) {
            Ok(_) => break,
            Err(e) => {
                diags.push(syntax_error(file, text, &e));
                err = e;
            }
        }
    }
    diags
}

/// Calls `visit(offset, opens)` for every bracket of `text` outside comments and
/// strings, in order, until `visit` returns `false`.
fn scan_brackets(text: &str, mut visit: impl FnMut(usize, bool) -> bool) {
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i < bytes.len() && !(bytes[i] == b'*' && bytes.get(i + 1) == Some(&b'/')) {
                    i += 1;
                }
                i += 1;
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'(' | b'[' | b'{' if !visit(i, true) => return,
            b')' | b']' | b'}' if !visit(i, false) => return,
            _ => {}
        }
        i += 1;
    }
}

/// Refuses input whose brackets nest too deep for a recursive-descent parser.
/// Comments and strings are skipped so that their brackets do not count.
fn check_nesting(file: FileId, text: &str) -> Option<Diagnostic> {
    let mut depth = 0usize;
    let mut too_deep = None;
    scan_brackets(text, |i, opens| {
        if !opens {
            depth = depth.saturating_sub(1);
            return true;
        }
        depth += 1;
        if depth > MAX_NESTING {
            too_deep = Some(i);
            return false;
        }
        true
    });
    too_deep.map(|i| {
        Diagnostic::error(
            format!("brackets nested more than {MAX_NESTING} deep"),
            Span::new(file, i, i + 1),
            "too deep",
        )
        .with_note("split the expression with `signal`s")
    })
}

/// The offset of the innermost bracket still open at the end of `text` (comments and
/// strings skipped).
fn unclosed_bracket(text: &str) -> Option<usize> {
    let mut open: Vec<usize> = Vec::new();
    scan_brackets(text, |i, opens| {
        if opens {
            open.push(i);
        } else {
            open.pop();
        }
        true
    });
    open.pop()
}

/// What a rule stands for in an "expected ..." message.
fn describe(rule: Rule) -> &'static str {
    match rule {
        Rule::semi => "`;`",
        Rule::assign => "`=`",
        Rule::lparen => "`(`",
        Rule::rparen => "`)`",
        Rule::lbrace => "`{`",
        Rule::rbrace => "`}`",
        Rule::lbracket => "`[`",
        Rule::rbracket => "`]`",
        Rule::comma => "`,`",
        Rule::colon => "`:`",
        Rule::arrow => "`->`",
        Rule::range_op => "`..` or `..=`",
        Rule::EOI => "end of file",
        Rule::import => "`import`",
        Rule::const_decl => "`const`",
        Rule::submodel => "`submodel`",
        Rule::model => "`model`",
        Rule::ident | Rule::decl_name | Rule::segment => "a name",
        Rule::path => "a name",
        Rule::port_number => "a port number",
        Rule::string | Rule::string_inner => "a string",
        Rule::inline_table => "an inline table `[(x, y), ...]`",
        Rule::table_row => "a table row `(x, y)`",
        Rule::unit | Rule::unit_text => "a unit `[...]`",
        Rule::units_mode => "`strict` or `warn`",
        Rule::number => "a number",
        Rule::kind => "an element kind",
        Rule::law | Rule::linear_law | Rule::equation_law => "a law (`= value` or `: e = ...`)",
        Rule::beam_body => "`{`",
        Rule::point_decl => "`point`",
        Rule::arg_list | Rule::arg => "an argument `name = value`",
        Rule::port_list => "a port name",
        Rule::or_op | Rule::and_op | Rule::cmp_op | Rule::add_op | Rule::mul_op | Rule::pow_op => {
            "an operator"
        }
        Rule::unary_op
        | Rule::expr
        | Rule::or_expr
        | Rule::and_expr
        | Rule::cmp_expr
        | Rule::add_expr
        | Rule::mul_expr
        | Rule::unary
        | Rule::power
        | Rule::pow_rhs
        | Rule::paren
        | Rule::call => "an expression",
        Rule::index => "an index `[...]`",
        Rule::param_decl
        | Rule::input_decl
        | Rule::table_decl
        | Rule::signal_decl
        | Rule::output_decl
        | Rule::init_decl
        | Rule::init_equilibrium
        | Rule::units_decl
        | Rule::group_decl
        | Rule::for_loop
        | Rule::beam_decl
        | Rule::element_decl
        | Rule::instance_decl
        | Rule::bond_decl => "a statement",
        Rule::block => "`{`",
        _ => "a declaration",
    }
}

fn syntax_error(file: FileId, text: &str, e: &pest::error::Error<Rule>) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let (start, end) = match e.location {
        InputLocation::Pos(p) => (p, p),
        InputLocation::Span((s, e)) => (s, e),
    };
    // Point at the offending character (or the end of the file).
    let end = if end > start {
        end
    } else {
        text[start..]
            .chars()
            .next()
            .map_or(start, |c| start + c.len_utf8())
    };
    let span = Span::new(file, start, end);
    let found = match text[start..].chars().next() {
        None => "end of file".to_string(),
        Some(c) if c.is_whitespace() => "whitespace".to_string(),
        Some(_) => {
            let word: String = text[start..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .take(40)
                .collect();
            if word.is_empty() {
                format!(
                    "`{}`",
                    text[start..].chars().next().unwrap_or(' ').escape_debug()
                )
            } else {
                format!("`{word}`")
            }
        }
    };
    match &e.variant {
        ErrorVariant::ParsingError {
            positives,
            negatives: _,
        } => {
            let mut wanted: Vec<&str> = Vec::new();
            for r in positives {
                let d = describe(*r);
                if !wanted.contains(&d) {
                    wanted.push(d);
                }
            }
            // At the start of a statement every statement form is possible; say so
            // once instead of listing the first token of each.
            if wanted.contains(&"a statement") {
                wanted.retain(|w| !matches!(*w, "an element kind" | "`const`" | "a name"));
            }
            let expected = match wanted.len() {
                0 => "something else".to_string(),
                1 => wanted[0].to_string(),
                n => format!("{} or {}", wanted[..n - 1].join(", "), wanted[n - 1]),
            };
            let mut d = Diagnostic::error(
                format!("syntax error: expected {expected}, found {found}"),
                span,
                format!("expected {expected}"),
            );
            // At the end of the file, show the bracket that was never closed.
            if start >= text.len() {
                if let Some(open) = unclosed_bracket(text) {
                    d = d.with_label(Span::new(file, open, open + 1), "this is never closed");
                }
            }
            // A missing `;` is found at the next statement; show where it belongs.
            if wanted.contains(&"`;`") {
                let before = text[..start].trim_end();
                if before.len() < start
                    && !before.is_empty()
                    && text[before.len()..start].contains('\n')
                {
                    let c = before.chars().next_back().map_or(1, char::len_utf8);
                    d = d.with_label(
                        Span::new(file, before.len() - c, before.len()),
                        "perhaps a `;` is missing after this",
                    );
                }
            }
            d
        }
        ErrorVariant::CustomError { message } => {
            Diagnostic::error(format!("syntax error: {message}"), span, "here")
        }
    }
}

struct Builder {
    file: FileId,
    diags: Vec<Diagnostic>,
    /// One "too deep" error is enough (a huge expression would give thousands).
    too_deep_reported: bool,
}

fn is_punct(r: Rule) -> bool {
    matches!(
        r,
        Rule::semi
            | Rule::assign
            | Rule::lparen
            | Rule::rparen
            | Rule::lbrace
            | Rule::rbrace
            | Rule::lbracket
            | Rule::rbracket
            | Rule::comma
            | Rule::colon
            | Rule::arrow
            | Rule::EOI
    )
}

/// The meaningful children of a pair (punctuation dropped).
fn kids<'i>(p: &Pair<'i, Rule>) -> Vec<Pair<'i, Rule>> {
    p.clone()
        .into_inner()
        .filter(|c| !is_punct(c.as_rule()))
        .collect()
}

impl Builder {
    fn span(&self, p: &Pair<Rule>) -> Span {
        let s = p.as_span();
        Span::new(self.file, s.start(), s.end())
    }

    fn file(&mut self, p: Pair<Rule>) -> Vec<Item> {
        let mut items = Vec::new();
        for c in kids(&p) {
            let span = self.span(&c);
            match c.as_rule() {
                Rule::import => {
                    let s = kids(&c).into_iter().next();
                    let path = s.map(|s| self.string(s)).unwrap_or_default();
                    items.push(Item::Import { path, span });
                }
                Rule::const_decl => items.push(Item::Const(self.const_decl(c))),
                Rule::submodel => items.push(Item::Submodel(self.block_def(c, true))),
                Rule::model => items.push(Item::Model(self.block_def(c, false))),
                _ => {}
            }
        }
        items
    }

    fn string(&mut self, p: Pair<Rule>) -> String {
        p.into_inner()
            .next()
            .map(|s| s.as_str().to_string())
            .unwrap_or_default()
    }

    fn ident(&self, p: Pair<Rule>) -> Ident {
        Ident {
            name: p.as_str().to_string(),
            span: self.span(&p),
        }
    }

    fn const_decl(&mut self, p: Pair<Rule>) -> ConstDecl {
        let span = self.span(&p);
        let mut k = kids(&p).into_iter();
        let name = self.ident(k.next().expect("grammar: const name"));
        let value = self.expr(k.next().expect("grammar: const value"));
        ConstDecl { name, value, span }
    }

    fn block_def(&mut self, p: Pair<Rule>, has_ports: bool) -> Block {
        let span = self.span(&p);
        let mut name = None;
        let mut ports = Vec::new();
        let mut body = Vec::new();
        for c in kids(&p) {
            match c.as_rule() {
                Rule::ident => name = Some(self.ident(c)),
                Rule::port_list => {
                    ports = kids(&c).into_iter().map(|i| self.ident(i)).collect();
                }
                Rule::block => body = self.stmts(c),
                _ => {}
            }
        }
        let _ = has_ports;
        Block {
            name: name.expect("grammar: block name"),
            ports,
            body,
            span,
        }
    }

    fn stmts(&mut self, p: Pair<Rule>) -> Vec<Stmt> {
        kids(&p).into_iter().filter_map(|c| self.stmt(c)).collect()
    }

    fn decl_name(&mut self, p: Pair<Rule>) -> DeclName {
        let span = self.span(&p);
        let mut k = p.into_inner();
        let ident = self.ident(k.next().expect("grammar: name"));
        let indices = k
            .filter(|c| c.as_rule() == Rule::index)
            .filter_map(|c| kids(&c).into_iter().next())
            .map(|e| self.expr(e))
            .collect();
        DeclName {
            ident,
            indices,
            span,
        }
    }

    fn path(&mut self, p: Pair<Rule>) -> Path {
        let span = self.span(&p);
        let mut segments = Vec::new();
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::segment => segments.push(Segment::Name(self.decl_name(c))),
                Rule::port_number => {
                    let s = self.span(&c);
                    match c.as_str().parse::<u32>() {
                        Ok(n) => segments.push(Segment::Port(n, s)),
                        Err(_) => {
                            self.diags
                                .push(Diagnostic::error("port number too large", s, "here"));
                            segments.push(Segment::Port(0, s));
                        }
                    }
                }
                _ => {}
            }
        }
        Path { segments, span }
    }

    fn args(&mut self, p: Pair<Rule>) -> Vec<Arg> {
        kids(&p)
            .into_iter()
            .map(|a| {
                let span = self.span(&a);
                let mut k = kids(&a).into_iter();
                let name = self.ident(k.next().expect("grammar: arg name"));
                let value = self.expr(k.next().expect("grammar: arg value"));
                Arg { name, value, span }
            })
            .collect()
    }

    fn stmt(&mut self, p: Pair<Rule>) -> Option<Stmt> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let k = kids(&p);
        let mut k = k.into_iter();
        Some(match rule {
            Rule::param_decl => {
                let name = self.decl_name(k.next()?);
                let default = self.expr(k.next()?);
                let unit = k
                    .next()
                    .and_then(|u| u.into_inner().next())
                    .map(|t| t.as_str().trim().to_string());
                Stmt::Param {
                    name,
                    default,
                    unit,
                    span,
                }
            }
            Rule::input_decl => Stmt::Input {
                name: self.decl_name(k.next()?),
                span,
            },
            Rule::const_decl => Stmt::Const(self.const_decl(p)),
            Rule::table_decl => {
                let name = self.decl_name(k.next()?);
                let src = k.next()?;
                let source = if src.as_rule() == Rule::string {
                    let s = self.span(&src);
                    TableSource::File {
                        path: self.string(src),
                        span: s,
                    }
                } else {
                    let rows = kids(&src)
                        .into_iter()
                        .filter_map(|row| {
                            let mut r = kids(&row).into_iter();
                            let x = self.expr(r.next()?);
                            let y = self.expr(r.next()?);
                            Some((x, y))
                        })
                        .collect();
                    TableSource::Inline(rows)
                };
                let unit = k
                    .find(|u| u.as_rule() == Rule::unit)
                    .and_then(|u| u.into_inner().next())
                    .map(|t| t.as_str().trim().to_string());
                Stmt::Table {
                    name,
                    source,
                    unit,
                    span,
                }
            }
            Rule::signal_decl => Stmt::Signal {
                name: self.decl_name(k.next()?),
                expr: self.expr(k.next()?),
                span,
            },
            Rule::output_decl => Stmt::Output {
                name: self.decl_name(k.next()?),
                expr: self.expr(k.next()?),
                span,
            },
            Rule::init_equilibrium => Stmt::InitEquilibrium { span },
            Rule::units_decl => Stmt::Units {
                warn: k.next()?.as_str() == "warn",
                span,
            },
            Rule::init_decl => Stmt::Init {
                target: self.path(k.next()?),
                expr: self.expr(k.next()?),
                span,
            },
            Rule::group_decl => Stmt::Group {
                name: self.decl_name(k.next()?),
                members: k.map(|m| self.path(m)).collect(),
                span,
            },
            Rule::for_loop => {
                let var = self.ident(k.next()?);
                let from = self.expr(k.next()?);
                let inclusive = k.next()?.as_str() == "..=";
                let to = self.expr(k.next()?);
                let body = self.stmts(k.next()?);
                Stmt::For {
                    var,
                    from,
                    to,
                    inclusive,
                    body,
                    span,
                }
            }
            Rule::beam_decl => {
                let name = self.decl_name(k.next()?);
                let mut args = Vec::new();
                let mut points = Vec::new();
                for c in k {
                    match c.as_rule() {
                        Rule::arg_list => args = self.args(c),
                        Rule::beam_body => {
                            for pt in kids(&c) {
                                let span = self.span(&pt);
                                let mut q = kids(&pt).into_iter();
                                let name = self.ident(q.next()?);
                                let at = self.expr(q.next()?);
                                points.push(Point { name, at, span });
                            }
                        }
                        _ => {}
                    }
                }
                Stmt::Beam {
                    name,
                    args,
                    points,
                    span,
                }
            }
            Rule::element_decl => {
                let kp = k.next()?;
                let kind_span = self.span(&kp);
                // The grammar admits only element keywords here.
                let kind = ElementKind::from_keyword(kp.as_str()).unwrap_or(ElementKind::One);
                let name = self.decl_name(k.next()?);
                let law = match k.next() {
                    None => LawSyntax::None,
                    Some(l) => {
                        let inner = l.into_inner().next()?;
                        let mut q = kids(&inner).into_iter();
                        if inner.as_rule() == Rule::linear_law {
                            LawSyntax::Linear(self.expr(q.next()?))
                        } else {
                            let output = self.ident(q.next()?);
                            let expr = self.expr(q.next()?);
                            LawSyntax::Equation { output, expr }
                        }
                    }
                };
                Stmt::Element {
                    kind,
                    kind_span,
                    name,
                    law,
                    span,
                }
            }
            Rule::instance_decl => {
                let submodel = self.ident(k.next()?);
                let name = self.decl_name(k.next()?);
                let args = k.next().map(|a| self.args(a)).unwrap_or_default();
                Stmt::Instance {
                    submodel,
                    name,
                    args,
                    span,
                }
            }
            Rule::bond_decl => {
                let mut name = None;
                let mut chain = Vec::new();
                for c in k {
                    match c.as_rule() {
                        Rule::ident => name = Some(self.ident(c)),
                        Rule::path => chain.push(self.path(c)),
                        _ => {}
                    }
                }
                Stmt::Bond { name, chain, span }
            }
            _ => return None,
        })
    }

    fn too_deep(&mut self, span: Span) -> Expr {
        // Point at the start only: the expression may be megabytes long.
        let span = Span {
            end: span.start.saturating_add(1).min(span.end),
            ..span
        };
        if !self.too_deep_reported {
            self.too_deep_reported = true;
            self.diags.push(
                Diagnostic::error(
                    format!("expression nested more than {MAX_EXPR_DEPTH} deep"),
                    span,
                    "too deep",
                )
                .with_note("split the expression with `signal`s"),
            );
        }
        Expr {
            kind: ExprKind::Num(0.0),
            span,
        }
    }

    /// Builds a binary node, refusing trees deeper than [`MAX_EXPR_DEPTH`].
    fn bin(&mut self, op: BinOp, a: Expr, b: Expr, da: usize, db: usize) -> (Expr, usize) {
        let span = a.span.to(b.span);
        let d = 1 + da.max(db);
        if d > MAX_EXPR_DEPTH {
            return (self.too_deep(span), 1);
        }
        (
            Expr {
                kind: ExprKind::Bin(op, Box::new(a), Box::new(b)),
                span,
            },
            d,
        )
    }

    fn expr(&mut self, p: Pair<Rule>) -> Expr {
        self.expr_d(p).0
    }

    /// An expression and its depth.
    fn expr_d(&mut self, p: Pair<Rule>) -> (Expr, usize) {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::expr | Rule::paren => match kids(&p).into_iter().next() {
                Some(c) => self.expr_d(c),
                None => (
                    Expr {
                        kind: ExprKind::Num(0.0),
                        span,
                    },
                    1,
                ),
            },
            Rule::or_expr | Rule::and_expr | Rule::cmp_expr | Rule::add_expr | Rule::mul_expr => {
                // Left fold of `operand (op operand)*`.
                let mut it = p.into_inner();
                let first = it.next().expect("grammar: operand");
                let (mut acc, mut depth) = self.expr_d(first);
                while let (Some(op), Some(rhs)) = (it.next(), it.next()) {
                    let op = match op.as_str() {
                        "||" => BinOp::Or,
                        "&&" => BinOp::And,
                        "<" => BinOp::Lt,
                        "<=" => BinOp::Le,
                        ">" => BinOp::Gt,
                        ">=" => BinOp::Ge,
                        "==" => BinOp::Eq,
                        "!=" => BinOp::Ne,
                        "+" => BinOp::Add,
                        "-" => BinOp::Sub,
                        "*" => BinOp::Mul,
                        _ => BinOp::Div,
                    };
                    let (b, db) = self.expr_d(rhs);
                    (acc, depth) = self.bin(op, acc, b, depth, db);
                }
                (acc, depth)
            }
            Rule::unary | Rule::pow_rhs => {
                let parts: Vec<Pair<Rule>> = p.into_inner().collect();
                let (ops, operand) = parts.split_at(parts.len().saturating_sub(1));
                let Some(operand) = operand.first() else {
                    return (
                        Expr {
                            kind: ExprKind::Num(0.0),
                            span,
                        },
                        1,
                    );
                };
                let (mut e, mut d) = self.expr_d(operand.clone());
                for op in ops.iter().rev() {
                    d += 1;
                    if d > MAX_EXPR_DEPTH {
                        return (self.too_deep(span), 1);
                    }
                    let s = self.span(op).to(e.span);
                    e = match op.as_str() {
                        "-" => Expr {
                            kind: ExprKind::Neg(Box::new(e)),
                            span: s,
                        },
                        "!" => Expr {
                            kind: ExprKind::Not(Box::new(e)),
                            span: s,
                        },
                        _ => e,
                    };
                }
                (e, d)
            }
            Rule::power => {
                // Right fold: a ^ b ^ c = a ^ (b ^ c).
                let operands: Vec<Pair<Rule>> = p
                    .into_inner()
                    .filter(|c| c.as_rule() != Rule::pow_op)
                    .collect();
                let mut acc: Option<(Expr, usize)> = None;
                for o in operands.into_iter().rev() {
                    let is_rhs = o.as_rule() == Rule::pow_rhs;
                    if is_rhs {
                        // pow_rhs = unary_op* primary: the prefix applies to primary ^ acc.
                        let parts: Vec<Pair<Rule>> = o.into_inner().collect();
                        let (ops, prim) = parts.split_at(parts.len().saturating_sub(1));
                        let Some(prim) = prim.first() else { continue };
                        let (mut e, mut d) = self.expr_d(prim.clone());
                        if let Some((r, dr)) = acc.take() {
                            (e, d) = self.bin(BinOp::Pow, e, r, d, dr);
                        }
                        for op in ops.iter().rev() {
                            d += 1;
                            if d > MAX_EXPR_DEPTH {
                                return (self.too_deep(span), 1);
                            }
                            let s = self.span(op).to(e.span);
                            e = match op.as_str() {
                                "-" => Expr {
                                    kind: ExprKind::Neg(Box::new(e)),
                                    span: s,
                                },
                                "!" => Expr {
                                    kind: ExprKind::Not(Box::new(e)),
                                    span: s,
                                },
                                _ => e,
                            };
                        }
                        acc = Some((e, d));
                    } else {
                        let (mut e, mut d) = self.expr_d(o);
                        if let Some((r, dr)) = acc.take() {
                            (e, d) = self.bin(BinOp::Pow, e, r, d, dr);
                        }
                        acc = Some((e, d));
                    }
                }
                acc.unwrap_or((
                    Expr {
                        kind: ExprKind::Num(0.0),
                        span,
                    },
                    1,
                ))
            }
            Rule::number => {
                let v = p.as_str().parse::<f64>().unwrap_or(f64::NAN);
                if !v.is_finite() {
                    // `1e999` overflows to infinity: refused, not carried as `inf`.
                    self.diags.push(
                        Diagnostic::error(
                            format!("the number `{}` is not a finite 64-bit value", p.as_str()),
                            span,
                            "too large",
                        )
                        .with_note("numbers must lie within about ±1.8e308"),
                    );
                }
                (
                    Expr {
                        kind: ExprKind::Num(v),
                        span,
                    },
                    1,
                )
            }
            Rule::path => {
                let path = self.path(p);
                (
                    Expr {
                        kind: ExprKind::Path(path),
                        span,
                    },
                    1,
                )
            }
            Rule::call => {
                let mut k = kids(&p).into_iter();
                let name = self.ident(k.next().expect("grammar: function name"));
                let mut depth = 1;
                let args: Vec<Expr> = k
                    .map(|a| {
                        let (e, d) = self.expr_d(a);
                        depth = depth.max(d + 1);
                        e
                    })
                    .collect();
                if depth > MAX_EXPR_DEPTH {
                    return (self.too_deep(span), 1);
                }
                (
                    Expr {
                        kind: ExprKind::Call(name, args),
                        span,
                    },
                    depth,
                )
            }
            _ => (
                Expr {
                    kind: ExprKind::Num(0.0),
                    span,
                },
                1,
            ),
        }
    }
}
