//! Comments as documentation: what a declaration's `//` comments say about it.
//!
//! The grammar skips comments (`COMMENT` is silent), so the syntax tree has none;
//! a declaration keeps its [`Span`](crate::diagnostic::Span), and this reads the
//! comment back from the text around it. A declaration's description is the `//`
//! comment at the end of the line where it ends, else the block of `//` lines directly
//! above the line where it starts (no blank line between, the declaration first on its
//! line). Block comments `/* */` are not descriptions.
//!
//! The text is returned as written, on one line (line breaks and runs of white space
//! become one space); it is untrusted, and whoever prints it escapes it
//! (`bgc_runtime::text`, an XML writer).

/// The description the comments give the declaration at `start..end` (byte offsets
/// into `text`), or `None` when there is none or it is empty.
pub fn doc_comment(text: &str, start: usize, end: usize) -> Option<String> {
    let (start, end) = (start.min(text.len()), end.min(text.len()));
    if !(text.is_char_boundary(start) && text.is_char_boundary(end)) || start > end {
        return None;
    }
    let trailing = text[end..].split('\n').next().unwrap_or("");
    if let Some(comment) = comment_line(trailing) {
        return one_line(std::iter::once(comment));
    }
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    if !text[line_start..start].trim().is_empty() {
        // Something else opens the line: the comment above is not this declaration's.
        return None;
    }
    let mut above: Vec<&str> = text[..line_start]
        .strip_suffix('\n')
        .unwrap_or("")
        .rsplit('\n')
        .map_while(comment_line)
        .collect();
    above.reverse();
    one_line(above.into_iter())
}

/// The text of `line` after its `//` (and any further `/`), when the line holds only
/// a `//` comment.
fn comment_line(line: &str) -> Option<&str> {
    let rest = line.trim_start().strip_prefix("//")?;
    Some(rest.trim_start_matches('/'))
}

fn one_line<'a>(lines: impl Iterator<Item = &'a str>) -> Option<String> {
    let words: Vec<&str> = lines.flat_map(str::split_whitespace).collect();
    (!words.is_empty()).then(|| words.join(" "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The description of the first occurrence of `decl` in `text`.
    fn of(text: &str, decl: &str) -> Option<String> {
        let start = text.find(decl).unwrap();
        doc_comment(text, start, start + decl.len())
    }

    #[test]
    fn the_comment_at_the_end_of_the_line_comes_first() {
        let text = "// above\nparam k = 100 [N/m];   // spring\tstiffness \r\nparam m = 1;\n";
        assert_eq!(
            of(text, "param k = 100 [N/m];").as_deref(),
            Some("spring stiffness")
        );
        // The next line's declaration has no comment of its own: the line above it
        // is a declaration, not a comment.
        assert_eq!(of(text, "param m = 1;"), None);
    }

    #[test]
    fn else_the_block_of_comment_lines_directly_above() {
        let text = "model m {\n    // unrelated\n\n    // the spring's\n    /// stiffness\n    \
                    param k = 1;\n}\n";
        assert_eq!(
            of(text, "param k = 1;").as_deref(),
            Some("the spring's stiffness")
        );
        let first = "// at the top\nparam a = 1;";
        assert_eq!(of(first, "param a = 1;").as_deref(), Some("at the top"));
    }

    #[test]
    fn no_comment_no_description() {
        for (text, decl) in [
            ("param k = 1;\n", "param k = 1;"),
            ("// blank line between\n\nparam k = 1;", "param k = 1;"),
            ("param a = 1; param k = 2; // a's line\n", "param a = 1;"),
            (
                "// a's comment\nparam a = 1; param k = 2;\n",
                "param k = 2;",
            ),
            ("param k = 1; /* block */\n", "param k = 1;"),
            ("param k = 1; //   \n", "param k = 1;"),
        ] {
            assert_eq!(of(text, decl), None, "{text:?}");
        }
    }

    #[test]
    fn any_offsets_are_safe() {
        let text = "param é = 1; // ü\n";
        for a in 0..=text.len() + 2 {
            for b in 0..=text.len() + 2 {
                let _ = doc_comment(text, a, b);
            }
        }
    }
}
