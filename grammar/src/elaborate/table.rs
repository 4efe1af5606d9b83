//! Lookup tables from two-column CSV text: an optional header line, then `x,y` rows
//! with strictly increasing `x`. Errors point at the CSV line; at most
//! [`MAX_ROW_ERRORS`] rows are reported (a file that is not a table at all, such as
//! `/etc/passwd`, is not quoted line by line), and the renderer clips long lines.
//! The header's fields are kept with their spans: a header `t [s], v [m/s]` carries
//! units, which the units stage checks against the declaration's.

/// Bad rows reported per table; the last report counts the rest.
pub const MAX_ROW_ERRORS: usize = 3;

use crate::diagnostic::{Diagnostic, FileId, Span};

/// A table read from CSV text.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTable {
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    /// The header line's fields, trimmed, with their spans in the file (empty: no
    /// header).
    pub header: Vec<(String, Span)>,
}

/// The fields of a CSV line starting at byte `start` of `file`, trimmed, with their
/// spans.
fn fields_with_spans(file: FileId, line: &str, start: usize) -> Vec<(String, Span)> {
    let mut out = Vec::new();
    let mut at = start;
    for field in line.split(',') {
        let lead = field.len() - field.trim_start().len();
        let text = field.trim();
        let from = at + lead;
        out.push((text.to_string(), Span::new(file, from, from + text.len())));
        at += field.len() + 1;
    }
    out
}

/// Parses CSV text of file `file`. `decl` is the table declaration (for "no rows").
pub fn parse_csv(
    file: FileId,
    text: &str,
    decl: Span,
    name: &str,
) -> Result<CsvTable, Vec<Diagnostic>> {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    let mut header = Vec::new();
    let mut diags = Vec::new();
    let mut prev_line: Option<Span> = None;
    let mut offset = 0usize;
    let mut first = true;
    for raw in text.split_inclusive('\n') {
        let start = offset;
        offset += raw.len();
        let line = raw.trim_end_matches(['\n', '\r']);
        let trimmed = line.trim();
        let span = Span::new(file, start, start + line.len());
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
        let parsed: Option<(f64, f64)> = match fields.as_slice() {
            [x, y] => x.parse::<f64>().ok().zip(y.parse::<f64>().ok()),
            _ => None,
        };
        let was_first = first;
        first = false;
        match parsed {
            Some((x, y)) if x.is_finite() && y.is_finite() => {
                if let (Some(&px), Some(p)) = (xs.last(), prev_line) {
                    if x <= px {
                        diags.push(
                            Diagnostic::error(
                                format!("table `{name}`: the first column must increase, but {x} follows {px}"),
                                span,
                                "not greater than the row before",
                            )
                            .with_label(p, "previous row"),
                        );
                        continue;
                    }
                }
                xs.push(x);
                ys.push(y);
                prev_line = Some(span);
            }
            Some(_) => diags.push(Diagnostic::error(
                format!("table `{name}`: values must be finite numbers"),
                span,
                "not finite",
            )),
            // A first line that is not two numbers is the header.
            None if was_first => header = fields_with_spans(file, line, start),
            None => diags.push(
                Diagnostic::error(
                    format!("table `{name}`: malformed row"),
                    span,
                    "expected two numbers `x,y`",
                )
                .with_note(format!("found {} field(s)", fields.len())),
            ),
        }
    }
    if diags.len() > MAX_ROW_ERRORS {
        let more = diags.len() - MAX_ROW_ERRORS;
        diags.truncate(MAX_ROW_ERRORS);
        if let Some(last) = diags.last_mut() {
            last.notes.push(format!(
                "{more} more bad row(s) in this file are not shown; is it a two-column CSV table?"
            ));
        }
    }
    if xs.is_empty() && diags.is_empty() {
        diags.push(Diagnostic::error(
            format!("table `{name}` has no rows"),
            decl,
            "empty table",
        ));
    }
    if diags.is_empty() {
        Ok(CsvTable { xs, ys, header })
    } else {
        Err(diags)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_rows_and_errors() {
        let f = FileId(0);
        let d = Span::new(f, 0, 0);
        let t = parse_csv(f, "t_s, torque_Nm\n0,0\n0.3,11000\r\n\n3,5\n", d, "t").unwrap();
        assert_eq!(t.xs, vec![0.0, 0.3, 3.0]);
        assert_eq!(t.ys, vec![0.0, 11000.0, 5.0]);
        let header: Vec<(&str, u32, u32)> = t
            .header
            .iter()
            .map(|(text, sp)| (text.as_str(), sp.start, sp.end))
            .collect();
        assert_eq!(header, [("t_s", 0, 3), ("torque_Nm", 5, 14)]);
        let e = parse_csv(f, "x,y\n0,0\n1,2,3\n", d, "t").unwrap_err();
        assert_eq!(e.len(), 1);
        assert_eq!((e[0].primary.span.start, e[0].primary.span.end), (8, 13));
        let e = parse_csv(f, "0,0\n1,1\n1,2\n", d, "t").unwrap_err();
        assert!(e[0].message.contains("must increase"));
        assert!(parse_csv(f, "x,y\n", d, "t").is_err());
    }

    /// A file that is no table (here shaped like `/etc/passwd`) is not quoted line by
    /// line: three rows, and a count of the rest.
    #[test]
    fn bad_rows_are_reported_at_most_three_times() {
        let f = FileId(0);
        let d = Span::new(f, 0, 0);
        let text: String = (0..23)
            .map(|i| format!("user{i}:x:{i}:{i}::/home/user{i}:/bin/sh\n"))
            .collect();
        let e = parse_csv(f, &text, d, "t").unwrap_err();
        assert_eq!(e.len(), MAX_ROW_ERRORS);
        // The first line is taken as the header: 22 bad rows, 19 not shown.
        assert!(
            e[2].notes
                .iter()
                .any(|n| n.starts_with("19 more bad row(s)")),
            "{:?}",
            e[2].notes
        );
    }
}
