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

/// Renders diagnostics as text in the compiler style (file:line:column, a labelled
/// source excerpt, notes), without colour. Spans are clamped to their file, so a stale
/// or out-of-range span cannot make rendering fail.
pub fn render_diagnostics(sources: &Sources, diags: &[Diagnostic]) -> String {
    use codespan_reporting::diagnostic as cs;
    use codespan_reporting::files::SimpleFiles;
    use codespan_reporting::term;

    let mut files = SimpleFiles::new();
    for f in &sources.files {
        files.add(f.path.display().to_string(), f.text.as_str());
    }
    let clamp = |s: Span| -> Option<(usize, std::ops::Range<usize>)> {
        let text = &sources.files.get(s.file.0 as usize)?.text;
        if text.is_empty() {
            // Nothing to show (an unreadable file): the message says it all.
            return None;
        }
        let start = floor_char_boundary(text, (s.start as usize).min(text.len()));
        let end = floor_char_boundary(text, (s.end as usize).min(text.len())).max(start);
        Some((s.file.0 as usize, start..end))
    };
    let config = term::Config::default();
    let mut out = String::new();
    for d in diags {
        let severity = match d.severity {
            Severity::Error => cs::Severity::Error,
            Severity::Warning => cs::Severity::Warning,
        };
        let mut labels = Vec::new();
        if let Some((f, r)) = clamp(d.primary.span) {
            labels.push(cs::Label::primary(f, r).with_message(&d.primary.message));
        }
        for l in &d.secondary {
            if let Some((f, r)) = clamp(l.span) {
                labels.push(cs::Label::secondary(f, r).with_message(&l.message));
            }
        }
        let diag = cs::Diagnostic::new(severity)
            .with_message(&d.message)
            .with_labels(labels)
            .with_notes(d.notes.clone());
        match term::emit_into_string(&config, &files, &diag) {
            Ok(s) => out.push_str(&s),
            Err(_) => {
                // Fall back to one line (only reachable with inconsistent sources).
                out.push_str(&format!("{:?}: {}\n", d.severity, d.message));
            }
        }
    }
    out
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
