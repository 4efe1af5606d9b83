//! Numbers that model code is evaluated over: `f64` for values, [`Dual`] for exact
//! forward-mode derivatives (the Jacobian).
//!
//! Generated code and the interpreter evaluate one generic assignment sequence over any
//! [`Scalar`]; evaluating it over `Dual` seeded with a unit direction gives the exact
//! directional derivative, so the Jacobian needs no finite differences. Comparisons and
//! branches (`min`, `max`, `sign`, `if`) look at the value only, which gives the
//! derivative of the branch taken.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A real number with the operations model equations use.
pub trait Scalar:
    Copy
    + PartialEq
    + std::fmt::Debug
    + From<f64>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// The value, without derivative.
    fn value(self) -> f64;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn tan(self) -> Self;
    fn asin(self) -> Self;
    fn acos(self) -> Self;
    fn atan(self) -> Self;
    fn atan2(self, x: Self) -> Self;
    fn sinh(self) -> Self;
    fn cosh(self) -> Self;
    fn tanh(self) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn log10(self) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn powf(self, exponent: Self) -> Self;
    fn powi(self, exponent: i32) -> Self;
    fn floor(self) -> Self;
    fn ceil(self) -> Self;

    /// `-1`, `0` or `1` (derivative zero).
    fn sign(self) -> Self {
        let v = self.value();
        Self::from(if v > 0.0 {
            1.0
        } else if v < 0.0 {
            -1.0
        } else {
            0.0
        })
    }
    fn min(self, other: Self) -> Self {
        if other.value() < self.value() {
            other
        } else {
            self
        }
    }
    fn max(self, other: Self) -> Self {
        if other.value() > self.value() {
            other
        } else {
            self
        }
    }
    /// Saturation to `[-1, 1]`.
    fn sat(self) -> Self {
        self.max(Self::from(-1.0)).min(Self::from(1.0))
    }
    /// `if cond != 0 { a } else { b }`; both branches are already evaluated.
    fn select(cond: Self, a: Self, b: Self) -> Self {
        if cond.value() != 0.0 {
            a
        } else {
            b
        }
    }
    /// Booleans as numbers: 1 when true, 0 when false.
    fn truth(b: bool) -> Self {
        Self::from(if b { 1.0 } else { 0.0 })
    }
}

impl Scalar for f64 {
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline(always)]
    fn tan(self) -> Self {
        f64::tan(self)
    }
    #[inline(always)]
    fn asin(self) -> Self {
        f64::asin(self)
    }
    #[inline(always)]
    fn acos(self) -> Self {
        f64::acos(self)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        f64::atan(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn sinh(self) -> Self {
        f64::sinh(self)
    }
    #[inline(always)]
    fn cosh(self) -> Self {
        f64::cosh(self)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline(always)]
    fn log10(self) -> Self {
        f64::log10(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn powf(self, exponent: Self) -> Self {
        f64::powf(self, exponent)
    }
    #[inline(always)]
    fn powi(self, exponent: i32) -> Self {
        f64::powi(self, exponent)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        f64::floor(self)
    }
    #[inline(always)]
    fn ceil(self) -> Self {
        f64::ceil(self)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        if other < self {
            other
        } else {
            self
        }
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        if other > self {
            other
        } else {
            self
        }
    }
}

/// A dual number `v + d ε` (ε² = 0): the value and one directional derivative.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Dual {
    pub v: f64,
    pub d: f64,
}

impl Dual {
    pub const fn new(v: f64, d: f64) -> Self {
        Dual { v, d }
    }
    /// The variable we differentiate by: derivative 1.
    pub const fn variable(v: f64) -> Self {
        Dual { v, d: 1.0 }
    }
    #[inline(always)]
    fn chain(self, v: f64, dv: f64) -> Self {
        Dual { v, d: self.d * dv }
    }
}

impl From<f64> for Dual {
    #[inline(always)]
    fn from(v: f64) -> Self {
        Dual { v, d: 0.0 }
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline(always)]
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.v + o.v, self.d + o.d)
    }
}
impl Sub for Dual {
    type Output = Dual;
    #[inline(always)]
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.v - o.v, self.d - o.d)
    }
}
impl Mul for Dual {
    type Output = Dual;
    #[inline(always)]
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.v * o.v, self.d * o.v + self.v * o.d)
    }
}
impl Div for Dual {
    type Output = Dual;
    #[inline(always)]
    fn div(self, o: Dual) -> Dual {
        let v = self.v / o.v;
        Dual::new(v, (self.d - v * o.d) / o.v)
    }
}
impl Neg for Dual {
    type Output = Dual;
    #[inline(always)]
    fn neg(self) -> Dual {
        Dual::new(-self.v, -self.d)
    }
}
impl Add<f64> for Dual {
    type Output = Dual;
    #[inline(always)]
    fn add(self, o: f64) -> Dual {
        Dual::new(self.v + o, self.d)
    }
}
impl Sub<f64> for Dual {
    type Output = Dual;
    #[inline(always)]
    fn sub(self, o: f64) -> Dual {
        Dual::new(self.v - o, self.d)
    }
}
impl Mul<f64> for Dual {
    type Output = Dual;
    #[inline(always)]
    fn mul(self, o: f64) -> Dual {
        Dual::new(self.v * o, self.d * o)
    }
}
impl Div<f64> for Dual {
    type Output = Dual;
    #[inline(always)]
    fn div(self, o: f64) -> Dual {
        Dual::new(self.v / o, self.d / o)
    }
}

impl Scalar for Dual {
    fn value(self) -> f64 {
        self.v
    }
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn tan(self) -> Self {
        let t = self.v.tan();
        self.chain(t, 1.0 + t * t)
    }
    fn asin(self) -> Self {
        self.chain(self.v.asin(), 1.0 / (1.0 - self.v * self.v).sqrt())
    }
    fn acos(self) -> Self {
        self.chain(self.v.acos(), -1.0 / (1.0 - self.v * self.v).sqrt())
    }
    fn atan(self) -> Self {
        self.chain(self.v.atan(), 1.0 / (1.0 + self.v * self.v))
    }
    fn atan2(self, x: Self) -> Self {
        let r2 = self.v * self.v + x.v * x.v;
        Dual::new(self.v.atan2(x.v), (x.v * self.d - self.v * x.d) / r2)
    }
    fn sinh(self) -> Self {
        self.chain(self.v.sinh(), self.v.cosh())
    }
    fn cosh(self) -> Self {
        self.chain(self.v.cosh(), self.v.sinh())
    }
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        self.chain(t, 1.0 - t * t)
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    fn log10(self) -> Self {
        self.chain(self.v.log10(), 1.0 / (self.v * std::f64::consts::LN_10))
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn abs(self) -> Self {
        if self.v < 0.0 {
            -self
        } else {
            self
        }
    }
    fn powf(self, exponent: Self) -> Self {
        let v = self.v.powf(exponent.v);
        // d(a^b) = b a^(b-1) da + a^b ln(a) db; the ln term only when b varies.
        let mut d = exponent.v * self.v.powf(exponent.v - 1.0) * self.d;
        if exponent.d != 0.0 {
            d += v * self.v.ln() * exponent.d;
        }
        Dual::new(v, d)
    }
    fn powi(self, exponent: i32) -> Self {
        let v = self.v.powi(exponent);
        let d = if exponent == 0 {
            0.0
        } else {
            exponent as f64 * self.v.powi(exponent - 1) * self.d
        };
        Dual::new(v, d)
    }
    fn floor(self) -> Self {
        Dual::new(self.v.floor(), 0.0)
    }
    fn ceil(self) -> Self {
        Dual::new(self.v.ceil(), 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn derivative(f: impl Fn(Dual) -> Dual, x: f64) -> f64 {
        f(Dual::variable(x)).d
    }

    fn central(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-6 * x.abs().max(1.0);
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    #[test]
    fn dual_derivatives_match_central_differences() {
        let x = 0.37;
        type Case = (Box<dyn Fn(Dual) -> Dual>, Box<dyn Fn(f64) -> f64>);
        let cases: Vec<Case> = vec![
            (
                Box::new(|a: Dual| a.sin() * a.cos()),
                Box::new(|a: f64| a.sin() * a.cos()),
            ),
            (Box::new(|a: Dual| a.tan()), Box::new(|a: f64| a.tan())),
            (
                Box::new(|a: Dual| a.asin() + a.acos() * 2.0),
                Box::new(|a: f64| a.asin() + a.acos() * 2.0),
            ),
            (
                Box::new(|a: Dual| a.atan2(Dual::from(0.5) + a)),
                Box::new(|a: f64| a.atan2(0.5 + a)),
            ),
            (
                Box::new(|a: Dual| a.sinh() / a.cosh() - a.tanh()),
                Box::new(|a: f64| a.sinh() / a.cosh() - a.tanh()),
            ),
            (
                Box::new(|a: Dual| a.exp().ln() + a.log10()),
                Box::new(|a: f64| a.exp().ln() + a.log10()),
            ),
            (
                Box::new(|a: Dual| a.sqrt() * a.powf(Dual::from(1.7))),
                Box::new(|a: f64| a.sqrt() * a.powf(1.7)),
            ),
            (Box::new(|a: Dual| a.powf(a)), Box::new(|a: f64| a.powf(a))),
            (
                Box::new(|a: Dual| a.powi(3) - (-a).abs()),
                Box::new(|a: f64| a.powi(3) - (-a).abs()),
            ),
            (
                Box::new(|a: Dual| Dual::from(1.0) / (a * a + 1.0)),
                Box::new(|a: f64| 1.0 / (a * a + 1.0)),
            ),
        ];
        for (i, (dual, real)) in cases.iter().enumerate() {
            let exact = derivative(dual, x);
            let approx = central(real, x);
            assert!(
                (exact - approx).abs() < 1e-7 * approx.abs().max(1.0),
                "case {i}: dual {exact} vs central {approx}"
            );
        }
    }

    #[test]
    fn branches_follow_the_value() {
        let a = Dual::variable(2.0);
        assert_eq!(a.max(Dual::from(1.0)).d, 1.0);
        assert_eq!(a.min(Dual::from(1.0)).d, 0.0);
        assert_eq!((a * 3.0).sat(), Dual::from(1.0));
        assert_eq!(Dual::variable(-0.5).sat().d, 1.0);
        assert_eq!(Scalar::sign(Dual::variable(-3.0)).v, -1.0);
    }
}
