//! Full factorial: every combination of every factor's levels.

use crate::factor::Factor;

/// All combinations of the factors' coded levels, the last factor varying
/// fastest (the order of nested loops, and of Python's `itertools.product`).
/// Mixed level counts are allowed; a log10 factor's coded levels are evenly
/// spaced on its log scale, so its natural levels are log-spaced.
pub fn full_factorial_coded(factors: &[Factor]) -> Vec<Vec<f64>> {
    let levels: Vec<Vec<f64>> = factors.iter().map(Factor::coded_levels).collect();
    let mut out: Vec<Vec<f64>> = vec![Vec::with_capacity(factors.len())];
    for lv in &levels {
        let mut next = Vec::with_capacity(out.len() * lv.len());
        for prefix in &out {
            for &v in lv {
                let mut row = prefix.clone();
                row.push(v);
                next.push(row);
            }
        }
        out = next;
    }
    out
}

/// Number of runs of the full factorial, or `None` if it overflows.
pub fn full_factorial_size(factors: &[Factor]) -> Option<usize> {
    factors
        .iter()
        .try_fold(1usize, |acc, f| acc.checked_mul(f.levels.max(1)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::factor::Scale;

    #[test]
    fn mixed_levels_in_nested_loop_order() {
        let mut a = Factor::new("a", 0.0, 1.0);
        a.levels = 2;
        let b = Factor::new("b", 0.0, 1.0);
        let d = full_factorial_coded(&[a.clone(), b.clone()]);
        assert_eq!(d.len(), 6);
        assert_eq!(d[0], vec![-1.0, -1.0]);
        assert_eq!(d[1], vec![-1.0, 0.0]);
        assert_eq!(d[5], vec![1.0, 1.0]);
        assert_eq!(full_factorial_size(&[a, b]), Some(6));
    }

    #[test]
    fn log_factor_levels_are_log_spaced_in_natural_units() {
        // Young's modulus 0.026, 0.26, 2.6 GPa (STUDY.md §1).
        let mut y = Factor::new("young", 2.6e7, 2.6e9);
        y.scale = Scale::Log10;
        let d = full_factorial_coded(std::slice::from_ref(&y));
        let nat: Vec<f64> = d.iter().map(|r| y.from_coded(r[0])).collect();
        for (got, want) in nat.iter().zip([2.6e7, 2.6e8, 2.6e9]) {
            assert!((got / want - 1.0).abs() < 1e-12, "{nat:?}");
        }
    }
}
