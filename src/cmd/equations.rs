//! `bgc equations FILE [--json [--no-spans]] [--const NAME=VALUE]...`: elaborates a
//! model, assigns causality and prints the ordered causal equations, one assignment a
//! line in the modeller's names (or the whole equation IR as JSON with `--json`).
//! Diagnostics go to stderr. Exit 0 success (warnings allowed), 1 errors in the model,
//! 2 usage errors.
//!
//! Output guarantees:
//! - In the JSON, a source position is one line, `"span": "FILE:LINE:COLUMN"` (the
//!   start of the construct, 1-based, as in diagnostics), not byte offsets: a comment
//!   added at the end of a line changes nothing, a comment line changes only the
//!   positions below it. `--no-spans` leaves them out (`"span": null`), for snapshots
//!   that must not move when the model's layout does. The keys keep the IR's order.
//! - Control and bidirectional-formatting characters (which a unit or a file name
//!   may hold) never reach the terminal or the JSON raw: the listing writes them as
//!   `\u{XXXX}`, the JSON as `\uXXXX` escapes, so no text can hide or reorder what a
//!   reader sees.

use super::check::parse_const;
use bgc_lang::diagnostic::{FileId, Sources};
use bgc_lang::driver::{front_end, Until};
use bgc_runtime::text::is_bidi_control;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The `.bg` model file.
    pub file: PathBuf,
    /// Print the equation IR as JSON instead of the readable listing.
    #[arg(long)]
    pub json: bool,
    /// With `--json`: leave the source positions out.
    #[arg(long, requires = "json")]
    pub no_spans: bool,
    /// Override a `const` of the model (compile-time number), e.g. `--const n_flex=0`.
    #[arg(long = "const", value_name = "NAME=VALUE", value_parser = parse_const)]
    pub consts: Vec<(String, f64)>,
}

pub fn run(args: Args) -> ExitCode {
    let out = front_end(&args.file, &args.consts, Until::System);
    if !out.diagnostics.is_empty() {
        eprint!("{}", out.rendered());
    }
    match &out.system {
        Some(s) => {
            if args.json {
                let text = serde_json::to_string_pretty(s)
                    .map(|t| positions(&t, &out.sources, !args.no_spans));
                match text {
                    Ok(text) => {
                        super::print_stdout(&format!("{}\n", escape_json(&text)), ExitCode::SUCCESS)
                    }
                    Err(e) => {
                        eprintln!("bgc equations: cannot write JSON: {e}");
                        ExitCode::from(1)
                    }
                }
            } else {
                super::print_stdout(&escape_listing(&s.display()), ExitCode::SUCCESS)
            }
        }
        None => super::failed(&args.file, &out.diagnostics),
    }
}

/// Replaces every serialised span, which the pretty printer writes as the five lines
/// `"span": {`, `"file": N,`, `"start": B,`, `"end": B`, `}`, by the one line
/// `"span": "FILE:LINE:COLUMN"` of its start, or `"span": null` when `keep` is false.
/// (A string value cannot hold the line `"span": {`: its quotes would be escaped.)
fn positions(json: &str, sources: &Sources, keep: bool) -> String {
    let lines: Vec<&str> = json.lines().collect();
    let mut out = String::with_capacity(json.len());
    let mut i = 0;
    while i < lines.len() {
        if let Some((indent, replacement)) = span_at(&lines[i..], sources, keep) {
            let comma = if lines[i + 4].trim_end().ends_with(',') {
                ","
            } else {
                ""
            };
            out.push_str(&format!("{indent}\"span\": {replacement}{comma}\n"));
            i += 5;
        } else {
            out.push_str(lines[i]);
            out.push('\n');
            i += 1;
        }
    }
    out
}

/// The indentation and the new value when `lines` start with a serialised span.
fn span_at<'a>(lines: &[&'a str], sources: &Sources, keep: bool) -> Option<(&'a str, String)> {
    let head = lines.first()?;
    let indent = &head[..head.len() - head.trim_start().len()];
    if head.trim() != "\"span\": {" || lines.len() < 5 {
        return None;
    }
    let field = |line: &str, name: &str| -> Option<u64> {
        let rest = line.trim().strip_prefix(&format!("\"{name}\": "))?;
        rest.trim_end_matches(',').parse().ok()
    };
    let file = field(lines[1], "file")?;
    let start = field(lines[2], "start")?;
    field(lines[3], "end")?;
    if !lines[4].trim().trim_end_matches(',').eq("}") {
        return None;
    }
    if !keep {
        return Some((indent, "null".into()));
    }
    let source = sources.files.get(usize::try_from(file).ok()?)?;
    let (line, column) = sources.line_column(FileId(u32::try_from(file).ok()?), start as u32);
    let text = format!("{}:{line}:{column}", source.path.display());
    Some((indent, serde_json::to_string(&text).ok()?))
}

/// The listing with control characters other than the line breaks, and bidirectional
/// formatting characters, written as `\u{XXXX}`.
pub fn escape_listing(text: &str) -> String {
    bgc_runtime::text::escape_controls(text)
}

/// JSON text with the bidirectional formatting characters (which JSON allows raw) as
/// `\uXXXX` escapes: the same value, and nothing a terminal would reorder. They occur
/// only inside strings (the rest is JSON syntax), where the escape means the same.
pub fn escape_json(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if is_bidi_control(c) {
            out.push_str(&format!("\\u{:04x}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hidden_characters_are_escaped_and_the_json_value_is_unchanged() {
        let raw = "N/\u{202e}m\u{7}\u{2066}";
        assert_eq!(
            escape_listing(&format!("k [{raw}]\n")),
            "k [N/\\u{202e}m\\u{0007}\\u{2066}]\n"
        );
        let json = serde_json::to_string(&serde_json::json!({ "unit": raw })).unwrap();
        let escaped = escape_json(&json);
        assert!(escaped.is_ascii(), "{escaped}");
        let back: serde_json::Value = serde_json::from_str(&escaped).unwrap();
        assert_eq!(back["unit"], raw);
    }
}
