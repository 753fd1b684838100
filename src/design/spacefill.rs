//! Space-filling criteria of a point set in the unit cube [0, 1]^d.

/// Squared centred L2 discrepancy (Hickernell 1998), the value scipy's
/// `qmc.discrepancy(x, method="CD")` returns. Smaller is more uniform.
pub fn centered_l2_discrepancy(points: &[Vec<f64>]) -> f64 {
    let n = points.len();
    if n == 0 {
        return 0.0;
    }
    let d = points[0].len();
    let mut sum_g = 0.0;
    for x in points {
        sum_g += x
            .iter()
            .map(|&u| {
                let z = (u - 0.5).abs();
                1.0 + 0.5 * z - 0.5 * z * z
            })
            .product::<f64>();
    }
    let mut sum_h = 0.0;
    for a in points {
        for b in points {
            sum_h += a
                .iter()
                .zip(b)
                .map(|(&u, &v)| {
                    1.0 + 0.5 * (u - 0.5).abs() + 0.5 * (v - 0.5).abs() - 0.5 * (u - v).abs()
                })
                .product::<f64>();
        }
    }
    let nf = n as f64;
    (13.0f64 / 12.0).powi(d as i32) - 2.0 / nf * sum_g + sum_h / (nf * nf)
}

/// Smallest Euclidean distance between two points (`None` for fewer than two).
pub fn min_distance(points: &[Vec<f64>]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            let d2: f64 = a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum();
            best = Some(best.map_or(d2, |m: f64| m.min(d2)));
        }
    }
    best.map(f64::sqrt)
}

/// Coded (−1 … +1) points mapped to the unit cube.
pub fn coded_to_unit(coded: &[Vec<f64>]) -> Vec<Vec<f64>> {
    coded
        .iter()
        .map(|r| r.iter().map(|c| 0.5 * (c + 1.0)).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrepancy_of_one_centre_point() {
        // One point at the centre: g = h = 1, so CD² = (13/12)^d − 2 + 1.
        let cd = centered_l2_discrepancy(&[vec![0.5, 0.5]]);
        assert!((cd - ((13.0f64 / 12.0).powi(2) - 1.0)).abs() < 1e-15);
    }

    #[test]
    fn min_distance_of_a_square() {
        let p = vec![
            vec![0.0, 0.0],
            vec![1.0, 0.0],
            vec![0.0, 1.0],
            vec![1.0, 1.0],
        ];
        assert_eq!(min_distance(&p), Some(1.0));
        assert_eq!(min_distance(&p[..1]), None);
    }
}
