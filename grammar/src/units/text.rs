//! Unit text (`N/m`, `kg*m^2`, `N.s/m`, `1/m^2`, `m^(1/2)`, `kN`, `rad/s`) into a
//! dimension and the factor to SI.
//!
//! Grammar: a product of factors joined by `*`, `·` or `.` (or a space), `/` dividing
//! by the next factor (`N*s/m` is N·s/m; `m/s/s` is m/s^2); a factor is a unit name,
//! `1`, or a bracketed product, with an optional `^` and an integer, decimal or
//! bracketed rational exponent (`^2`, `^-1`, `^0.5`, `^(1/2)`). A name is a unit
//! (`m`, `N`, `Pa`, `Ohm`, `rad`, ...) or an SI prefix and a unit (`kN`, `mm`, `MPa`,
//! `us`); `kg` is the kilogram. `1`, `-` and the empty text are dimensionless.

use super::dim::{Dim, Rat};

/// A parsed unit: its dimension and the factor that turns a number in it into SI
/// (`kN`: 1000; `g/cm^3`: 1000).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub dim: Dim,
    pub scale: f64,
}

/// A unit that does not parse: what is wrong, and where in the text (byte range).
#[derive(Clone, Debug, PartialEq)]
pub struct UnitError {
    pub message: String,
    pub start: usize,
    pub end: usize,
    /// For an unknown name: the note "did you mean ...?".
    pub note: Option<String>,
}

/// The units by name (after an exact match is tried, a name may also be a prefix and
/// one of those marked prefixable): symbol, dimension (kg, m, s, A, K, mol, cd),
/// factor to SI, prefixable.
const UNITS: &[(&str, [i8; 7], f64, bool)] = &[
    ("m", [0, 1, 0, 0, 0, 0, 0], 1.0, true),
    ("g", [1, 0, 0, 0, 0, 0, 0], 1e-3, true),
    ("s", [0, 0, 1, 0, 0, 0, 0], 1.0, true),
    ("A", [0, 0, 0, 1, 0, 0, 0], 1.0, true),
    ("K", [0, 0, 0, 0, 1, 0, 0], 1.0, true),
    ("mol", [0, 0, 0, 0, 0, 1, 0], 1.0, true),
    ("cd", [0, 0, 0, 0, 0, 0, 1], 1.0, true),
    ("N", [1, 1, -2, 0, 0, 0, 0], 1.0, true),
    ("Pa", [1, -1, -2, 0, 0, 0, 0], 1.0, true),
    ("J", [1, 2, -2, 0, 0, 0, 0], 1.0, true),
    ("W", [1, 2, -3, 0, 0, 0, 0], 1.0, true),
    ("V", [1, 2, -3, -1, 0, 0, 0], 1.0, true),
    ("Ohm", [1, 2, -3, -2, 0, 0, 0], 1.0, true),
    ("ohm", [1, 2, -3, -2, 0, 0, 0], 1.0, true),
    ("Ω", [1, 2, -3, -2, 0, 0, 0], 1.0, true),
    ("S", [-1, -2, 3, 2, 0, 0, 0], 1.0, true),
    ("H", [1, 2, -2, -2, 0, 0, 0], 1.0, true),
    ("F", [-1, -2, 4, 2, 0, 0, 0], 1.0, true),
    ("C", [0, 0, 1, 1, 0, 0, 0], 1.0, true),
    ("Wb", [1, 2, -2, -1, 0, 0, 0], 1.0, true),
    ("T", [1, 0, -2, -1, 0, 0, 0], 1.0, true),
    ("Hz", [0, 0, -1, 0, 0, 0, 0], 1.0, true),
    ("rad", [0; 7], 1.0, true),
    ("sr", [0; 7], 1.0, false),
    ("deg", [0; 7], std::f64::consts::PI / 180.0, false),
    ("rev", [0; 7], 2.0 * std::f64::consts::PI, false),
    (
        "rpm",
        [0, 0, -1, 0, 0, 0, 0],
        2.0 * std::f64::consts::PI / 60.0,
        false,
    ),
    ("min", [0, 0, 1, 0, 0, 0, 0], 60.0, false),
    ("h", [0, 0, 1, 0, 0, 0, 0], 3600.0, false),
    ("L", [0, 3, 0, 0, 0, 0, 0], 1e-3, true),
    ("l", [0, 3, 0, 0, 0, 0, 0], 1e-3, true),
    ("t", [1, 0, 0, 0, 0, 0, 0], 1e3, false),
    ("bar", [1, -1, -2, 0, 0, 0, 0], 1e5, true),
    ("percent", [0; 7], 0.01, false),
    ("%", [0; 7], 0.01, false),
];

const PREFIXES: &[(&str, f64)] = &[
    ("da", 1e1),
    ("Y", 1e24),
    ("Z", 1e21),
    ("E", 1e18),
    ("P", 1e15),
    ("T", 1e12),
    ("G", 1e9),
    ("M", 1e6),
    ("k", 1e3),
    ("h", 1e2),
    ("d", 1e-1),
    ("c", 1e-2),
    ("m", 1e-3),
    ("u", 1e-6),
    ("µ", 1e-6),
    ("μ", 1e-6),
    ("n", 1e-9),
    ("p", 1e-12),
    ("f", 1e-15),
    ("a", 1e-18),
];

fn dim_of(e: [i8; 7]) -> Dim {
    Dim(e.map(|x| Rat::int(x as i64)))
}

/// A unit by name: exact, else prefix and prefixable unit.
pub fn named(name: &str) -> Option<Unit> {
    if let Some(&(_, e, scale, _)) = UNITS.iter().find(|u| u.0 == name) {
        return Some(Unit {
            dim: dim_of(e),
            scale,
        });
    }
    PREFIXES.iter().find_map(|&(p, f)| {
        let rest = name.strip_prefix(p)?;
        let &(_, e, scale, _) = UNITS.iter().find(|u| u.0 == rest && u.3)?;
        Some(Unit {
            dim: dim_of(e),
            scale: scale * f,
        })
    })
}

/// Every unit name, for suggestions (with the common prefixed ones).
fn known_names() -> Vec<String> {
    let mut v: Vec<String> = UNITS.iter().map(|u| u.0.to_string()).collect();
    for p in ["k", "M", "G", "m", "u", "c"] {
        for u in ["m", "g", "s", "N", "Pa", "W", "V", "A", "Hz", "J"] {
            v.push(format!("{p}{u}"));
        }
    }
    v
}

struct Parser<'a> {
    text: &'a str,
    pos: usize,
}

type R<T> = Result<T, UnitError>;

impl Parser<'_> {
    fn peek(&self) -> Option<char> {
        self.text[self.pos..].chars().next()
    }
    fn skip_spaces(&mut self) {
        while self.peek() == Some(' ') || self.peek() == Some('\t') {
            self.pos += 1;
        }
    }
    fn err(&self, message: impl Into<String>, start: usize, end: usize) -> UnitError {
        UnitError {
            message: message.into(),
            start,
            end: end.max(start),
            note: None,
        }
    }

    /// product = factor (( '*' | '·' | '.' | ' ' | '/' ) factor)*
    fn product(&mut self, depth: u32) -> R<Unit> {
        let mut u = self.factor(depth)?;
        loop {
            let before = self.pos;
            self.skip_spaces();
            let Some(c) = self.peek() else { return Ok(u) };
            let divide = match c {
                '*' | '.' | '·' | '⋅' => false,
                '/' => true,
                ')' => {
                    self.pos = before;
                    return Ok(u);
                }
                _ if self.pos > before => {
                    // A space between two factors multiplies (`N m`).
                    let f = self.factor(depth)?;
                    u = Unit {
                        dim: u.dim * f.dim,
                        scale: u.scale * f.scale,
                    };
                    continue;
                }
                _ => {
                    let end = self.pos + c.len_utf8();
                    return Err(self.err(format!("unexpected `{c}` in a unit"), self.pos, end));
                }
            };
            self.pos += c.len_utf8();
            self.skip_spaces();
            let f = self.factor(depth)?;
            u = if divide {
                Unit {
                    dim: u.dim / f.dim,
                    scale: u.scale / f.scale,
                }
            } else {
                Unit {
                    dim: u.dim * f.dim,
                    scale: u.scale * f.scale,
                }
            };
        }
    }

    fn factor(&mut self, depth: u32) -> R<Unit> {
        self.skip_spaces();
        let start = self.pos;
        let base = match self.peek() {
            Some('(') if depth < 16 => {
                self.pos += 1;
                let u = self.product(depth + 1)?;
                self.skip_spaces();
                if self.peek() != Some(')') {
                    return Err(self.err("a `(` in the unit is not closed", start, self.pos));
                }
                self.pos += 1;
                u
            }
            Some('1') => {
                self.pos += 1;
                Unit {
                    dim: Dim::NONE,
                    scale: 1.0,
                }
            }
            Some(c) if c.is_alphabetic() || c == '%' => {
                let end = self.text[start..]
                    .char_indices()
                    .find(|(_, c)| !(c.is_alphabetic() || *c == '%'))
                    .map_or(self.text.len(), |(i, _)| start + i);
                let name = &self.text[start..end];
                self.pos = end;
                named(name).ok_or_else(|| {
                    let names = known_names();
                    UnitError {
                        message: format!("unknown unit `{name}`"),
                        start,
                        end,
                        note: bgc_runtime::suggest::did_you_mean(
                            name,
                            names.iter().map(String::as_str),
                        ),
                    }
                })?
            }
            Some(c) => {
                let end = start + c.len_utf8();
                return Err(self.err(format!("expected a unit name, found `{c}`"), start, end));
            }
            None => return Err(self.err("a unit is missing after the operator", start, start)),
        };
        if self.peek() != Some('^') {
            return Ok(base);
        }
        self.pos += 1;
        let k = self.exponent()?;
        Ok(Unit {
            dim: base.dim.pow(k),
            scale: base.scale.powf(k.to_f64()),
        })
    }

    /// `2`, `-1`, `0.5`, `(1/2)`, `(-3/2)`.
    fn exponent(&mut self) -> R<Rat> {
        let start = self.pos;
        let bracketed = self.peek() == Some('(');
        if bracketed {
            self.pos += 1;
        }
        let numeral = |p: &mut Parser| -> Option<f64> {
            let s = p.pos;
            if p.peek() == Some('-') || p.peek() == Some('+') {
                p.pos += 1;
            }
            while p.peek().is_some_and(|c| c.is_ascii_digit() || c == '.') {
                p.pos += 1;
            }
            p.text[s..p.pos].parse().ok()
        };
        let bad = |p: &Parser| {
            p.err(
                "a unit's exponent is an integer, a decimal or a bracketed fraction \
                 (`^2`, `^-1`, `^0.5`, `^(1/2)`)",
                start,
                p.pos.max(start + 1).min(p.text.len()),
            )
        };
        let Some(n) = numeral(self) else {
            return Err(bad(self));
        };
        let mut k = Rat::from_f64(n).ok_or_else(|| bad(self))?;
        if bracketed {
            if self.peek() == Some('/') {
                self.pos += 1;
                let Some(d) = numeral(self) else {
                    return Err(bad(self));
                };
                let d = Rat::from_f64(d)
                    .filter(|d| !d.is_zero())
                    .ok_or_else(|| bad(self))?;
                k = k * d.recip();
            }
            if self.peek() != Some(')') {
                return Err(bad(self));
            }
            self.pos += 1;
        }
        Ok(k)
    }
}

/// Parses a unit's text (see the module doc).
pub fn parse_unit(text: &str) -> Result<Unit, UnitError> {
    let trimmed = text.trim();
    if trimmed.is_empty() || trimmed == "-" || trimmed == "1" {
        return Ok(Unit {
            dim: Dim::NONE,
            scale: 1.0,
        });
    }
    let offset = text.len() - text.trim_start().len();
    let mut p = Parser {
        text: trimmed,
        pos: 0,
    };
    let shift = |mut e: UnitError| {
        e.start += offset;
        e.end += offset;
        e
    };
    let u = p.product(0).map_err(shift)?;
    p.skip_spaces();
    if p.pos < trimmed.len() {
        let c = trimmed[p.pos..].chars().next().unwrap_or(' ');
        let e = p.err(
            format!("unexpected `{c}` in a unit"),
            p.pos,
            p.pos + c.len_utf8(),
        );
        return Err(shift(e));
    }
    Ok(u)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dim(t: &str) -> String {
        parse_unit(t).unwrap().dim.to_string()
    }

    #[test]
    fn parses_products_quotients_powers_and_prefixes() {
        assert_eq!(dim("N/m"), "N/m");
        assert_eq!(dim("N*s/m"), "kg/s");
        assert_eq!(dim("N.s/m"), "kg/s");
        assert_eq!(dim("kg*m^2"), "kg·m^2");
        assert_eq!(dim("1/m^2"), "1/m^2");
        assert_eq!(dim("m/s/s"), "m/s^2");
        assert_eq!(dim("m^(1/2)"), "m^(1/2)");
        assert_eq!(dim("m^0.5"), "m^(1/2)");
        assert_eq!(dim("rad/s"), "1/s");
        assert_eq!(dim("kg/m^3"), "kg/m^3");
        assert_eq!(dim("N/m^3"), "Pa/m");
        assert_eq!(dim("ohm"), "Ohm");
        assert_eq!(dim("V/A"), "Ohm");
        assert_eq!(dim("Pa*m^3"), "N·m");
        assert_eq!(dim("J"), "N·m");
        assert_eq!(dim("1"), "1");
        assert_eq!(dim("N m"), "N·m");
        assert_eq!(dim("(kg*m)/s^2"), "N");
        let k = parse_unit("kN/mm").unwrap();
        assert_eq!(k.dim.to_string(), "N/m");
        assert!((k.scale - 1e6).abs() < 1e-6);
        assert!((parse_unit("g/cm^3").unwrap().scale - 1000.0).abs() < 1e-9);
        assert_eq!(parse_unit("kg").unwrap().scale, 1.0);
        assert_eq!(parse_unit("min").unwrap().scale, 60.0);
        assert_eq!(dim("mol"), "mol");
        assert_eq!(dim("cd"), "cd");
    }

    #[test]
    fn unknown_names_are_located_and_suggested() {
        let e = parse_unit("N/mm2x").unwrap_err();
        assert!(
            e.message.contains("`mm`") || e.message.contains("unexpected"),
            "{e:?}"
        );
        let e = parse_unit(" kg*Nwt").unwrap_err();
        assert_eq!(e.message, "unknown unit `Nwt`");
        assert_eq!((e.start, e.end), (4, 7));
        let e = parse_unit("Ohmm").unwrap_err();
        assert_eq!(e.note.as_deref(), Some("did you mean `Ohm` or `ohm`?"));
        assert!(parse_unit("m^").is_err());
        assert!(parse_unit("m^(1/0)").is_err());
        assert!(parse_unit("(m").is_err());
    }
}
