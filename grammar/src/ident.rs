//! The one identifier sanitiser: a model's hierarchical name as an identifier of
//! ASCII letters, digits and `_` (`front.tyre` -> `front_tyre`, `mode[2].p` ->
//! `mode_2_p`, `a->b` -> `a_to_b`).
//!
//! The equation builder names its variables with it, and code generation maps those
//! names (and every other name of the model) into its own namespace from it. The result
//! never contains two `_` in a row, never ends in `_` (unless it is the single `_` of an
//! empty name) and does not start with a digit; it is not unique (`a.b` and `a_b` agree),
//! so callers keep their own scope of taken names.

/// `name` with every run of non-alphanumeric characters turned into one `_`.
pub fn sanitize(name: &str) -> String {
    let mut s = String::new();
    let name = name.replace("->", "_to_");
    for ch in name.chars() {
        if ch.is_ascii_alphanumeric() {
            s.push(ch);
        } else if !s.ends_with('_') {
            // Separators (`.`, `[`, `]`, `_`, anything else) collapse into one underscore.
            s.push('_');
        }
    }
    let s = s.trim_end_matches('_').to_string();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        format!("_{s}")
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::sanitize;

    #[test]
    fn separators_collapse_and_digits_are_never_first() {
        assert_eq!(sanitize("frame.mode[2].p"), "frame_mode_2_p");
        assert_eq!(sanitize("f_frame.F_mode[1]->x"), "f_frame_F_mode_1_to_x");
        assert_eq!(sanitize("a->b"), "a_to_b");
        assert_eq!(sanitize("2x"), "_2x");
        assert_eq!(sanitize("_"), "_");
        assert_eq!(sanitize(""), "_");
        assert_eq!(sanitize("a__b."), "a_b");
        assert_eq!(sanitize("é"), "_");
    }
}
