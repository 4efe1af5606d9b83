//! Designs of experiments, response surfaces and validity-zone searches (the method's
//! section 7; thesis ch. 6).
//!
//! - [`design`]: point sets in coded units (`-1` low, `+1` high): two-level factorials
//!   in Yates order, fractional factorials from generators, central composite,
//!   Box-Behnken, Latin hypercube and the thesis's 17-point design; coded <-> natural.
//! - [`fit`]: least-squares response surfaces (linear, interaction, quadratic) with
//!   R², adjusted and predicted R², ANOVA and lack of fit.
//! - [`contour`]: level lines of gridded values (marching squares).
//! - [`zone`]: where a response is below a threshold, found with few evaluations:
//!   the thesis's response-surface algorithm and an adaptive lattice refinement.
//! - [`svg`]: a minimal SVG map of evaluated points and a boundary.
//!
//! Everything here is pure: no files, no models. The zone search takes an evaluator
//! closure, so it is tested on analytic functions and driven by a model elsewhere.

pub mod contour;
pub mod design;
pub mod fit;
pub mod svg;
pub mod zone;

/// One factor: a parameter name and the natural values coded `-1` (`low`) and `+1`
/// (`high`).
#[derive(Clone, Debug, PartialEq)]
pub struct Factor {
    pub name: String,
    pub low: f64,
    pub high: f64,
}

impl Factor {
    /// A factor with a finite range of positive width, else an error saying which.
    pub fn new(name: &str, low: f64, high: f64) -> Result<Factor, String> {
        let name = name.trim();
        if name.is_empty() {
            return Err("a factor needs a name: expected NAME=LO:HI".into());
        }
        if !(low.is_finite() && high.is_finite()) {
            return Err(format!(
                "range of `{name}`: {low}:{high} is not finite; give two finite numbers LO:HI"
            ));
        }
        if high <= low {
            return Err(format!(
                "range of `{name}`: {low}:{high} has no width; give LO:HI with LO < HI"
            ));
        }
        Ok(Factor {
            name: name.to_string(),
            low,
            high,
        })
    }

    /// Parses `NAME=LO:HI`.
    pub fn parse(spec: &str) -> Result<Factor, String> {
        let (name, range) = spec
            .split_once('=')
            .ok_or_else(|| format!("`{spec}`: expected NAME=LO:HI, e.g. m_L=0.1:300"))?;
        let (lo, hi) = range
            .split_once(':')
            .ok_or_else(|| format!("`{spec}`: expected NAME=LO:HI, e.g. m_L=0.1:300"))?;
        let number = |s: &str| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{spec}`: `{}` is not a number", s.trim()))
        };
        Factor::new(name, number(lo)?, number(hi)?)
    }

    pub fn centre(&self) -> f64 {
        0.5 * (self.low + self.high)
    }

    pub fn half_width(&self) -> f64 {
        0.5 * (self.high - self.low)
    }

    /// Natural value of a coded level; exactly `low` at `-1` and `high` at `+1`.
    pub fn natural(&self, coded: f64) -> f64 {
        0.5 * ((1.0 - coded) * self.low + (1.0 + coded) * self.high)
    }

    /// Coded level of a natural value.
    pub fn coded(&self, natural: f64) -> f64 {
        (natural - self.centre()) / self.half_width()
    }
}

/// Checks that no two factors share a name.
pub fn check_distinct(factors: &[Factor]) -> Result<(), String> {
    for (i, f) in factors.iter().enumerate() {
        if factors[..i].iter().any(|g| g.name == f.name) {
            return Err(format!("factor `{}` is given twice", f.name));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_parse_and_code_both_ways() {
        let f = Factor::parse("m_L=0.1:300").unwrap();
        assert_eq!(f.name, "m_L");
        assert_eq!(f.natural(-1.0), 0.1);
        assert_eq!(f.natural(1.0), 300.0);
        assert!((f.coded(150.05) - 0.0).abs() < 1e-15);
        assert!((f.coded(f.natural(0.37)) - 0.37).abs() < 1e-14);
    }

    #[test]
    fn ranges_without_width_or_numbers_are_refused() {
        let e = Factor::parse("omega=3:3").unwrap_err();
        assert!(e.contains("no width") && e.contains("omega"), "{e}");
        let e = Factor::parse("omega=5:1").unwrap_err();
        assert!(e.contains("no width"), "{e}");
        let e = Factor::parse("omega=1:x").unwrap_err();
        assert!(e.contains("`x` is not a number"), "{e}");
        let e = Factor::parse("omega").unwrap_err();
        assert!(e.contains("NAME=LO:HI"), "{e}");
        let e = Factor::parse("omega=1:inf").unwrap_err();
        assert!(e.contains("not finite"), "{e}");
        let e = check_distinct(&[
            Factor::new("a", 0.0, 1.0).unwrap(),
            Factor::new("a", 0.0, 2.0).unwrap(),
        ])
        .unwrap_err();
        assert!(e.contains("twice"), "{e}");
    }
}
