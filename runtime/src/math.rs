//! Functions of the `.bg` language that are not plain arithmetic, generic over
//! [`Scalar`] so that generated code, the interpreter and the Jacobian share them.

use crate::Scalar;

/// Linear interpolation in a table with strictly increasing `xs`, held at the first
/// and last value outside the table. The derivative is the slope of the segment (zero
/// outside). A NaN argument gives NaN (the run then fails on a non-finite value, with
/// its time and state, instead of panicking on a segment index).
pub fn interpolate<T: Scalar>(xs: &[f64], ys: &[f64], x: T) -> T {
    debug_assert_eq!(xs.len(), ys.len());
    debug_assert!(!xs.is_empty());
    let v = x.value();
    let last = xs.len() - 1;
    if v <= xs[0] {
        return T::from(ys[0]);
    }
    if v >= xs[last] {
        return T::from(ys[last]);
    }
    if v.is_nan() {
        return x;
    }
    // Index of the segment [xs[i], xs[i + 1]] that holds v: in a short table (a drive
    // cycle's breakpoints, looked up at every evaluation) by counting, which has no
    // branch to mispredict; in a long one by bisection.
    let i = if xs.len() <= 32 {
        xs.iter().fold(0, |below, &xi| below + usize::from(xi <= v)) - 1
    } else {
        xs.partition_point(|&xi| xi <= v) - 1
    };
    let slope = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
    (x - xs[i]) * slope + ys[i]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Dual;

    #[test]
    fn interpolates_and_holds() {
        let xs = [0.0, 0.3, 3.0];
        let ys = [0.0, 11000.0, 11000.0];
        assert_eq!(interpolate(&xs, &ys, -1.0), 0.0);
        assert!((interpolate(&xs, &ys, 0.15) - 5500.0).abs() < 1e-9);
        assert_eq!(interpolate(&xs, &ys, 10.0), 11000.0);
        let d = interpolate(&xs, &ys, Dual::variable(0.1));
        assert!((d.d - 11000.0 / 0.3).abs() < 1e-6);
    }

    #[test]
    fn a_nan_argument_gives_nan_in_short_and_long_tables() {
        for n in [3, 100] {
            let xs: Vec<f64> = (0..n).map(|i| i as f64).collect();
            let ys: Vec<f64> = xs.iter().map(|x| 2.0 * x).collect();
            assert!(interpolate(&xs, &ys, f64::NAN).is_nan(), "{n} points");
            assert!(interpolate(&xs, &ys, Dual::variable(f64::NAN)).v.is_nan());
        }
    }
}
