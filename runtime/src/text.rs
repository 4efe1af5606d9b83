//! Model text on a terminal: names, units and source lines come from untrusted
//! files, so nothing in them may reorder or hide what a reader sees. Control
//! characters (other than line breaks) and Unicode's bidirectional formatting
//! characters are written as visible escapes wherever such text is printed, as are
//! Unicode's noncharacters (no text should hold them, and XML refuses U+FFFE and
//! U+FFFF), so that the same escape serves a terminal and an XML attribute.

/// Unicode's bidirectional formatting characters (embeddings, overrides, isolates,
/// marks).
pub fn is_bidi_control(c: char) -> bool {
    matches!(
        c,
        '\u{061c}' | '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}'
    )
}

/// Unicode's noncharacters: U+FDD0 to U+FDEF and the last two code points of every
/// plane.
pub fn is_noncharacter(c: char) -> bool {
    matches!(c, '\u{fdd0}'..='\u{fdef}') || (c as u32 & 0xfffe) == 0xfffe
}

/// `text` with control characters other than the line break, bidirectional
/// formatting characters and noncharacters written as `\u{XXXX}`.
pub fn escape_controls(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if (c.is_control() && c != '\n') || is_bidi_control(c) || is_noncharacter(c) {
            out.push_str(&format!("\\u{{{:04x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

/// Splits a CSV header `x_body [m]` into the name and the unit; a header without a
/// bracketed unit at its end is all name (`a[1]` is a name: the unit needs the space).
/// The one reader of unit headers: `bgc plot` and the table files of models use it.
pub fn split_unit(header: &str) -> (String, Option<String>) {
    let h = header.trim();
    if let Some(open) = h.rfind(" [") {
        if h.ends_with(']') {
            let unit = &h[open + 2..h.len() - 1];
            if !unit.is_empty() {
                return (h[..open].trim_end().to_string(), Some(unit.to_string()));
            }
        }
    }
    (h.to_string(), None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controls_and_bidi_characters_are_escaped_and_the_rest_kept() {
        assert_eq!(
            escape_controls("N/\u{202e}m\u{7}\nm·s"),
            "N/\\u{202e}m\\u{0007}\nm·s"
        );
        assert!(is_bidi_control('\u{2067}') && !is_bidi_control('a'));
        assert_eq!(
            escape_controls("a\u{fffe}b\u{1ffff}"),
            "a\\u{fffe}b\\u{1ffff}"
        );
        assert!(is_noncharacter('\u{fdd0}') && !is_noncharacter('\u{fffd}'));
    }
}
