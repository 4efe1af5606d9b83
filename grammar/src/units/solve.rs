//! Dimensions as linear forms over unknowns, and their incremental elimination.
//!
//! A dimension is a vector of exponents, so products are sums and powers are
//! multiples: every dimension the checker meets is a known part times unknowns to
//! rational powers (a [`Form`]), and every check is a linear equation between two
//! forms. [`Solver`] keeps the equations accepted so far in reduced form (each
//! eliminated unknown written over the free ones) and refuses an equation that
//! contradicts them.

use super::dim::{Dim, Rat};

/// `c · Π x_v^k` (in exponent space: `c + Σ k x_v`), terms sorted by unknown, none
/// with a zero power.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Form {
    pub c: Dim,
    pub terms: Vec<(usize, Rat)>,
}

impl Form {
    pub fn known(d: Dim) -> Form {
        Form {
            c: d,
            terms: Vec::new(),
        }
    }
    pub fn var(v: usize) -> Form {
        Form {
            c: Dim::NONE,
            terms: vec![(v, Rat::ONE)],
        }
    }
    /// The dimension, when no unknown is left.
    pub fn dim(&self) -> Option<Dim> {
        self.terms.is_empty().then_some(self.c)
    }
    /// `self · other^k`.
    pub fn mul_pow(&self, other: &Form, k: Rat) -> Form {
        let mut terms = self.terms.clone();
        for &(v, a) in &other.terms {
            match terms.binary_search_by_key(&v, |t| t.0) {
                Ok(i) => terms[i].1 = terms[i].1 + a * k,
                Err(i) => terms.insert(i, (v, a * k)),
            }
        }
        terms.retain(|t| !t.1.is_zero());
        Form {
            c: self.c * other.c.pow(k),
            terms,
        }
    }
    pub fn mul(&self, o: &Form) -> Form {
        self.mul_pow(o, Rat::ONE)
    }
    pub fn div(&self, o: &Form) -> Form {
        self.mul_pow(o, -Rat::ONE)
    }
    pub fn pow(&self, k: Rat) -> Form {
        Form::known(Dim::NONE).mul_pow(self, k)
    }
    pub fn times(&self, d: Dim) -> Form {
        self.mul(&Form::known(d))
    }
    fn coefficient(&self, v: usize) -> Option<Rat> {
        self.terms
            .binary_search_by_key(&v, |t| t.0)
            .ok()
            .map(|i| self.terms[i].1)
    }
}

/// The equations accepted so far, as eliminated unknown -> its form over free ones.
///
/// The forms are kept over free unknowns only, so [`Solver::reduce`] is one substitution
/// per term. When an equation eliminates an unknown, only the forms that mention it are
/// rewritten: `users` indexes them, so a model's checks cost in proportion to the
/// substitutions they make, not (as a scan of every form would) the number of unknowns
/// eliminated so far, which made the check of a 10,000-mass chain quadratic.
#[derive(Default)]
pub struct Solver {
    solved: std::collections::BTreeMap<usize, Form>,
    /// Free unknown -> the eliminated unknowns whose forms may mention it (an entry can
    /// be stale after a substitution cancels the term; it is then skipped).
    users: std::collections::HashMap<usize, std::collections::BTreeSet<usize>>,
}

impl Solver {
    /// `f` with every eliminated unknown replaced by its form.
    pub fn reduce(&self, f: &Form) -> Form {
        let mut out = Form::known(f.c);
        for &(v, k) in &f.terms {
            match self.solved.get(&v) {
                Some(s) => out = out.mul_pow(s, k),
                None => out = out.mul_pow(&Form::var(v), k),
            }
        }
        out
    }

    /// Accepts `a = b`, or returns `a / b` reduced (a known, non-trivial dimension)
    /// when the equations so far contradict it.
    pub fn equate(&mut self, a: &Form, b: &Form) -> Result<(), Dim> {
        let r = self.reduce(&a.div(b));
        let Some(&(v, k)) = r.terms.last() else {
            return if r.c.is_none() { Ok(()) } else { Err(r.c) };
        };
        // r = 0 (exponent space): x_v = -(r - k x_v) / k.
        let rest = r.mul_pow(&Form::var(v), -k);
        let value = rest.pow(-k.recip());
        for user in self.users.remove(&v).unwrap_or_default() {
            let Some(form) = self.solved.get_mut(&user) else {
                continue;
            };
            let Some(kv) = form.coefficient(v) else {
                continue;
            };
            *form = form.mul_pow(&Form::var(v), -kv).mul_pow(&value, kv);
            for &(w, _) in &form.terms {
                self.users.entry(w).or_default().insert(user);
            }
        }
        for &(w, _) in &value.terms {
            self.users.entry(w).or_default().insert(v);
        }
        self.solved.insert(v, value);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eliminates_and_refuses_contradictions() {
        let mut s = Solver::default();
        let n = Dim::of(1, 1, -2, 0);
        let m = Dim::of(0, 1, 0, 0);
        // x0 · x1 = N·m, x1 = m  =>  x0 = N.
        s.equate(&Form::var(0).mul(&Form::var(1)), &Form::known(n * m))
            .unwrap();
        s.equate(&Form::var(1), &Form::known(m)).unwrap();
        assert_eq!(s.reduce(&Form::var(0)).dim(), Some(n));
        // x2^2 = x0  =>  x2 = N^(1/2).
        s.equate(&Form::var(2).pow(Rat::int(2)), &Form::var(0))
            .unwrap();
        assert_eq!(s.reduce(&Form::var(2)).dim(), Some(n.pow(Rat::new(1, 2))));
        // x0 = m contradicts: the residue is N/m.
        let e = s.equate(&Form::var(0), &Form::known(m)).unwrap_err();
        assert_eq!(e, n / m);
        // A free unknown stays free.
        assert_eq!(s.reduce(&Form::var(7)).dim(), None);
    }

    /// The elimination as first written: after each equation, every form is scanned for
    /// the eliminated unknown. Quadratic, but plainly right: the oracle of the indexed one.
    #[derive(Default)]
    struct ScanningSolver {
        solved: std::collections::BTreeMap<usize, Form>,
    }

    impl ScanningSolver {
        fn reduce(&self, f: &Form) -> Form {
            let mut out = Form::known(f.c);
            for &(v, k) in &f.terms {
                let term = self.solved.get(&v).cloned().unwrap_or(Form::var(v));
                out = out.mul_pow(&term, k);
            }
            out
        }
        fn equate(&mut self, a: &Form, b: &Form) -> Result<(), Dim> {
            let r = self.reduce(&a.div(b));
            let Some(&(v, k)) = r.terms.last() else {
                return if r.c.is_none() { Ok(()) } else { Err(r.c) };
            };
            let value = r.mul_pow(&Form::var(v), -k).pow(-k.recip());
            for s in self.solved.values_mut() {
                if let Some(kv) = s.coefficient(v) {
                    *s = s.mul_pow(&Form::var(v), -kv).mul_pow(&value, kv);
                }
            }
            self.solved.insert(v, value);
            Ok(())
        }
    }

    #[test]
    fn the_indexed_elimination_agrees_with_scanning_every_form() {
        // Random systems of products and powers of a dozen unknowns and known
        // dimensions, consistent and contradictory ones mixed: both solvers accept
        // and refuse the same equations, and reduce every unknown to the same form.
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move |n: u64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed % n
        };
        let mut refused = 0;
        for _ in 0..200 {
            let (mut fast, mut oracle) = (Solver::default(), ScanningSolver::default());
            for _ in 0..30 {
                let mut side = || {
                    let mut f = Form::known(Dim::of(
                        next(3) as i64 - 1,
                        next(3) as i64 - 1,
                        next(5) as i64 - 2,
                        0,
                    ));
                    for _ in 0..next(4) {
                        let power = Rat::new(next(5) as i64 - 2, 1 + next(2) as i64);
                        f = f.mul_pow(&Form::var(next(12) as usize), power);
                    }
                    f
                };
                let (a, b) = (side(), side());
                let (x, y) = (fast.equate(&a, &b), oracle.equate(&a, &b));
                assert_eq!(x, y, "{a:?} = {b:?}");
                refused += usize::from(x.is_err());
            }
            for v in 0..12 {
                assert_eq!(fast.reduce(&Form::var(v)), oracle.reduce(&Form::var(v)));
            }
        }
        assert!(refused > 100, "the systems must also contradict: {refused}");
    }
}
