//! Small statistics every layer uses.

/// Mean and sample standard deviation (n − 1); the deviation is NaN below
/// two values, both are NaN for none.
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (m, f64::NAN);
    }
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (m, s)
}

/// Quantile of sorted data by linear interpolation between order statistics
/// (Hyndman–Fan type 7, numpy's default); NaN for no data.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Four significant figures, for tables.
pub fn sig4(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return v.to_string();
    }
    let mag = v.abs().log10().floor() as i32;
    if (-3..6).contains(&mag) {
        let decimals = (3 - mag).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn sig4_keeps_four_significant_figures() {
        use super::sig4;
        assert_eq!(sig4(0.58), "0.5800");
        assert_eq!(sig4(0.6522), "0.6522");
        assert_eq!(sig4(37.1955), "37.20");
        assert_eq!(sig4(90778.2), "90778");
        assert_eq!(sig4(0.0), "0");
        assert_eq!(sig4(107510.0), "107510");
        assert_eq!(sig4(2.57e7), "2.570e7");
    }

    use super::*;

    #[test]
    fn by_hand() {
        let (m, s) = mean_sd(&[30.0, 32.0, 34.0]);
        assert!((m - 32.0).abs() < 1e-12 && (s - 2.0).abs() < 1e-12);
        assert!(mean_sd(&[1.0]).1.is_nan() && mean_sd(&[]).0.is_nan());
        // numpy.quantile([1, 2, 3, 4], 0.25) = 1.75
        assert!((quantile_sorted(&[1.0, 2.0, 3.0, 4.0], 0.25) - 1.75).abs() < 1e-12);
        assert_eq!(quantile_sorted(&[5.0], 0.9), 5.0);
        assert!(quantile_sorted(&[], 0.5).is_nan());
    }
}
