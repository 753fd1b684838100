//! Small dense linear algebra for the exchange algorithms: the matrices are
//! p × p with p ≈ 20–30 and are factorised thousands of times, so a plain
//! Cholesky on a flat row-major slice beats a general library call here.

/// Dot product with four accumulators, so the compiler can vectorise it
/// (a single running sum must keep its order and cannot be).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        let i = 4 * c;
        s[0] += a[i] * b[i];
        s[1] += a[i + 1] * b[i + 1];
        s[2] += a[i + 2] * b[i + 2];
        s[3] += a[i + 3] * b[i + 3];
    }
    let mut tail = 0.0;
    for i in 4 * chunks..n {
        tail += a[i] * b[i];
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// X'X of the rows (each of length p), row-major p × p.
pub fn gram(rows: impl IntoIterator<Item = impl AsRef<[f64]>>, p: usize) -> Vec<f64> {
    let mut m = vec![0.0; p * p];
    for r in rows {
        let r = r.as_ref();
        for a in 0..p {
            let ra = r[a];
            if ra == 0.0 {
                continue;
            }
            for b in a..p {
                m[a * p + b] += ra * r[b];
            }
        }
    }
    for a in 0..p {
        for b in 0..a {
            m[a * p + b] = m[b * p + a];
        }
    }
    m
}

/// Lower Cholesky factor of a symmetric positive definite p × p matrix, or
/// `None` when a pivot is not positive (relative to the diagonal's scale).
pub fn cholesky(m: &[f64], p: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; p * p];
    let scale = (0..p).map(|i| m[i * p + i].abs()).fold(0.0, f64::max);
    let floor = scale * 1e-13;
    for j in 0..p {
        let mut d = m[j * p + j];
        for k in 0..j {
            d -= l[j * p + k] * l[j * p + k];
        }
        if !(d > floor) {
            return None;
        }
        let djj = d.sqrt();
        l[j * p + j] = djj;
        for i in j + 1..p {
            let mut s = m[i * p + j];
            for k in 0..j {
                s -= l[i * p + k] * l[j * p + k];
            }
            l[i * p + j] = s / djj;
        }
    }
    Some(l)
}

/// Natural log of det(M) from its Cholesky factor.
pub fn log_det_from_cholesky(l: &[f64], p: usize) -> f64 {
    (0..p).map(|i| 2.0 * l[i * p + i].ln()).sum()
}

/// M⁻¹ from the Cholesky factor L of M (row-major, full symmetric).
pub fn inverse_from_cholesky(l: &[f64], p: usize) -> Vec<f64> {
    // L⁻¹ column by column (forward substitution), then M⁻¹ = L⁻ᵀ L⁻¹.
    let mut linv = vec![0.0; p * p];
    for c in 0..p {
        linv[c * p + c] = 1.0 / l[c * p + c];
        for i in c + 1..p {
            let mut s = 0.0;
            for k in c..i {
                s -= l[i * p + k] * linv[k * p + c];
            }
            linv[i * p + c] = s / l[i * p + i];
        }
    }
    let mut inv = vec![0.0; p * p];
    for a in 0..p {
        for b in a..p {
            let mut s = 0.0;
            for k in b..p {
                s += linv[k * p + a] * linv[k * p + b];
            }
            inv[a * p + b] = s;
            inv[b * p + a] = s;
        }
    }
    inv
}

/// y = M x for a row-major p × p matrix.
#[inline]
pub fn mat_vec(m: &[f64], x: &[f64], y: &mut [f64]) {
    let p = x.len();
    for (a, ya) in y.iter_mut().enumerate() {
        *ya = dot(&m[a * p..(a + 1) * p], x);
    }
}

/// Which columns of a model matrix (rows of length p) are linear
/// combinations of the columns before them: Gram–Schmidt on the columns
/// with one re-orthogonalisation, a column counting as dependent when less
/// than `1e-9` of its norm survives. Returns the indices of those columns.
pub fn dependent_columns(rows: &[Vec<f64>], p: usize) -> Vec<usize> {
    let n = rows.len();
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut dependent = Vec::new();
    for c in 0..p {
        let mut v: Vec<f64> = rows.iter().map(|r| r[c]).collect();
        let norm0 = dot(&v, &v).sqrt();
        for _ in 0..2 {
            for q in &basis {
                let s = dot(q, &v);
                for i in 0..n {
                    v[i] -= s * q[i];
                }
            }
        }
        let norm = dot(&v, &v).sqrt();
        if norm0 == 0.0 || norm <= 1e-9 * norm0 {
            dependent.push(c);
        } else {
            v.iter_mut().for_each(|x| *x /= norm);
            basis.push(v);
        }
    }
    dependent
}

/// An orthonormal basis grown one vector at a time, to build a start whose
/// information matrix is non-singular.
pub struct GrowingBasis {
    vectors: Vec<Vec<f64>>,
}

impl GrowingBasis {
    pub fn new() -> Self {
        GrowingBasis {
            vectors: Vec::new(),
        }
    }
    pub fn rank(&self) -> usize {
        self.vectors.len()
    }
    /// Add `x` if it is independent of the basis (relative tolerance 1e-8);
    /// returns whether it was added.
    pub fn try_add(&mut self, x: &[f64]) -> bool {
        let norm0 = dot(x, x).sqrt();
        if norm0 == 0.0 {
            return false;
        }
        let mut v = x.to_vec();
        for _ in 0..2 {
            for q in &self.vectors {
                let s = dot(q, &v);
                v.iter_mut().zip(q).for_each(|(a, b)| *a -= s * b);
            }
        }
        let norm = dot(&v, &v).sqrt();
        if norm <= 1e-8 * norm0 {
            return false;
        }
        v.iter_mut().for_each(|a| *a /= norm);
        self.vectors.push(v);
        true
    }
}

impl Default for GrowingBasis {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_inverse_and_log_det_of_a_known_matrix() {
        // [[4,2],[2,3]]: det 8, inverse [[3,-2],[-2,4]]/8.
        let m = [4.0, 2.0, 2.0, 3.0];
        let l = cholesky(&m, 2).unwrap();
        assert!((log_det_from_cholesky(&l, 2) - 8f64.ln()).abs() < 1e-14);
        let inv = inverse_from_cholesky(&l, 2);
        let want = [3.0 / 8.0, -0.25, -0.25, 0.5];
        for (a, b) in inv.iter().zip(want) {
            assert!((a - b).abs() < 1e-14, "{inv:?}");
        }
        assert!(cholesky(&[1.0, 1.0, 1.0, 1.0], 2).is_none());
    }

    #[test]
    fn finds_the_aliased_column() {
        // Columns: 1, x, 2x - 1 (dependent on the first two), x².
        let rows: Vec<Vec<f64>> = [-1.0, 0.0, 1.0]
            .iter()
            .map(|&x| vec![1.0, x, 2.0 * x - 1.0, x * x])
            .collect();
        assert_eq!(dependent_columns(&rows, 4), vec![2]);
    }
}
