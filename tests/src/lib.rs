//! End-to-end tests live in `tests/`; this crate holds only what they share. The command-line
//! tests (`tests/cli`, compiled as `synth`'s) include this file as a module.

/// The largest of `values` (−∞ if there are none), NaN if any is NaN. `f64::max` returns the
/// other argument when one is NaN, so a `fold(0.0, f64::max)` over a result that went NaN would
/// pass a `< tol` check.
pub fn nan_max(values: impl IntoIterator<Item = f64>) -> f64 {
    values.into_iter().fold(f64::NEG_INFINITY, |m, v| if v.is_nan() || m.is_nan() { f64::NAN } else { m.max(v) })
}

/// The smallest of `values` (+∞ if there are none), NaN if any is NaN.
pub fn nan_min(values: impl IntoIterator<Item = f64>) -> f64 {
    -nan_max(values.into_iter().map(|v| -v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_max_and_min_propagate_nan() {
        assert_eq!(nan_max([1.0, 3.0, -2.0]), 3.0);
        assert_eq!(nan_min([1.0, 3.0, -2.0]), -2.0);
        assert!(nan_max([1.0, f64::NAN, 3.0]).is_nan() && nan_min([f64::NAN, 1.0]).is_nan());
        assert_eq!((nan_max([]), nan_min([])), (f64::NEG_INFINITY, f64::INFINITY));
        // the pattern they replace drops the NaN
        assert_eq!([1.0, f64::NAN].into_iter().fold(0.0, f64::max), 1.0);
    }
}
