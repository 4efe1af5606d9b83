//! Least-squares response surfaces: linear, two-factor interaction and full quadratic
//! polynomials in coded factors, with the statistics of a designed experiment.
//!
//! The fit is made in coded units (`x = (X - centre) / half_width` of each
//! [`Factor`]), where the columns are well scaled, by the singular value
//! decomposition of the model matrix; a rank-deficient design (terms it cannot
//! separate) is an error, not a silently arbitrary answer. The coefficients in
//! natural units are the same polynomial expanded in `X` (exact algebra, checked by
//! evaluation in the tests).
//!
//! Statistics (Montgomery, *Design and Analysis of Experiments*, ch. 10-11):
//! `SS_T = sum (y - mean)^2`, `SS_E = sum e^2`, `R² = 1 - SS_E / SS_T`,
//! adjusted `R² = 1 - (SS_E / (n - p)) / (SS_T / (n - 1))`, `PRESS = sum (e_i / (1 -
//! h_ii))^2` with `h_ii` the leverages, predicted `R² = 1 - PRESS / SS_T`. The ANOVA
//! table has the model, the residual and, when some points are replicated, the
//! residual split into lack of fit (`m - p` degrees of freedom for `m` distinct
//! points) and pure error (`n - m`), with F statistics and their p-values.

use nalgebra::{DMatrix, DVector};

use super::Factor;

/// Which polynomial.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceModel {
    /// `b0 + sum b_i x_i`.
    Linear,
    /// Linear plus every `b_ij x_i x_j`, `i < j`.
    Interaction,
    /// Interaction plus every `b_ii x_i^2`.
    Quadratic,
}

impl SurfaceModel {
    pub fn name(self) -> &'static str {
        match self {
            SurfaceModel::Linear => "linear",
            SurfaceModel::Interaction => "interaction",
            SurfaceModel::Quadratic => "quadratic",
        }
    }

    /// The terms as monomials: sorted factor indices (`[]` the intercept, `[i, i]`
    /// the square of factor `i`).
    pub fn terms(self, k: usize) -> Vec<Vec<usize>> {
        let mut t: Vec<Vec<usize>> = vec![vec![]];
        t.extend((0..k).map(|i| vec![i]));
        if self != SurfaceModel::Linear {
            for i in 0..k {
                for j in i + 1..k {
                    t.push(vec![i, j]);
                }
            }
        }
        if self == SurfaceModel::Quadratic {
            t.extend((0..k).map(|i| vec![i, i]));
        }
        t
    }
}

/// The name of a term from the factor names: `1`, `m_L`, `m_L*omega`, `m_L^2`.
pub fn term_name(term: &[usize], names: &[&str]) -> String {
    match term {
        [] => "1".into(),
        [i] => names[*i].into(),
        [i, j] if i == j => format!("{}^2", names[*i]),
        _ => term.iter().map(|&i| names[i]).collect::<Vec<_>>().join("*"),
    }
}

fn monomial(term: &[usize], x: &[f64]) -> f64 {
    term.iter().map(|&i| x[i]).product()
}

/// One line of the ANOVA table.
#[derive(Clone, Debug, PartialEq)]
pub struct AnovaRow {
    pub source: &'static str,
    pub df: usize,
    pub sum_of_squares: f64,
    pub mean_square: Option<f64>,
    pub f: Option<f64>,
    pub p_value: Option<f64>,
}

/// A fitted surface and its statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    pub model: SurfaceModel,
    pub factors: Vec<Factor>,
    pub terms: Vec<Vec<usize>>,
    /// Coefficients of the terms in coded units.
    pub coded: Vec<f64>,
    /// Coefficients of the same terms in natural units.
    pub natural: Vec<f64>,
    pub points: usize,
    pub distinct_points: usize,
    pub r_squared: Option<f64>,
    pub adjusted_r_squared: Option<f64>,
    pub press: Option<f64>,
    pub predicted_r_squared: Option<f64>,
    /// Model, residual, [lack of fit, pure error,] total.
    pub anova: Vec<AnovaRow>,
}

impl Fit {
    /// The surface at a point in coded units.
    pub fn predict_coded(&self, x: &[f64]) -> f64 {
        self.terms
            .iter()
            .zip(&self.coded)
            .map(|(t, b)| b * monomial(t, x))
            .sum()
    }

    /// The surface at a point in natural units (through the coding, which is better
    /// conditioned than the natural polynomial).
    pub fn predict(&self, x: &[f64]) -> f64 {
        let c: Vec<f64> = x
            .iter()
            .zip(&self.factors)
            .map(|(v, f)| f.coded(*v))
            .collect();
        self.predict_coded(&c)
    }

    /// The surface from the natural-unit coefficients (for checking them).
    pub fn predict_natural_polynomial(&self, x: &[f64]) -> f64 {
        self.terms
            .iter()
            .zip(&self.natural)
            .map(|(t, b)| b * monomial(t, x))
            .sum()
    }
}

/// Fits `model` to the responses `y` at `points` (natural units, one `Vec` per point,
/// coded with `factors`).
pub fn fit(
    factors: &[Factor],
    points: &[Vec<f64>],
    y: &[f64],
    model: SurfaceModel,
) -> Result<Fit, String> {
    let k = factors.len();
    if k == 0 {
        return Err("a response surface needs at least one factor".into());
    }
    if points.len() != y.len() {
        return Err(format!("{} points but {} responses", points.len(), y.len()));
    }
    for (r, (p, v)) in points.iter().zip(y).enumerate() {
        if p.len() != k {
            return Err(format!(
                "point {}: {} values for {k} factors",
                r + 1,
                p.len()
            ));
        }
        if let Some((f, x)) = factors.iter().zip(p).find(|(_, x)| !x.is_finite()) {
            return Err(format!(
                "point {}: {} = {x} is not a finite number",
                r + 1,
                f.name
            ));
        }
        if !v.is_finite() {
            return Err(format!(
                "point {}: the response {v} is not a finite number",
                r + 1
            ));
        }
    }
    let terms = model.terms(k);
    let (n, p) = (points.len(), terms.len());
    if n < p {
        return Err(format!(
            "{n} points are fewer than the {p} coefficients of the {} model in {k} factor{}; \
             add points (a central composite or Box-Behnken design) or choose a smaller model",
            model.name(),
            if k == 1 { "" } else { "s" }
        ));
    }
    let coded: Vec<Vec<f64>> = points
        .iter()
        .map(|p| p.iter().zip(factors).map(|(v, f)| f.coded(*v)).collect())
        .collect();
    let x = DMatrix::from_fn(n, p, |r, c| monomial(&terms[c], &coded[r]));
    let yv = DVector::from_column_slice(y);
    let svd = x.clone().svd(true, true);
    let s_max = svd.singular_values.max();
    let tol = s_max * (n.max(p) as f64) * f64::EPSILON * 16.0;
    let rank = svd.singular_values.iter().filter(|s| **s > tol).count();
    if rank < p || s_max == 0.0 {
        let names: Vec<&str> = factors.iter().map(|f| f.name.as_str()).collect();
        return Err(format!(
            "the points cannot separate the {p} terms of the {} model (rank {rank}): \
             e.g. a quadratic needs three levels of every factor ({}); use a design made for the model",
            model.name(),
            names.join(", ")
        ));
    }
    let beta = svd
        .solve(&yv, tol)
        .map_err(|e| format!("least squares: {e}"))?;
    let u = svd.u.as_ref().expect("SVD computed with U");
    let fitted = &x * &beta;
    let residuals = &yv - &fitted;
    let mean = y.iter().sum::<f64>() / n as f64;
    let ss_total: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let ss_error: f64 = residuals.iter().map(|e| e * e).sum();
    let ss_model = (ss_total - ss_error).max(0.0);
    // Leverages: the diagonal of U U^T over the p columns of the thin U.
    let leverage: Vec<f64> = (0..n)
        .map(|r| (0..p).map(|c| u[(r, c)].powi(2)).sum())
        .collect();
    let press = if leverage.iter().any(|h| 1.0 - h < 1e-10) {
        None
    } else {
        Some(
            residuals
                .iter()
                .zip(&leverage)
                .map(|(e, h)| (e / (1.0 - h)).powi(2))
                .sum::<f64>(),
        )
    };
    let has_spread = ss_total > 0.0;
    let r_squared = has_spread.then(|| 1.0 - ss_error / ss_total);
    let adjusted_r_squared = (has_spread && n > p)
        .then(|| 1.0 - (ss_error / (n - p) as f64) / (ss_total / (n - 1) as f64));
    let predicted_r_squared = press.filter(|_| has_spread).map(|pr| 1.0 - pr / ss_total);

    // Replicates: groups of identical coded points.
    let mut groups: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    for (c, v) in coded.iter().zip(y) {
        match groups.iter_mut().find(|(g, _)| g == c) {
            Some((_, vs)) => vs.push(*v),
            None => groups.push((c.clone(), vec![*v])),
        }
    }
    let m = groups.len();
    let ss_pure: f64 = groups
        .iter()
        .map(|(_, vs)| {
            let gm = vs.iter().sum::<f64>() / vs.len() as f64;
            vs.iter().map(|v| (v - gm).powi(2)).sum::<f64>()
        })
        .sum();

    let df_model = p - 1;
    let df_error = n - p;
    let ms_error = (df_error > 0).then(|| ss_error / df_error as f64);
    let ratio = |ms: Option<f64>, den: Option<f64>| match (ms, den) {
        (Some(a), Some(b)) if b > 0.0 => Some(a / b),
        _ => None,
    };
    let ms_model = (df_model > 0).then(|| ss_model / df_model as f64);
    let f_model = ratio(ms_model, ms_error);
    let mut anova = vec![
        AnovaRow {
            source: "model",
            df: df_model,
            sum_of_squares: ss_model,
            mean_square: ms_model,
            f: f_model,
            p_value: f_model.map(|f| f_survival(f, df_model as f64, df_error as f64)),
        },
        AnovaRow {
            source: "residual",
            df: df_error,
            sum_of_squares: ss_error,
            mean_square: ms_error,
            f: None,
            p_value: None,
        },
    ];
    if n > m && m > p {
        let (df_lof, df_pe) = (m - p, n - m);
        let ss_lof = (ss_error - ss_pure).max(0.0);
        let ms_lof = Some(ss_lof / df_lof as f64);
        let ms_pe = Some(ss_pure / df_pe as f64);
        let f_lof = ratio(ms_lof, ms_pe);
        anova.push(AnovaRow {
            source: "lack of fit",
            df: df_lof,
            sum_of_squares: ss_lof,
            mean_square: ms_lof,
            f: f_lof,
            p_value: f_lof.map(|f| f_survival(f, df_lof as f64, df_pe as f64)),
        });
        anova.push(AnovaRow {
            source: "pure error",
            df: df_pe,
            sum_of_squares: ss_pure,
            mean_square: ms_pe,
            f: None,
            p_value: None,
        });
    }
    anova.push(AnovaRow {
        source: "total",
        df: n - 1,
        sum_of_squares: ss_total,
        mean_square: None,
        f: None,
        p_value: None,
    });

    let coded_coefficients: Vec<f64> = beta.iter().copied().collect();
    let natural = to_natural(&terms, &coded_coefficients, factors);
    Ok(Fit {
        model,
        factors: factors.to_vec(),
        terms,
        coded: coded_coefficients,
        natural,
        points: n,
        distinct_points: m,
        r_squared,
        adjusted_r_squared,
        press,
        predicted_r_squared,
        anova,
    })
}

/// Expands `sum b_t prod_{i in t} x_i` with `x_i = a_i X_i + c_i` (`a_i = 1 /
/// half_width`, `c_i = -centre / half_width`) into coefficients of the same
/// monomials in `X`. Every monomial of a product of at most two coded factors is a
/// sub-monomial of it, and the term sets here are closed under taking those.
fn to_natural(terms: &[Vec<usize>], coded: &[f64], factors: &[Factor]) -> Vec<f64> {
    let scale: Vec<f64> = factors.iter().map(|f| 1.0 / f.half_width()).collect();
    let shift: Vec<f64> = factors
        .iter()
        .map(|f| -f.centre() / f.half_width())
        .collect();
    let mut out = vec![0.0; terms.len()];
    for (t, b) in terms.iter().zip(coded) {
        // Each factor of the monomial contributes either a_i X_i or c_i.
        for choice in 0u32..1 << t.len() {
            let mut mono = Vec::new();
            let mut coefficient = *b;
            for (bit, &i) in t.iter().enumerate() {
                if choice >> bit & 1 == 1 {
                    mono.push(i);
                    coefficient *= scale[i];
                } else {
                    coefficient *= shift[i];
                }
            }
            let slot = terms
                .iter()
                .position(|u| *u == mono)
                .expect("term sets are closed under sub-monomials");
            out[slot] += coefficient;
        }
    }
    out
}

/// `P(F > f)` for the F distribution with `(d1, d2)` degrees of freedom:
/// `I_{d2 / (d2 + d1 f)}(d2 / 2, d1 / 2)`.
pub fn f_survival(f: f64, d1: f64, d2: f64) -> f64 {
    if f.is_nan() || f <= 0.0 {
        return 1.0;
    }
    if f.is_infinite() {
        return 0.0;
    }
    regularized_incomplete_beta(d2 / (d2 + d1 * f), d2 / 2.0, d1 / 2.0)
}

/// `I_x(a, b)` by the continued fraction of Numerical Recipes (ch. 6.4), with the
/// symmetry `I_x(a, b) = 1 - I_{1-x}(b, a)` where it converges faster.
pub fn regularized_incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_continued_fraction(x, a, b) / a
    } else {
        1.0 - ln_front.exp() * beta_continued_fraction(1.0 - x, b, a) / b
    }
}

fn beta_continued_fraction(x: f64, a: f64, b: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, n = 9; relative error ~1e-15).
pub fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::doe::design;

    fn factors() -> Vec<Factor> {
        vec![
            Factor::new("m_L", 0.1, 300.0).unwrap(),
            Factor::new("omega", 1.0, 12.0).unwrap(),
        ]
    }

    /// A quadratic in natural units with every term.
    fn truth(x: &[f64]) -> f64 {
        let (m, w) = (x[0], x[1]);
        0.3 - 2e-3 * m + 0.04 * w + 1e-4 * m * w + 5e-6 * m * m - 3e-3 * w * w
    }

    #[test]
    fn a_quadratic_is_recovered_exactly_from_noise_free_data() {
        let f = factors();
        let pts = design::central_composite(2, design::Alpha::Rotatable, 5)
            .unwrap()
            .natural(&f)
            .unwrap();
        let y: Vec<f64> = pts.iter().map(|p| truth(p)).collect();
        let fit = fit(&f, &pts, &y, SurfaceModel::Quadratic).unwrap();
        // Terms: 1, m, w, m*w, m^2, w^2.
        let expect = [0.3, -2e-3, 0.04, 1e-4, 5e-6, -3e-3];
        for (b, e) in fit.natural.iter().zip(expect) {
            assert!(
                (b - e).abs() < 1e-12 * (1.0 + e.abs()) + 1e-13,
                "{:?}",
                fit.natural
            );
        }
        assert!((fit.r_squared.unwrap() - 1.0).abs() < 1e-12);
        assert!(fit.anova[1].sum_of_squares < 1e-20);
        for p in [[17.0, 3.3], [250.0, 11.0]] {
            assert!((fit.predict(&p) - truth(&p)).abs() < 1e-12);
            assert!((fit.predict_natural_polynomial(&p) - truth(&p)).abs() < 1e-10);
        }
        // Coded coefficients: the same polynomial in coded units; b0 = value at the
        // centre.
        assert!((fit.coded[0] - truth(&[150.05, 6.5])).abs() < 1e-12);
    }

    /// Deterministic "noise": a fixed pattern of sizes.
    fn noise(i: usize) -> f64 {
        [
            0.013, -0.021, 0.007, 0.018, -0.011, -0.004, 0.016, -0.019, 0.002,
        ][i % 9]
    }

    #[test]
    fn statistics_on_noisy_data_match_a_hand_computation() {
        // y = 1 + 2 x on x = -1, -0.5, 0, 0.5, 1, 0, 0 (replicates at 0) plus noise.
        let f = vec![Factor::new("x", -1.0, 1.0).unwrap()];
        let xs = [-1.0, -0.5, 0.0, 0.5, 1.0, 0.0, 0.0];
        let pts: Vec<Vec<f64>> = xs.iter().map(|x| vec![*x]).collect();
        let y: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(i, x)| 1.0 + 2.0 * x + noise(i))
            .collect();
        let fit = fit(&f, &pts, &y, SurfaceModel::Linear).unwrap();
        // Closed-form simple regression.
        let n = xs.len() as f64;
        let mx = xs.iter().sum::<f64>() / n;
        let my = y.iter().sum::<f64>() / n;
        let sxy: f64 = xs.iter().zip(&y).map(|(x, v)| (x - mx) * (v - my)).sum();
        let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
        let slope = sxy / sxx;
        let intercept = my - slope * mx;
        assert!((fit.natural[1] - slope).abs() < 1e-12);
        assert!((fit.natural[0] - intercept).abs() < 1e-12);
        let sse: f64 = xs
            .iter()
            .zip(&y)
            .map(|(x, v)| (v - intercept - slope * x).powi(2))
            .sum();
        let sst: f64 = y.iter().map(|v| (v - my).powi(2)).sum();
        let r2 = 1.0 - sse / sst;
        assert!((fit.r_squared.unwrap() - r2).abs() < 1e-12);
        let adj = 1.0 - (sse / (n - 2.0)) / (sst / (n - 1.0));
        assert!((fit.adjusted_r_squared.unwrap() - adj).abs() < 1e-12);
        // PRESS with leverages h = 1/n + (x - mean)^2 / Sxx.
        let press: f64 = xs
            .iter()
            .zip(&y)
            .map(|(x, v)| {
                let h = 1.0 / n + (x - mx).powi(2) / sxx;
                ((v - intercept - slope * x) / (1.0 - h)).powi(2)
            })
            .sum();
        assert!((fit.press.unwrap() - press).abs() < 1e-12);
        assert!((fit.predicted_r_squared.unwrap() - (1.0 - press / sst)).abs() < 1e-12);
        // Lack of fit: 5 distinct points, 2 coefficients: 3 df; pure error from the
        // three replicates at 0: 2 df.
        let at0: Vec<f64> = [2, 5, 6].iter().map(|&i| y[i]).collect();
        let m0 = at0.iter().sum::<f64>() / 3.0;
        let ss_pe: f64 = at0.iter().map(|v| (v - m0).powi(2)).sum();
        let lof = fit
            .anova
            .iter()
            .find(|r| r.source == "lack of fit")
            .unwrap();
        let pe = fit.anova.iter().find(|r| r.source == "pure error").unwrap();
        assert_eq!((lof.df, pe.df), (3, 2));
        assert!((pe.sum_of_squares - ss_pe).abs() < 1e-14);
        assert!((lof.sum_of_squares - (sse - ss_pe)).abs() < 1e-14);
        let f_lof = ((sse - ss_pe) / 3.0) / (ss_pe / 2.0);
        assert!((lof.f.unwrap() - f_lof).abs() < 1e-9 * f_lof);
        let model = &fit.anova[0];
        assert_eq!(model.df, 1);
        assert!((model.f.unwrap() - (sst - sse) / (sse / 5.0)).abs() < 1e-6);
    }

    #[test]
    fn too_few_points_and_degenerate_designs_are_refused() {
        let f = factors();
        let pts = design::full_factorial(2).unwrap().natural(&f).unwrap();
        let y = vec![1.0; 4];
        let e = fit(&f, &pts, &y, SurfaceModel::Quadratic).unwrap_err();
        assert!(
            e.contains("4 points are fewer than the 6 coefficients"),
            "{e}"
        );
        // Enough points, but only two levels: the squares cannot be separated.
        let mut pts2 = pts.clone();
        pts2.extend(pts.clone());
        let e = fit(&f, &pts2, &[1.0; 8], SurfaceModel::Quadratic).unwrap_err();
        assert!(e.contains("cannot separate"), "{e}");
        let e = fit(&f, &pts, &[1.0, 2.0, f64::NAN, 3.0], SurfaceModel::Linear).unwrap_err();
        assert!(e.contains("point 3") && e.contains("not a finite"), "{e}");
    }

    #[test]
    fn f_distribution_tail_matches_closed_forms() {
        // d1 = 2: P(F > f) = (1 + 2 f / d2)^(-d2 / 2).
        for (f, d2) in [(0.5f64, 3.0f64), (3.7, 10.0), (12.0, 7.0)] {
            let e: f64 = (1.0 + 2.0 * f / d2).powf(-d2 / 2.0);
            assert!((f_survival(f, 2.0, d2) - e).abs() < 1e-13, "{f} {d2}");
        }
        // d2 = 2: P(F <= f) = (d1 f / (d1 f + 2))^(d1 / 2).
        for (f, d1) in [(0.8f64, 3.0f64), (5.0, 6.0)] {
            let e = 1.0 - (d1 * f / (d1 * f + 2.0)).powf(d1 / 2.0);
            assert!((f_survival(f, d1, 2.0) - e).abs() < 1e-13, "{f} {d1}");
        }
        // t(10) two-sided 5% point 2.228139: F(1, 10) = t^2 has p = 0.05.
        let t: f64 = 2.228_138_851_986_274;
        assert!((f_survival(t * t, 1.0, 10.0) - 0.05).abs() < 1e-9);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
    }

    #[test]
    fn natural_coefficients_of_an_interaction_model_reproduce_the_surface() {
        let f = vec![
            Factor::new("a", 2.0, 5.0).unwrap(),
            Factor::new("b", -3.0, 7.0).unwrap(),
            Factor::new("c", 100.0, 101.0).unwrap(),
        ];
        let pts = design::full_factorial(3).unwrap().natural(&f).unwrap();
        let y: Vec<f64> = (0..8).map(|i| (i * i) as f64 * 0.1 - 1.0).collect();
        let fit = fit(&f, &pts, &y, SurfaceModel::Interaction).unwrap();
        for p in [[3.0, 0.0, 100.5], [5.0, 7.0, 101.0], [2.2, -1.0, 100.1]] {
            let a = fit.predict(&p);
            let b = fit.predict_natural_polynomial(&p);
            assert!((a - b).abs() < 1e-8 * (1.0 + a.abs()), "{a} vs {b}");
        }
        assert_eq!(term_name(&fit.terms[4], &["a", "b", "c"]), "a*b");
    }
}
