//! Experiment designs as point sets in coded units (`-1` low, `0` centre, `+1` high).
//!
//! Guarantees:
//! - Two-level factorials list their runs in standard (Yates) order: the first factor
//!   alternates fastest (`(1), a, b, ab, c, ...`).
//! - Every constructor checks its arguments and returns an error naming what is wrong
//!   (too few factors, an unknown generator letter, ...); none panics.
//! - The Latin hypercube is a pure function of `(k, n, seed)`: the same seed gives the
//!   same design on every platform.
//! - [`Design::natural`] maps coded levels to natural units with each [`Factor`]'s
//!   `low` at `-1` and `high` at `+1`; rotatable CCD axial points (`|alpha| > 1`) lie
//!   outside the ranges, as in the textbooks.

use super::Factor;

/// A design: its name and its runs in coded units, one `Vec` of `k` levels per run.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// What the design is, e.g. `"central composite (rotatable, alpha = 1.414)"`.
    pub description: String,
    pub coded: Vec<Vec<f64>>,
}

impl Design {
    pub fn runs(&self) -> usize {
        self.coded.len()
    }

    /// The runs in natural units of `factors` (one per coded column).
    pub fn natural(&self, factors: &[Factor]) -> Result<Vec<Vec<f64>>, String> {
        let k = self.coded.first().map_or(factors.len(), Vec::len);
        if k != factors.len() {
            return Err(format!(
                "the design has {k} factors but {} ranges were given",
                factors.len()
            ));
        }
        Ok(self
            .coded
            .iter()
            .map(|run| {
                run.iter()
                    .zip(factors)
                    .map(|(c, f)| f.natural(*c))
                    .collect()
            })
            .collect())
    }
}

/// Largest number of factors of a two-level factorial (2^20 runs).
pub const MAX_FACTORIAL_FACTORS: usize = 20;

/// The full `2^k` factorial in Yates order.
pub fn full_factorial(k: usize) -> Result<Design, String> {
    if k == 0 || k > MAX_FACTORIAL_FACTORS {
        return Err(format!(
            "a 2^k factorial needs 1 to {MAX_FACTORIAL_FACTORS} factors, got {k}"
        ));
    }
    Ok(Design {
        description: format!("2^{k} full factorial (Yates order)"),
        coded: yates(k),
    })
}

fn yates(k: usize) -> Vec<Vec<f64>> {
    (0..1usize << k)
        .map(|run| {
            (0..k)
                .map(|j| if run >> j & 1 == 1 { 1.0 } else { -1.0 })
                .collect()
        })
        .collect()
}

/// Factor letters: `A` is the first factor.
fn letter(j: usize) -> char {
    (b'A' + j as u8) as char
}

/// A generator of a fractional factorial: the factor `target` (a letter index) is set
/// to `sign` times the product of the factors in `word`.
#[derive(Clone, Debug, PartialEq)]
pub struct Generator {
    pub target: usize,
    pub sign: f64,
    pub word: Vec<usize>,
}

impl Generator {
    /// Parses `D=ABC` or `D=-ABC` (letters are factors in the order given, `A` first).
    pub fn parse(spec: &str) -> Result<Generator, String> {
        let bad = || {
            format!("generator `{spec}`: expected LETTER=WORD such as D=ABC or E=-ABD (A is the first factor)")
        };
        let (target, word) = spec.split_once('=').ok_or_else(bad)?;
        let target = target.trim();
        let mut word = word.trim();
        let sign = if let Some(rest) = word.strip_prefix('-') {
            word = rest;
            -1.0
        } else {
            word = word.strip_prefix('+').unwrap_or(word);
            1.0
        };
        let index = |c: char| -> Result<usize, String> {
            let c = c.to_ascii_uppercase();
            if c.is_ascii_uppercase() {
                Ok((c as u8 - b'A') as usize)
            } else {
                Err(bad())
            }
        };
        let mut chars = target.chars();
        let (Some(t), None) = (chars.next(), chars.next()) else {
            return Err(bad());
        };
        let target = index(t)?;
        let word: Vec<usize> = word.chars().map(index).collect::<Result<_, _>>()?;
        if word.is_empty() {
            return Err(bad());
        }
        Ok(Generator { target, sign, word })
    }
}

/// A `2^(k-p)` fractional factorial: the first `k - p` factors form a full factorial
/// in Yates order; each of the last `p` is set by exactly one generator from base
/// factors. The description states the generators and the resolution.
pub fn fractional_factorial(k: usize, generators: &[Generator]) -> Result<Design, String> {
    let p = generators.len();
    if p == 0 {
        return Err("a fractional factorial needs at least one generator, e.g. --generator D=ABC; without one it is the full factorial".into());
    }
    if k > 26 {
        return Err(format!(
            "a fractional factorial names factors A..Z: at most 26, got {k}"
        ));
    }
    if p >= k {
        return Err(format!(
            "{p} generators for {k} factors leave no base factors; a 2^(k-p) design needs p < k"
        ));
    }
    let base = k - p;
    let mut seen = vec![false; k];
    for g in generators {
        let name = |j: usize| letter(j).to_string();
        if g.target < base || g.target >= k {
            return Err(format!(
                "generator for {}: with {k} factors and {p} generators the generated factors are {}..{}",
                name(g.target.min(25)),
                letter(base),
                letter(k - 1)
            ));
        }
        if std::mem::replace(&mut seen[g.target], true) {
            return Err(format!("factor {} has two generators", letter(g.target)));
        }
        if let Some(&w) = g.word.iter().find(|&&w| w >= base) {
            return Err(format!(
                "generator for {}: {} is not a base factor (the base factors are A..{})",
                letter(g.target),
                letter(w.min(25)),
                letter(base - 1)
            ));
        }
        let mut sorted = g.word.clone();
        sorted.sort_unstable();
        sorted.dedup();
        if sorted.len() != g.word.len() {
            return Err(format!(
                "generator for {}: a letter repeats in the word",
                letter(g.target)
            ));
        }
    }
    let mut generators = generators.to_vec();
    generators.sort_by_key(|g| g.target);
    let coded = yates(base)
        .into_iter()
        .map(|mut run| {
            for g in &generators {
                let v = g.sign * g.word.iter().map(|&w| run[w]).product::<f64>();
                run.push(v);
            }
            run
        })
        .collect();
    let words: Vec<String> = generators
        .iter()
        .map(|g| {
            format!(
                "{}={}{}",
                letter(g.target),
                if g.sign < 0.0 { "-" } else { "" },
                g.word.iter().map(|&w| letter(w)).collect::<String>()
            )
        })
        .collect();
    let resolution = resolution(&generators);
    Ok(Design {
        description: format!(
            "2^({k}-{p}) fractional factorial, generators {}, resolution {}",
            words.join(" "),
            roman(resolution)
        ),
        coded,
    })
}

/// The resolution: the shortest word of the defining relation (every product of
/// generator words `target * word`).
pub fn resolution(generators: &[Generator]) -> u32 {
    let masks: Vec<u32> = generators
        .iter()
        .map(|g| g.word.iter().fold(1u32 << g.target, |m, &w| m ^ (1 << w)))
        .collect();
    (1u32..1 << masks.len())
        .map(|subset| {
            masks
                .iter()
                .enumerate()
                .filter(|(i, _)| subset >> i & 1 == 1)
                .fold(0u32, |m, (_, w)| m ^ w)
                .count_ones()
        })
        .min()
        .unwrap_or(0)
}

fn roman(n: u32) -> String {
    match n {
        1 => "I".into(),
        2 => "II".into(),
        3 => "III".into(),
        4 => "IV".into(),
        5 => "V".into(),
        6 => "VI".into(),
        7 => "VII".into(),
        8 => "VIII".into(),
        _ => n.to_string(),
    }
}

/// Where the axial points of a central composite design lie.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Alpha {
    /// `alpha = (2^k)^(1/4)`: the prediction variance depends only on the distance
    /// from the centre.
    Rotatable,
    /// `alpha = 1`: axial points on the faces; three levels per factor.
    FaceCentred,
    /// A given `alpha > 0`.
    Value(f64),
}

impl Alpha {
    pub fn value(self, k: usize) -> f64 {
        match self {
            Alpha::Rotatable => (2f64.powi(k as i32)).powf(0.25),
            Alpha::FaceCentred => 1.0,
            Alpha::Value(a) => a,
        }
    }
}

/// A central composite design: the `2^k` factorial (Yates order), the `2k` axial
/// points `(-alpha, 0, ..), (+alpha, 0, ..), (0, -alpha, ..), ...`, then `centre`
/// centre points.
pub fn central_composite(k: usize, alpha: Alpha, centre: usize) -> Result<Design, String> {
    if !(2..=MAX_FACTORIAL_FACTORS).contains(&k) {
        return Err(format!(
            "a central composite design needs 2 to {MAX_FACTORIAL_FACTORS} factors, got {k}"
        ));
    }
    let a = alpha.value(k);
    if !(a.is_finite() && a > 0.0) {
        return Err(format!("alpha must be a positive number, got {a}"));
    }
    let mut coded = yates(k);
    for j in 0..k {
        for s in [-a, a] {
            let mut run = vec![0.0; k];
            run[j] = s;
            coded.push(run);
        }
    }
    coded.extend(std::iter::repeat_n(vec![0.0; k], centre));
    let kind = match alpha {
        Alpha::Rotatable => "rotatable",
        Alpha::FaceCentred => "face-centred",
        Alpha::Value(_) => "given alpha",
    };
    Ok(Design {
        description: format!(
            "central composite ({kind}, alpha = {a:.6}), {k} factors, {centre} centre points"
        ),
        coded,
    })
}

/// The Box-Behnken design for 3 to 5 factors: for every pair of factors (in order
/// `(A,B), (A,C), .., (B,C), ..`) the `2^2` factorial in Yates order with the other
/// factors at 0, then `centre` centre points.
pub fn box_behnken(k: usize, centre: usize) -> Result<Design, String> {
    if !(3..=5).contains(&k) {
        return Err(format!(
            "the Box-Behnken design is defined here for 3 to 5 factors, got {k}; for more use a central composite design"
        ));
    }
    let mut coded = Vec::new();
    for i in 0..k {
        for j in i + 1..k {
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                let mut run = vec![0.0; k];
                run[i] = a;
                run[j] = b;
                coded.push(run);
            }
        }
    }
    coded.extend(std::iter::repeat_n(vec![0.0; k], centre));
    Ok(Design {
        description: format!("Box-Behnken, {k} factors, {centre} centre points"),
        coded,
    })
}

/// The thesis's 17-point design for two factors (ch. 6.3, Design-Expert's candidate
/// points): 4 vertices, 4 edge centres, 4 axial check blends (midway between each
/// vertex and the centroid), 4 interior points (midway between each edge centre and
/// the centroid) and the centre.
pub fn thesis17() -> Design {
    let mut coded: Vec<Vec<f64>> = yates(2);
    coded.extend([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]].map(Vec::from));
    coded.extend(
        yates(2)
            .into_iter()
            .map(|r| r.iter().map(|c| 0.5 * c).collect()),
    );
    coded.extend([[0.0, -0.5], [0.5, 0.0], [0.0, 0.5], [-0.5, 0.0]].map(Vec::from));
    coded.push(vec![0.0, 0.0]);
    Design {
        description: "17-point two-factor design: 4 vertices, 4 edge centres, 4 axial check blends, 4 interior points, 1 centre".into(),
        coded,
    }
}

/// A Latin hypercube of `n` runs in `k` factors: each factor's range is cut into `n`
/// equal strata and every stratum holds exactly one run, at a uniformly random place
/// in it. Reproducible from `seed`.
pub fn latin_hypercube(k: usize, n: usize, seed: u64) -> Result<Design, String> {
    if k == 0 {
        return Err("a Latin hypercube needs at least one factor".into());
    }
    if n < 2 {
        return Err(format!("a Latin hypercube needs at least 2 runs, got {n}"));
    }
    let mut rng = SplitMix64(seed);
    let columns: Vec<Vec<f64>> = (0..k)
        .map(|_| {
            let mut strata: Vec<usize> = (0..n).collect();
            // Fisher-Yates.
            for i in (1..n).rev() {
                let r = (rng.next() % (i as u64 + 1)) as usize;
                strata.swap(i, r);
            }
            strata
                .into_iter()
                .map(|s| 2.0 * (s as f64 + rng.unit()) / n as f64 - 1.0)
                .collect()
        })
        .collect();
    let coded = (0..n)
        .map(|run| columns.iter().map(|c| c[run]).collect())
        .collect();
    Ok(Design {
        description: format!("Latin hypercube, {k} factors, {n} runs, seed {seed}"),
        coded,
    })
}

/// SplitMix64 (Steele, Lea, Flood 2014): small, fast, and the same on every platform.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(d: &Design) -> Vec<Vec<f64>> {
        d.coded.clone()
    }

    fn v(rows: &[&[f64]]) -> Vec<Vec<f64>> {
        rows.iter().map(|r| r.to_vec()).collect()
    }

    #[test]
    fn two_cubed_in_yates_order_is_montgomerys_table() {
        // Montgomery, Design and Analysis of Experiments, Table 6.3 (the thesis's
        // Fig. 6.2): (1), a, b, ab, c, ac, bc, abc.
        let d = full_factorial(3).unwrap();
        assert_eq!(
            rows(&d),
            v(&[
                &[-1., -1., -1.],
                &[1., -1., -1.],
                &[-1., 1., -1.],
                &[1., 1., -1.],
                &[-1., -1., 1.],
                &[1., -1., 1.],
                &[-1., 1., 1.],
                &[1., 1., 1.],
            ])
        );
        assert!(full_factorial(0).is_err());
    }

    #[test]
    fn ccd_for_two_factors_is_the_textbook_13_runs() {
        // Montgomery Table 11.x / Myers & Montgomery: 4 factorial, 4 axial at
        // +-1.414, 5 centre points.
        let d = central_composite(2, Alpha::Rotatable, 5).unwrap();
        let a = 2f64.sqrt();
        assert_eq!(d.runs(), 13);
        let expect = v(&[
            &[-1., -1.],
            &[1., -1.],
            &[-1., 1.],
            &[1., 1.],
            &[-a, 0.],
            &[a, 0.],
            &[0., -a],
            &[0., a],
            &[0., 0.],
            &[0., 0.],
            &[0., 0.],
            &[0., 0.],
            &[0., 0.],
        ]);
        for (r, e) in d.coded.iter().zip(&expect) {
            for (x, y) in r.iter().zip(e) {
                assert!((x - y).abs() < 1e-15, "{r:?} vs {e:?}");
            }
        }
    }

    #[test]
    fn ccd_for_three_factors_rotatable_and_face_centred() {
        let d = central_composite(3, Alpha::Rotatable, 6).unwrap();
        assert_eq!(d.runs(), 8 + 6 + 6);
        let a = 8f64.powf(0.25);
        assert!((a - 1.681_792_830_507_429).abs() < 1e-15);
        assert_eq!(&d.coded[..8], &full_factorial(3).unwrap().coded[..]);
        let axial = v(&[
            &[-a, 0., 0.],
            &[a, 0., 0.],
            &[0., -a, 0.],
            &[0., a, 0.],
            &[0., 0., -a],
            &[0., 0., a],
        ]);
        assert_eq!(&d.coded[8..14], &axial[..]);
        assert!(d.coded[14..].iter().all(|r| r == &[0., 0., 0.]));
        // Rotatability: the fourth moment condition sum x_i^4 = 3 sum x_i^2 x_j^2 of
        // the non-centre points (Box & Hunter 1957).
        let pure: f64 = d.coded.iter().map(|r| r[0].powi(4)).sum();
        let mixed: f64 = d.coded.iter().map(|r| r[0].powi(2) * r[1].powi(2)).sum();
        assert!((pure - 3.0 * mixed).abs() < 1e-12, "{pure} vs 3 x {mixed}");

        let f = central_composite(3, Alpha::FaceCentred, 1).unwrap();
        assert_eq!(f.coded[13], vec![0., 0., 1.]);
        assert_eq!(f.runs(), 15);
        assert!(central_composite(1, Alpha::Rotatable, 1).is_err());
        assert!(central_composite(2, Alpha::Value(-1.0), 1).is_err());
    }

    #[test]
    fn box_behnken_for_three_factors_is_the_textbook_15_runs() {
        // Montgomery Table 11.x: 12 edge midpoints + 3 centre points.
        let d = box_behnken(3, 3).unwrap();
        assert_eq!(
            rows(&d),
            v(&[
                &[-1., -1., 0.],
                &[1., -1., 0.],
                &[-1., 1., 0.],
                &[1., 1., 0.],
                &[-1., 0., -1.],
                &[1., 0., -1.],
                &[-1., 0., 1.],
                &[1., 0., 1.],
                &[0., -1., -1.],
                &[0., 1., -1.],
                &[0., -1., 1.],
                &[0., 1., 1.],
                &[0., 0., 0.],
                &[0., 0., 0.],
                &[0., 0., 0.],
            ])
        );
        assert_eq!(box_behnken(4, 3).unwrap().runs(), 27);
        assert!(box_behnken(2, 1).is_err());
        assert!(box_behnken(6, 1).is_err());
    }

    #[test]
    fn fractional_factorial_2_4_1_with_d_abc() {
        let g = Generator::parse("D=ABC").unwrap();
        let d = fractional_factorial(4, &[g]).unwrap();
        assert_eq!(d.runs(), 8);
        assert!(d.description.contains("D=ABC") && d.description.contains("resolution IV"));
        for r in &d.coded {
            assert_eq!(r[3], r[0] * r[1] * r[2]);
        }
        // Columns balanced and orthogonal.
        for i in 0..4 {
            assert_eq!(d.coded.iter().map(|r| r[i]).sum::<f64>(), 0.0);
            for j in 0..i {
                assert_eq!(d.coded.iter().map(|r| r[i] * r[j]).sum::<f64>(), 0.0);
            }
        }
        // 2^(5-2) with D=AB, E=-AC: resolution III (words ABD, ACE, BCDE).
        let gens = [
            Generator::parse("D=AB").unwrap(),
            Generator::parse("E=-AC").unwrap(),
        ];
        let d = fractional_factorial(5, &gens).unwrap();
        assert!(
            d.description.contains("resolution III"),
            "{}",
            d.description
        );
        assert!(d.coded.iter().all(|r| r[4] == -r[0] * r[2]));
    }

    #[test]
    fn bad_generators_are_explained() {
        let e = Generator::parse("D").unwrap_err();
        assert!(e.contains("D=ABC"), "{e}");
        let e = fractional_factorial(4, &[Generator::parse("C=AB").unwrap()]).unwrap_err();
        assert!(e.contains("generated factors are D..D"), "{e}");
        let e = fractional_factorial(4, &[Generator::parse("D=AD").unwrap()]).unwrap_err();
        assert!(e.contains("not a base factor"), "{e}");
        let e = fractional_factorial(
            5,
            &[
                Generator::parse("E=AB").unwrap(),
                Generator::parse("E=AC").unwrap(),
            ],
        )
        .unwrap_err();
        assert!(
            e.contains("generated factors are D..E") || e.contains("two generators"),
            "{e}"
        );
        assert!(fractional_factorial(4, &[]).is_err());
    }

    #[test]
    fn thesis17_has_the_named_point_groups() {
        let d = thesis17();
        assert_eq!(d.runs(), 17);
        let count = |f: &dyn Fn(f64, f64) -> bool| d.coded.iter().filter(|r| f(r[0], r[1])).count();
        assert_eq!(
            count(&|x, y| x.abs() == 1.0 && y.abs() == 1.0),
            4,
            "vertices"
        );
        assert_eq!(
            count(&|x, y| (x.abs() == 1.0) != (y.abs() == 1.0)),
            4,
            "edges"
        );
        assert_eq!(
            count(&|x, y| x.abs() == 0.5 && y.abs() == 0.5),
            4,
            "check blends"
        );
        assert_eq!(
            count(&|x, y| (x.abs() == 0.5) != (y.abs() == 0.5)),
            4,
            "interior"
        );
        assert_eq!(count(&|x, y| x == 0.0 && y == 0.0), 1, "centre");
        // Distinct points.
        for (i, a) in d.coded.iter().enumerate() {
            assert!(d.coded[..i].iter().all(|b| b != a));
        }
    }

    #[test]
    fn latin_hypercube_has_one_run_per_stratum_and_is_reproducible() {
        let d = latin_hypercube(3, 10, 42).unwrap();
        for j in 0..3 {
            let mut strata: Vec<usize> = d
                .coded
                .iter()
                .map(|r| ((r[j] + 1.0) / 2.0 * 10.0).floor() as usize)
                .collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..10).collect::<Vec<_>>());
        }
        assert_eq!(d, latin_hypercube(3, 10, 42).unwrap());
        assert_ne!(d.coded, latin_hypercube(3, 10, 43).unwrap().coded);
        assert!(latin_hypercube(2, 1, 0).is_err());
    }

    #[test]
    fn natural_units_map_minus_one_to_low_and_plus_one_to_high() {
        let f = [
            Factor::new("m_L", 0.1, 300.0).unwrap(),
            Factor::new("omega", 1.0, 12.0).unwrap(),
        ];
        let n = full_factorial(2).unwrap().natural(&f).unwrap();
        assert_eq!(n, v(&[&[0.1, 1.], &[300., 1.], &[0.1, 12.], &[300., 12.]]));
        assert!(full_factorial(3).unwrap().natural(&f).is_err());
    }
}
