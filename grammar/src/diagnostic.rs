//! Diagnostics: what every stage returns instead of stopping at the first problem.
//!
//! A [`Diagnostic`] points into a source file through a [`Span`]; [`Sources`] holds
//! the text of every file that was read (models, imported libraries, CSV tables), so
//! that rendering can show the file, line, column and a labelled excerpt.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Index of a file in [`Sources`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct FileId(pub u32);

/// A byte range in one source file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Span {
    pub file: FileId,
    pub start: u32,
    pub end: u32,
}

impl Span {
    pub fn new(file: FileId, start: usize, end: usize) -> Self {
        Span {
            file,
            start: start as u32,
            end: end as u32,
        }
    }
    /// The smallest span that covers both (same file assumed).
    pub fn to(self, other: Span) -> Span {
        Span {
            file: self.file,
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Severity {
    Error,
    Warning,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diagnostic {
    pub severity: Severity,
    pub message: String,
    /// The main location, labelled with what is wrong there.
    pub primary: Label,
    /// Other places that explain it (the earlier definition, the other bond, ...).
    pub secondary: Vec<Label>,
    /// Extra lines: how to fix it, "did you mean", the cycle in order.
    pub notes: Vec<String>,
}

impl Diagnostic {
    pub fn error(message: impl Into<String>, span: Span, label: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Error,
            message: message.into(),
            primary: Label {
                span,
                message: label.into(),
            },
            secondary: Vec::new(),
            notes: Vec::new(),
        }
    }
    pub fn warning(message: impl Into<String>, span: Span, label: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(message, span, label)
        }
    }
    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Self {
        self.secondary.push(Label {
            span,
            message: message.into(),
        });
        self
    }
    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// True when any of the diagnostics is an error.
pub fn has_errors(diagnostics: &[Diagnostic]) -> bool {
    diagnostics.iter().any(Diagnostic::is_error)
}

/// One file that was read.
#[derive(Clone, Debug)]
pub struct SourceFile {
    pub path: PathBuf,
    pub text: String,
}

/// Every file read while compiling a model.
#[derive(Clone, Debug, Default)]
pub struct Sources {
    pub files: Vec<SourceFile>,
}

impl Sources {
    pub fn add(&mut self, path: impl AsRef<Path>, text: String) -> FileId {
        self.files.push(SourceFile {
            path: path.as_ref().to_path_buf(),
            text,
        });
        FileId(self.files.len() as u32 - 1)
    }
    pub fn get(&self, id: FileId) -> &SourceFile {
        &self.files[id.0 as usize]
    }
    /// 1-based line and column of a byte offset.
    pub fn line_column(&self, file: FileId, offset: u32) -> (usize, usize) {
        let text = &self.get(file).text;
        let offset = (offset as usize).min(text.len());
        let before = &text[..floor_char_boundary(text, offset)];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, column)
    }
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Source lines longer than this many bytes are shown as windows around the labels
/// ([`render_diagnostics`]): a 5 MB line is never reprinted.
pub const EXCERPT_LINE_LIMIT: usize = 240;
/// Bytes kept on each side of a label's start and end in a clipped line.
const EXCERPT_WINDOW: usize = 60;
/// Messages, labels and notes longer than this many bytes (a huge name quoted in
/// them) are cut with an ellipsis.
pub const MESSAGE_LIMIT: usize = 400;

/// `text` cut to at most `limit` bytes (on a character boundary) with `…` when it was
/// longer.
pub fn clip_text(text: &str, limit: usize) -> String {
    if text.len() <= limit {
        return text.to_string();
    }
    format!("{}…", &text[..floor_char_boundary(text, limit)])
}

/// Renders diagnostics as text in the compiler style (file:line:column, a labelled
/// source excerpt, notes), without colour. Spans are clamped to their file, so a stale
/// or out-of-range span cannot make rendering fail. Lines longer than
/// [`EXCERPT_LINE_LIMIT`] are shown as windows around the labels joined by `…` (the
/// location still gives the real line and column), and messages longer than
/// [`MESSAGE_LIMIT`] are cut. Control and bidirectional formatting characters of the
/// model's text are written as `\u{XXXX}` escapes (`bgc_runtime::text`).
pub fn render_diagnostics(sources: &Sources, diags: &[Diagnostic]) -> String {
    use codespan_reporting::diagnostic as cs;
    use codespan_reporting::term;

    let clamp = |s: Span| -> Option<(usize, usize, usize)> {
        let text = &sources.files.get(s.file.0 as usize)?.text;
        if text.is_empty() {
            // Nothing to show (an unreadable file): the message says it all.
            return None;
        }
        let start = floor_char_boundary(text, (s.start as usize).min(text.len()));
        let end = floor_char_boundary(text, (s.end as usize).min(text.len())).max(start);
        Some((s.file.0 as usize, start, end))
    };
    // Every labelled offset per file: the windows of long lines are built around them.
    let mut points: Vec<Vec<usize>> = vec![Vec::new(); sources.files.len()];
    for d in diags {
        for l in std::iter::once(&d.primary).chain(&d.secondary) {
            if let Some((f, a, b)) = clamp(l.span) {
                points[f].extend([a, b]);
            }
        }
    }
    let files = Excerpts {
        views: sources
            .files
            .iter()
            .zip(&mut points)
            .map(|(f, p)| {
                p.sort_unstable();
                p.dedup();
                Excerpt::new(f, p)
            })
            .collect(),
    };
    let config = term::Config::default();
    let mut out = String::new();
    for d in diags {
        let severity = match d.severity {
            Severity::Error => cs::Severity::Error,
            Severity::Warning => cs::Severity::Warning,
        };
        let view_range = |f: usize, a: usize, b: usize| {
            let v = &files.views[f];
            v.to_view(a)..v.to_view(b)
        };
        let mut labels = Vec::new();
        if let Some((f, a, b)) = clamp(d.primary.span) {
            labels.push(
                cs::Label::primary(f, view_range(f, a, b))
                    .with_message(clip_text(&d.primary.message, MESSAGE_LIMIT)),
            );
        }
        for l in &d.secondary {
            if let Some((f, a, b)) = clamp(l.span) {
                labels.push(
                    cs::Label::secondary(f, view_range(f, a, b))
                        .with_message(clip_text(&l.message, MESSAGE_LIMIT)),
                );
            }
        }
        let diag = cs::Diagnostic::new(severity)
            .with_message(clip_text(&d.message, MESSAGE_LIMIT))
            .with_labels(labels)
            .with_notes(
                d.notes
                    .iter()
                    .map(|n| clip_text(n, MESSAGE_LIMIT))
                    .collect(),
            );
        match term::emit_into_string(&config, &files, &diag) {
            Ok(s) => out.push_str(&s),
            Err(_) => {
                // Fall back to one line (only reachable with inconsistent sources).
                out.push_str(&format!(
                    "{:?}: {}\n",
                    d.severity,
                    clip_text(&d.message, MESSAGE_LIMIT)
                ));
            }
        }
    }
    // Messages and excerpts quote the model's text: nothing in it may reorder or hide
    // what the reader sees.
    bgc_runtime::text::escape_controls(&out)
}

/// The text of one file as the renderer sees it: short lines as they are, long lines
/// cut to windows around the labelled offsets, with a map back to the real offsets.
struct Excerpt<'a> {
    name: String,
    original: &'a str,
    /// Start of every line of `original`.
    original_lines: Vec<usize>,
    text: String,
    /// Start of every line of `text` (as many as `original_lines`).
    lines: Vec<usize>,
    /// Kept pieces: (offset in `original`, offset in `text`, length), in order.
    pieces: Vec<(usize, usize, usize)>,
}

impl<'a> Excerpt<'a> {
    fn new(file: &'a SourceFile, points: &[usize]) -> Self {
        let original = file.text.as_str();
        let mut e = Excerpt {
            name: file.path.display().to_string(),
            original,
            original_lines: Vec::new(),
            text: String::new(),
            lines: Vec::new(),
            pieces: Vec::new(),
        };
        if points.is_empty() {
            // No label in this file: the renderer never reads it.
            e.original_lines.push(0);
            e.lines.push(0);
            return e;
        }
        let mut start = 0;
        for raw in original.split_inclusive('\n') {
            e.original_lines.push(start);
            e.lines.push(e.text.len());
            let content = raw.trim_end_matches(['\n', '\r']);
            if content.len() <= EXCERPT_LINE_LIMIT {
                e.keep(start, raw.len());
            } else {
                let end = start + content.len();
                // Windows around the labelled offsets on this line (or its start).
                let here = &points
                    [points.partition_point(|&p| p < start)..points.partition_point(|&p| p <= end)];
                let mut windows: Vec<(usize, usize)> = Vec::new();
                let line_start = [start];
                for &p in if here.is_empty() {
                    &line_start[..]
                } else {
                    here
                } {
                    let a =
                        floor_char_boundary(original, p.saturating_sub(EXCERPT_WINDOW).max(start));
                    let b = ceil_char_boundary(original, (p + EXCERPT_WINDOW).min(end));
                    match windows.last_mut() {
                        Some(w) if a <= w.1 => w.1 = w.1.max(b),
                        _ => windows.push((a, b)),
                    }
                }
                let mut at = start;
                for (a, b) in windows {
                    if a > at {
                        e.text.push('…');
                    }
                    e.keep(a, b - a);
                    at = b;
                }
                if at < end {
                    e.text.push('…');
                }
                // The line ending as it was.
                e.keep(end, raw.len() - content.len());
            }
            start += raw.len();
        }
        if original.is_empty() || original.ends_with('\n') {
            e.original_lines.push(original.len());
            e.lines.push(e.text.len());
        }
        e
    }

    fn keep(&mut self, from: usize, len: usize) {
        self.pieces.push((from, self.text.len(), len));
        self.text.push_str(&self.original[from..from + len]);
    }

    /// The offset in `text` of an offset of `original` (a dropped offset maps to the
    /// ellipsis after the piece before it).
    fn to_view(&self, offset: usize) -> usize {
        let i = self.pieces.partition_point(|p| p.0 <= offset);
        match i.checked_sub(1).map(|i| self.pieces[i]) {
            Some((o, v, len)) => v + (offset - o).min(len),
            None => 0,
        }
    }

    /// The offset in `original` of an offset of `text`.
    fn to_original(&self, offset: usize) -> usize {
        let i = self.pieces.partition_point(|p| p.1 <= offset);
        match i.checked_sub(1).map(|i| self.pieces[i]) {
            Some((o, v, len)) => o + (offset - v).min(len),
            None => 0,
        }
    }
}

struct Excerpts<'a> {
    views: Vec<Excerpt<'a>>,
}

impl<'a> codespan_reporting::files::Files<'a> for Excerpts<'a> {
    type FileId = usize;
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, id: usize) -> Result<&'a str, codespan_reporting::files::Error> {
        Ok(&self.view(id)?.name)
    }
    fn source(&'a self, id: usize) -> Result<&'a str, codespan_reporting::files::Error> {
        Ok(&self.view(id)?.text)
    }
    fn line_index(
        &'a self,
        id: usize,
        byte: usize,
    ) -> Result<usize, codespan_reporting::files::Error> {
        let v = self.view(id)?;
        Ok(v.lines.partition_point(|&s| s <= byte).saturating_sub(1))
    }
    fn line_range(
        &'a self,
        id: usize,
        line: usize,
    ) -> Result<std::ops::Range<usize>, codespan_reporting::files::Error> {
        let v = self.view(id)?;
        let start = *v
            .lines
            .get(line)
            .ok_or(codespan_reporting::files::Error::LineTooLarge {
                given: line,
                max: v.lines.len().saturating_sub(1),
            })?;
        let end = v.lines.get(line + 1).copied().unwrap_or(v.text.len());
        Ok(start..end)
    }
    /// The real line and column (of the unclipped text).
    fn location(
        &'a self,
        id: usize,
        byte: usize,
    ) -> Result<codespan_reporting::files::Location, codespan_reporting::files::Error> {
        let v = self.view(id)?;
        let offset = v.to_original(byte);
        let line = v
            .original_lines
            .partition_point(|&s| s <= offset)
            .saturating_sub(1);
        let line_start = v.original_lines.get(line).copied().unwrap_or(0);
        let column = v.original
            [line_start..floor_char_boundary(v.original, offset).max(line_start)]
            .chars()
            .count();
        Ok(codespan_reporting::files::Location {
            line_number: line + 1,
            column_number: column + 1,
        })
    }
}

impl Excerpts<'_> {
    fn view(&self, id: usize) -> Result<&Excerpt<'_>, codespan_reporting::files::Error> {
        self.views
            .get(id)
            .ok_or(codespan_reporting::files::Error::FileMissing)
    }
}

fn ceil_char_boundary(text: &str, mut i: usize) -> usize {
    while i < text.len() && !text.is_char_boundary(i) {
        i += 1;
    }
    i
}

/// Stack size for the recursive stages (the pest parser recurses a dozen frames per
/// bracket; elaboration walks expressions recursively). Reserved, not committed.
const BIG_STACK: usize = 256 << 20;

/// Runs `f` on a thread with a large stack, so that input nested up to the parser's
/// limits cannot overflow the caller's (possibly small) stack. A panic in `f` becomes
/// an "internal error" diagnostic instead of unwinding into the caller. If no such
/// thread can be started (a system without overcommit), a smaller stack is tried,
/// then the current thread.
pub fn with_big_stack<T: Send>(
    file: FileId,
    f: impl FnOnce() -> (Option<T>, Vec<Diagnostic>) + Send,
) -> (Option<T>, Vec<Diagnostic>) {
    let internal = || {
        (
            None,
            vec![Diagnostic::error(
                "internal error in the compiler (please report this with the model)",
                Span::new(file, 0, 0),
                "while compiling this file",
            )],
        )
    };
    let cell = std::sync::Mutex::new(Some(f));
    let take = || cell.lock().ok().and_then(|mut g| g.take());
    for size in [BIG_STACK, BIG_STACK / 8] {
        let started = std::thread::scope(|s| {
            std::thread::Builder::new()
                .name("bgc-front-end".into())
                .stack_size(size)
                .spawn_scoped(s, || take().map(|f| f()))
                .map(|h| h.join())
        });
        match started {
            Ok(Ok(Some(r))) => return r,
            Ok(_) => return internal(),
            Err(_) => continue,
        }
    }
    match take() {
        Some(f) => f(),
        None => internal(),
    }
}
