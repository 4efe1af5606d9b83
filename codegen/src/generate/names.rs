//! Code generation, identifier policy: every name that comes from the model lives in a
//! namespace of its own, so no model can name something the generator emits, a Rust
//! keyword or an item of the prelude.
//!
//! - **Locals** (parameters, constants, states, variables: everything `eval`,
//!   `prepare`, `initial_state` and `stored_energy` bind) are `m_` + the sanitised name
//!   ([`bgc_lang::ident::sanitize`]): `mass.p` -> `m_mass_p`, `None` -> `m_None`. The
//!   generator's own locals and generic parameters (`t`, `x`, `k`, `dx`, `effort`,
//!   `flow`, `y`, `overrides`, `v`, `T`, `INSTRUMENT`, `OUTPUTS`, `N`, ...) never start
//!   with `m_`, no keyword or prelude item does, and a lower-case first letter is never
//!   a unit struct, a `static` or a `const` the generator defines, so a `let` pattern
//!   always binds.
//! - **Items** are the struct [`struct_name`] (`<CamelCase>Model`: letters and digits,
//!   never an `_`), the `static MODEL` and the table arrays `TABLE_<NAME>_X` /
//!   `TABLE_<NAME>_Y` (always with an `_`): the three shapes cannot meet, and no prelude
//!   item ends in `Model` or starts with `TABLE_`.
//!
//! So nothing here is a list of reserved words; [`Names`] only keeps the sanitised
//! names of one scope distinct (`a.b` and `a_b` sanitise alike).

use super::*;
pub use bgc_lang::ident::sanitize;

/// The prefix of every local identifier derived from a name of the model.
const LOCAL_PREFIX: &str = "m_";

/// The struct name for a model name: `quarter_car` -> `QuarterCarModel` (the suffix
/// keeps it apart from the prelude: a model `some`, `option` or `dual` would otherwise
/// define `Some`, `Option` or `Dual`).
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
    if out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert_str(0, "Model");
    }
    out.push_str("Model");
    out
}

/// Unique identifiers within one scope.
pub(super) struct Names {
    taken: HashSet<String>,
}

impl Names {
    pub(super) fn new() -> Self {
        Names {
            taken: HashSet::new(),
        }
    }

    /// The local identifier of a name of the model: `m_` + its sanitised form, made
    /// unique in this scope.
    pub(super) fn fresh(&mut self, name: &str) -> Ident {
        self.unique(format!("{LOCAL_PREFIX}{}", sanitize(name)))
    }

    /// The `static` arrays of table `name`: `TABLE_<NAME>_X` and `TABLE_<NAME>_Y`,
    /// unique in this scope.
    pub(super) fn table(&mut self, name: &str) -> (Ident, Ident) {
        let base = sanitize(name).to_uppercase();
        let base = base.trim_start_matches('_');
        let mut stem = format!("TABLE_{base}");
        let mut n = 2;
        while self.taken.contains(&format!("{stem}_X")) || self.taken.contains(&format!("{stem}_Y"))
        {
            stem = format!("TABLE_{base}_{n}");
            n += 1;
        }
        (
            self.unique(format!("{stem}_X")),
            self.unique(format!("{stem}_Y")),
        )
    }

    fn unique(&mut self, base: String) -> Ident {
        let mut candidate = base.clone();
        let mut n = 2;
        while self.taken.contains(&candidate) {
            candidate = format!("{base}_{n}");
            n += 1;
        }
        self.taken.insert(candidate.clone());
        Ident::new(&candidate, Span::call_site())
    }
}
