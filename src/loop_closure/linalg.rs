//! The small dense linear algebra of two-view geometry, in f64: 3×3 products and inverses,
//! the null vector of an 8×9 system (minimal samples) and the eigen-decomposition of a small
//! symmetric matrix (least-squares fits).
//!
//! Written here rather than taken from `nalgebra` so that the core keeps its small dependency
//! set (SLAM crates care about build cost): two-view geometry needs only these few routines.
//!
//! - [`null_vector_8x9`]: Gaussian elimination with complete pivoting; the 8 pivots give the
//!   rank, the free column the null vector (back substitution). None when the system is
//!   rank-deficient (a degenerate sample), i.e. when a pivot falls below 1e-10 of the largest
//!   entry.
//! - [`symmetric_eigen`]: the cyclic Jacobi method (Golub & Van Loan, *Matrix Computations*,
//!   §8.5): rotations annihilate the off-diagonal entries one by one, sweeping until their
//!   sum of squares falls below 1e-30 of the matrix's (or 64 sweeps). Eigenvalues ascending,
//!   eigenvectors as the columns of the returned matrix.
// The kernels index matrices as the formulas do (a[r][c], Golub & Van Loan).
#![allow(clippy::needless_range_loop)]

/// A 3×3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// A homogeneous 3-vector.
pub type Vec3 = [f64; 3];

/// `a · b`.
pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

/// `m · v`.
#[inline]
pub fn mul_vec(m: &Mat3, v: &Vec3) -> Vec3 {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// `mᵀ · v`.
#[inline]
pub fn mul_transpose_vec(m: &Mat3, v: &Vec3) -> Vec3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// `mᵀ`.
pub fn transpose(m: &Mat3) -> Mat3 {
    let mut t = [[0.0; 3]; 3];
    for (i, row) in m.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            t[j][i] = v;
        }
    }
    t
}

/// The determinant.
pub fn det(m: &Mat3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// The inverse by the adjugate, None when |det| is below 1e-12 of the entries' scale cubed.
pub fn inverse(m: &Mat3) -> Option<Mat3> {
    let d = det(m);
    let scale = m.iter().flatten().fold(0.0f64, |a, &v| a.max(v.abs()));
    if !d.is_finite() || scale == 0.0 || d.abs() <= 1e-12 * scale * scale * scale {
        return None;
    }
    let c =
        |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let adj = [
        [c(1, 1, 2, 2), -c(0, 1, 2, 2), c(0, 1, 1, 2)],
        [-c(1, 0, 2, 2), c(0, 0, 2, 2), -c(0, 0, 1, 2)],
        [c(1, 0, 2, 1), -c(0, 0, 2, 1), c(0, 0, 1, 1)],
    ];
    let mut inv = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            inv[i][j] = adj[i][j] / d;
        }
    }
    Some(inv)
}

/// Reshapes 9 values (row-major) into a 3×3 matrix.
pub fn from_row_major(v: &[f64; 9]) -> Mat3 {
    [[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]]
}

/// Scales `m` to unit Frobenius norm (unchanged when it is zero).
pub fn normalise_frobenius(m: &mut Mat3) {
    let n = m.iter().flatten().map(|v| v * v).sum::<f64>().sqrt();
    if n > 0.0 {
        for v in m.iter_mut().flatten() {
            *v /= n;
        }
    }
}

/// The unit null vector of an 8×9 matrix of rank 8 (module docs), None when the rank is
/// lower (or an entry is not finite).
pub fn null_vector_8x9(rows: &[[f64; 9]; 8]) -> Option<[f64; 9]> {
    let mut a = *rows;
    let scale = a.iter().flatten().fold(0.0f64, |m, &v| m.max(v.abs()));
    if !scale.is_finite() || scale == 0.0 {
        return None;
    }
    // Column permutation: col_of[k] is the original column now at position k.
    let mut col_of: [usize; 9] = std::array::from_fn(|k| k);
    for k in 0..8 {
        // Complete pivoting over the remaining submatrix.
        let (mut pr, mut pc, mut best) = (k, k, 0.0);
        for (r, row) in a.iter().enumerate().skip(k) {
            for (c, &v) in row.iter().enumerate().skip(k) {
                if v.abs() > best {
                    best = v.abs();
                    pr = r;
                    pc = c;
                }
            }
        }
        if best <= 1e-10 * scale {
            return None;
        }
        a.swap(k, pr);
        if pc != k {
            for row in a.iter_mut() {
                row.swap(k, pc);
            }
            col_of.swap(k, pc);
        }
        let pivot = a[k][k];
        for r in k + 1..8 {
            let f = a[r][k] / pivot;
            if f != 0.0 {
                for c in k..9 {
                    a[r][c] -= f * a[k][c];
                }
            }
        }
    }
    // Free variable (position 8) = 1, back-substitute positions 7..0.
    let mut x = [0.0; 9];
    x[8] = 1.0;
    for k in (0..8).rev() {
        let mut s = a[k][8];
        for c in k + 1..8 {
            s += a[k][c] * x[c];
        }
        x[k] = -s / a[k][k];
    }
    let mut out = [0.0; 9];
    for k in 0..9 {
        out[col_of[k]] = x[k];
    }
    let n = out.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !n.is_finite() || n == 0.0 {
        return None;
    }
    for v in &mut out {
        *v /= n;
    }
    Some(out)
}

/// Eigenvalues (ascending) and eigenvectors (columns, same order) of a symmetric N×N matrix
/// by the cyclic Jacobi method (module docs). Only the upper triangle's values matter as long
/// as `a` is symmetric.
pub fn symmetric_eigen<const N: usize>(mut a: [[f64; N]; N]) -> ([f64; N], [[f64; N]; N]) {
    let mut v = [[0.0; N]; N];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let total: f64 = a.iter().flatten().map(|x| x * x).sum();
    for _sweep in 0..64 {
        let mut off = 0.0;
        for p in 0..N {
            for q in p + 1..N {
                off += a[p][q] * a[p][q];
            }
        }
        if off <= 1e-30 * total || off == 0.0 {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                let apq = a[p][q];
                if apq == 0.0 {
                    continue;
                }
                // Rotation that zeroes a[p][q] (Golub & Van Loan, Algorithm 8.5.1).
                let tau = (a[q][q] - a[p][p]) / (2.0 * apq);
                let t = tau.signum() / (tau.abs() + (1.0 + tau * tau).sqrt());
                let t = if tau == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                for k in 0..N {
                    let akp = a[k][p];
                    let akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..N {
                    let apk = a[p][k];
                    let aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let vkp = row[p];
                    let vkq = row[q];
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let values = std::array::from_fn(|k| a[order[k]][order[k]]);
    let mut vectors = [[0.0; N]; N];
    for (k, &src) in order.iter().enumerate() {
        for r in 0..N {
            vectors[r][k] = v[r][src];
        }
    }
    (values, vectors)
}

/// The unit eigenvector of the smallest eigenvalue of a symmetric N×N matrix.
pub fn smallest_eigenvector<const N: usize>(a: [[f64; N]; N]) -> [f64; N] {
    let (_, vectors) = symmetric_eigen(a);
    std::array::from_fn(|r| vectors[r][0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_of_a_known_matrix() {
        let m = [[2.0, 0.0, 1.0], [1.0, 3.0, 0.0], [0.0, 1.0, 4.0]];
        let inv = inverse(&m).unwrap();
        let id = mul(&m, &inv);
        for (i, row) in id.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(inverse(&[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]).is_none());
        assert!((det(&m) - 25.0).abs() < 1e-12);
    }

    #[test]
    fn jacobi_recovers_eigenpairs() {
        // A = Q diag(1, 2, 5) Qᵀ for a rotation Q.
        let (c, s) = (0.6f64, 0.8f64);
        let q = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]];
        let d = [[1.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 2.0]];
        let a = mul(&mul(&q, &d), &transpose(&q));
        let (values, vectors) = symmetric_eigen(a);
        assert!((values[0] - 1.0).abs() < 1e-12);
        assert!((values[1] - 2.0).abs() < 1e-12);
        assert!((values[2] - 5.0).abs() < 1e-12);
        // Eigenvector of 1 is ±(c, s, 0).
        assert!((vectors[0][0].abs() - c).abs() < 1e-12 && (vectors[1][0].abs() - s).abs() < 1e-12);
        let v = smallest_eigenvector(a);
        let av = mul_vec(&a, &v);
        for k in 0..3 {
            assert!((av[k] - v[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn null_vector_of_a_rank_8_system() {
        // Random rows made orthogonal to a known unit x: r_i ← r_i − (r_i·x) x.
        let mut x = [1.0, -2.0, 0.5, 3.0, 0.0, 1.5, -1.0, 2.0, 0.25];
        let n = x.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
        x.iter_mut().for_each(|v| *v /= n);
        let mut rng = crate::rng::SplitMix64::new(5);
        let mut rows = [[0.0; 9]; 8];
        for row in rows.iter_mut() {
            for v in row.iter_mut() {
                *v = (rng.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0;
            }
            let d: f64 = row.iter().zip(&x).map(|(a, b)| a * b).sum();
            for (v, xj) in row.iter_mut().zip(&x) {
                *v -= d * xj;
            }
        }
        let got = null_vector_8x9(&rows).unwrap();
        let dot: f64 = got.iter().zip(&x).map(|(a, b)| a * b).sum();
        assert!((dot.abs() - 1.0).abs() < 1e-9, "dot {dot}");
        // Two equal rows: rank 7, refused.
        rows[1] = rows[0];
        assert!(null_vector_8x9(&rows).is_none());
    }
}
