//! Dimensions over the seven SI base units, with rational exponents, and how they
//! are written (`N`, `N·m`, `m/s`, `kg/m^3`, `1`).

use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

/// An exact rational number (normalised: `den > 0`, `gcd(num, den) = 1`). Exponents
/// of dimensions stay small, so `i64` with checked arithmetic is ample; an overflow
/// saturates to a value no real model produces, never a panic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rat {
    num: i64,
    den: i64,
}

fn gcd(mut a: i64, mut b: i64) -> i64 {
    a = a.abs();
    b = b.abs();
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

impl Rat {
    pub const ZERO: Rat = Rat { num: 0, den: 1 };
    pub const ONE: Rat = Rat { num: 1, den: 1 };

    pub fn new(num: i64, den: i64) -> Rat {
        if den == 0 {
            return Rat::ZERO;
        }
        let g = gcd(num, den);
        let s = if den < 0 { -1 } else { 1 };
        Rat {
            num: s * num / g,
            den: s * den / g,
        }
    }
    pub fn int(n: i64) -> Rat {
        Rat::new(n, 1)
    }
    pub fn is_zero(self) -> bool {
        self.num == 0
    }
    pub fn recip(self) -> Rat {
        Rat::new(self.den, self.num)
    }
    pub fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }
    /// The exact rational of a decimal exponent (`0.5`, `-2`, `1.5`), if it is one with
    /// a denominator of at most 1000.
    pub fn from_f64(v: f64) -> Option<Rat> {
        if !v.is_finite() || v.abs() > 1e6 {
            return None;
        }
        (1..=1000i64).find_map(|den| {
            let n = v * den as f64;
            (n.fract() == 0.0).then(|| Rat::new(n as i64, den))
        })
    }
    fn checked(num: Option<i64>, den: Option<i64>) -> Rat {
        match (num, den) {
            (Some(n), Some(d)) => Rat::new(n, d),
            _ => Rat::new(i64::MAX / 2, 1),
        }
    }
}

impl Add for Rat {
    type Output = Rat;
    fn add(self, o: Rat) -> Rat {
        let num = self
            .num
            .checked_mul(o.den)
            .and_then(|a| o.num.checked_mul(self.den).and_then(|b| a.checked_add(b)));
        Rat::checked(num, self.den.checked_mul(o.den))
    }
}
impl Neg for Rat {
    type Output = Rat;
    fn neg(self) -> Rat {
        Rat::new(-self.num, self.den)
    }
}
impl Sub for Rat {
    type Output = Rat;
    fn sub(self, o: Rat) -> Rat {
        self + (-o)
    }
}
impl Mul for Rat {
    type Output = Rat;
    fn mul(self, o: Rat) -> Rat {
        Rat::checked(self.num.checked_mul(o.num), self.den.checked_mul(o.den))
    }
}

impl fmt::Display for Rat {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "({}/{})", self.num, self.den)
        }
    }
}

/// The SI base units, in the order of [`Dim`]'s exponents.
pub const BASE: [&str; 7] = ["kg", "m", "s", "A", "K", "mol", "cd"];

/// A physical dimension: the exponents of kg, m, s, A, K, mol, cd. Dimensionless
/// (`rad`, a ratio) is all zeros.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Dim(pub [Rat; 7]);

impl Default for Rat {
    fn default() -> Rat {
        Rat::ZERO
    }
}

impl Dim {
    pub const NONE: Dim = Dim([Rat::ZERO; 7]);

    /// `kg^a m^b s^c A^d` (the four that mechanics and circuits need).
    pub fn of(kg: i64, m: i64, s: i64, a: i64) -> Dim {
        let mut d = Dim::NONE;
        d.0[0] = Rat::int(kg);
        d.0[1] = Rat::int(m);
        d.0[2] = Rat::int(s);
        d.0[3] = Rat::int(a);
        d
    }
    pub fn base(i: usize) -> Dim {
        let mut d = Dim::NONE;
        d.0[i] = Rat::ONE;
        d
    }
    pub fn power() -> Dim {
        Dim::of(1, 2, -3, 0)
    }
    pub fn time() -> Dim {
        Dim::of(0, 0, 1, 0)
    }
    pub fn is_none(&self) -> bool {
        self.0.iter().all(|r| r.is_zero())
    }
    pub fn pow(self, k: Rat) -> Dim {
        Dim(self.0.map(|r| r * k))
    }
    pub fn recip(self) -> Dim {
        self.pow(-Rat::ONE)
    }
}

// Dimensions multiply by adding exponents.
#[allow(clippy::suspicious_arithmetic_impl)]
impl Mul for Dim {
    type Output = Dim;
    fn mul(self, o: Dim) -> Dim {
        let mut d = self;
        for (a, b) in d.0.iter_mut().zip(o.0) {
            *a = *a + b;
        }
        d
    }
}
#[allow(clippy::suspicious_arithmetic_impl)]
impl std::ops::Div for Dim {
    type Output = Dim;
    fn div(self, o: Dim) -> Dim {
        self * o.recip()
    }
}

/// Named units a dimension may be written with, tried as one factor before the base
/// units (energy is written `N·m`, as torque; `J` would read oddly on a rotational
/// bond).
const NAMED: [(&str, [i64; 4]); 9] = [
    ("N", [1, 1, -2, 0]),
    ("Pa", [1, -1, -2, 0]),
    ("W", [1, 2, -3, 0]),
    ("V", [1, 2, -3, -1]),
    ("Ohm", [1, 2, -3, -2]),
    ("H", [1, 2, -2, -2]),
    ("F", [-1, -2, 4, 2]),
    ("C", [0, 0, 1, 1]),
    ("Wb", [1, 2, -2, -1]),
];

/// The base-unit part of a dimension as `a·b^2/c`, and its complexity (the sum of
/// the absolute exponents, a `(p/q)` exponent counting 2 more).
fn base_text(d: &Dim) -> (String, u32) {
    let mut num = Vec::new();
    let mut den = Vec::new();
    let mut cost = 0;
    for (i, r) in d.0.iter().enumerate() {
        if r.is_zero() {
            continue;
        }
        let neg = r.num < 0;
        let a = if neg { -*r } else { *r };
        cost += (a.num / a.den).unsigned_abs() as u32 + if a.den == 1 { 0 } else { 3 };
        let t = if a == Rat::ONE {
            BASE[i].to_string()
        } else {
            format!("{}^{a}", BASE[i])
        };
        if neg {
            den.push(t);
        } else {
            num.push(t);
        }
    }
    let text = match (num.is_empty(), den.len()) {
        (true, 0) => "1".to_string(),
        (_, 0) => num.join("·"),
        (true, _) => format!("1/{}", den.join("/")),
        (false, _) => format!("{}/{}", num.join("·"), den.join("/")),
    };
    (text, cost)
}

impl fmt::Display for Dim {
    /// The shortest of: base units only, or one named unit (holding all the mass) (N, Pa, W, V, ...) to the
    /// power ±1 times base units: `N`, `N·m`, `N·s/m`, `m^3/s`, `kg/m^3`, `1`.
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let (mut best, mut best_cost) = base_text(self);
        for (name, e) in NAMED {
            let named = Dim::of(e[0], e[1], e[2], e[3]);
            for (k, rest) in [(1, *self / named), (-1, *self * named)] {
                // The named unit takes all the mass (`m/s^2`, not `N/kg`).
                if !rest.0[0].is_zero() {
                    continue;
                }
                let (rt, rc) = base_text(&rest);
                let cost = rc + 1;
                if cost >= best_cost {
                    continue;
                }
                best_cost = cost;
                best = match (k, rt.as_str()) {
                    (1, "1") => name.to_string(),
                    (1, r) if r.starts_with("1/") => format!("{name}{}", &r[1..]),
                    (1, r) => format!("{name}·{r}"),
                    (_, "1") => format!("1/{name}"),
                    (_, r) => match r.split_once('/') {
                        Some((n, d)) if n != "1" => format!("{n}/{name}/{d}"),
                        Some((_, d)) => format!("1/{name}/{d}"),
                        None => format!("{r}/{name}"),
                    },
                };
            }
        }
        f.write_str(&best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dimensions_print_in_their_usual_names() {
        assert_eq!(Dim::of(1, 1, -2, 0).to_string(), "N");
        assert_eq!(Dim::of(1, 2, -2, 0).to_string(), "N·m");
        assert_eq!(Dim::of(1, 0, -1, 0).to_string(), "kg/s");
        assert_eq!(Dim::of(0, 1, -1, 0).to_string(), "m/s");
        assert_eq!(Dim::of(0, 3, -1, 0).to_string(), "m^3/s");
        assert_eq!(Dim::of(1, -3, 0, 0).to_string(), "kg/m^3");
        assert_eq!(Dim::of(1, 0, -2, 0).to_string(), "N/m");
        assert_eq!(Dim::of(0, 0, -1, 0).to_string(), "1/s");
        assert_eq!(Dim::NONE.to_string(), "1");
        assert_eq!(Dim::of(1, 2, -3, 0).to_string(), "W");
        assert_eq!(Dim::of(1, 2, -3, -1).to_string(), "V");
        assert_eq!(
            Dim::of(0, 1, 0, 0).pow(Rat::new(1, 2)).to_string(),
            "m^(1/2)"
        );
    }

    #[test]
    fn rationals_normalise() {
        assert_eq!(Rat::new(2, -4), Rat::new(-1, 2));
        assert_eq!(Rat::new(1, 2) + Rat::new(1, 3), Rat::new(5, 6));
        assert_eq!(Rat::from_f64(0.5), Some(Rat::new(1, 2)));
        assert_eq!(Rat::from_f64(-3.0), Some(Rat::int(-3)));
    }
}
