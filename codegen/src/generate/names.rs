//! Code generation, identifier policy: struct names, sanitised identifiers, unique names in a
//! scope.

use super::*;

/// The struct name for a model name: `quarter_car` -> `QuarterCar`.
pub fn struct_name(model: &str) -> String {
    let mut out = String::new();
    let mut upper = true;
    for c in model.chars() {
        if c.is_ascii_alphanumeric() {
            if upper {
                out.push(c.to_ascii_uppercase());
            } else {
                out.push(c);
            }
            upper = false;
        } else {
            upper = true;
        }
    }
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert_str(0, "Model");
    }
    if out == "Self" {
        out.push('_');
    }
    out
}

/// A Rust identifier for a name of the model: `frame.mode[2].p` -> `frame_mode_2_p`
/// (runs of separators become one `_`; uniqueness is the caller's job).
pub fn sanitize(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c);
        } else if c == ']' {
            continue;
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    while out.ends_with('_') && out.len() > 1 {
        out.pop();
    }
    if out.is_empty() || out == "_" {
        out = "v".into();
    }
    if out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, 'v');
    }
    out
}

const KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "self", "Self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where",
    "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen",
];

/// Names the generated functions use themselves.
const RESERVED: &[&str] = &[
    "t",
    "x",
    "k",
    "dx",
    "effort",
    "flow",
    "y",
    "T",
    "Scalar",
    "Dual",
    "f64",
    "usize",
    "overrides",
    "x0",
    "energy",
    "jac",
    "xd",
    "dxd",
    "i",
    "j",
    "n",
    "a",
    "b",
];

/// Unique identifiers within one function scope.
pub(super) struct Names {
    pub(super) taken: HashSet<String>,
}

impl Names {
    pub(super) fn new() -> Self {
        Names {
            taken: KEYWORDS
                .iter()
                .chain(RESERVED)
                .map(|s| s.to_string())
                .collect(),
        }
    }
    pub(super) fn fresh(&mut self, name: &str) -> Ident {
        let base = sanitize(name);
        let mut candidate = base.clone();
        let mut n = 1;
        while self.taken.contains(&candidate) {
            candidate = if n == 1 {
                format!("{base}_")
            } else {
                format!("{base}_{n}")
            };
            n += 1;
        }
        self.taken.insert(candidate.clone());
        Ident::new(&candidate, Span::call_site())
    }
}
