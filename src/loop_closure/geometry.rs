//! Two-view models estimated from point correspondences: the fundamental matrix (normalised
//! eight-point algorithm) and the homography (normalised DLT), with their error measures.
//!
//! Conventions: a correspondence is `(x₁, x₂)` with x₁ in the query image and x₂ in the
//! matched keyframe's image, both in pixels. The fundamental matrix F satisfies
//! x₂ᵀ F x₁ = 0; the homography H maps x₂ ~ H x₁.
//!
//! - **Eight-point algorithm** (Hartley, "In defense of the eight-point algorithm", IEEE
//!   PAMI 1997): each image's points are translated to their centroid and scaled so that the
//!   mean distance to it is √2 (T₁, T₂); each correspondence gives the row
//!   `[x₂x₁, x₂y₁, x₂, y₂x₁, y₂y₁, y₂, x₁, y₁, 1]` of A f = 0; f is the null vector of A (8
//!   points) or the eigenvector of AᵀA of smallest eigenvalue (more points, the least-squares
//!   solution); the rank-2 constraint is enforced by removing the smallest singular direction
//!   (F ← F(I − v₃v₃ᵀ), v₃ the right singular vector of the smallest singular value); then
//!   F = T₂ᵀ F̂ T₁.
//! - **DLT** (Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., Algorithm 4.2): the same
//!   normalisation; each correspondence gives the two rows
//!   `[−x₁, −y₁, −1, 0, 0, 0, x₂x₁, x₂y₁, x₂]` and `[0, 0, 0, −x₁, −y₁, −1, y₂x₁, y₂y₁, y₂]`;
//!   h is the null vector (4 points) or the least-squares eigenvector; H = T₂⁻¹ Ĥ T₁.
//! - **Errors** (those of ORB-SLAM's `Initializer::CheckFundamental` / `CheckHomography`):
//!   for F, the squared distances of x₂ to the epipolar line F x₁ and of x₁ to Fᵀ x₂; for H,
//!   the squared transfer errors ‖x₂ − π(H x₁)‖² and ‖x₁ − π(H⁻¹ x₂)‖².

use super::linalg::{self, Mat3};

/// A point in pixels.
pub type Point = [f64; 2];

/// The normalising similarity of a point set (Hartley): centroid to the origin, mean
/// distance √2. None for fewer than one point, coincident points, or an index beyond
/// `points` (the solvers normalise both sides, so this checks their indices against each).
fn normalising_transform(points: &[Point], indices: &[usize]) -> Option<Mat3> {
    if indices.is_empty() || indices.iter().any(|&i| i >= points.len()) {
        return None;
    }
    let n = indices.len() as f64;
    let (mut cx, mut cy) = (0.0, 0.0);
    for &i in indices {
        cx += points[i][0];
        cy += points[i][1];
    }
    cx /= n;
    cy /= n;
    let mut mean = 0.0;
    for &i in indices {
        mean += ((points[i][0] - cx).powi(2) + (points[i][1] - cy).powi(2)).sqrt();
    }
    mean /= n;
    if mean.is_nan() || mean <= 1e-12 || !mean.is_finite() {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean;
    Some([[s, 0.0, -s * cx], [0.0, s, -s * cy], [0.0, 0.0, 1.0]])
}

#[inline]
fn apply(t: &Mat3, p: &Point) -> Point {
    [t[0][0] * p[0] + t[0][2], t[1][1] * p[1] + t[1][2]]
}

/// Accumulates AᵀA from rows.
fn add_outer(ata: &mut [[f64; 9]; 9], row: &[f64; 9]) {
    for i in 0..9 {
        for j in i..9 {
            ata[i][j] += row[i] * row[j];
        }
    }
}

#[allow(clippy::needless_range_loop)] // index notation of the formulas
fn symmetrise(ata: &mut [[f64; 9]; 9]) {
    for i in 0..9 {
        for j in 0..i {
            ata[i][j] = ata[j][i];
        }
    }
}

/// The fundamental matrix of the correspondences `indices` (at least 8) by the normalised
/// eight-point algorithm (module docs), scaled to unit Frobenius norm. None for a degenerate
/// configuration (coincident points, a rank-deficient minimal system), too few points, or an
/// index beyond either slice.
pub fn fundamental_eight_point(p1: &[Point], p2: &[Point], indices: &[usize]) -> Option<Mat3> {
    if indices.len() < 8 {
        return None;
    }
    let t1 = normalising_transform(p1, indices)?;
    let t2 = normalising_transform(p2, indices)?;
    let row = |i: usize| -> [f64; 9] {
        let a = apply(&t1, &p1[i]);
        let b = apply(&t2, &p2[i]);
        [
            b[0] * a[0],
            b[0] * a[1],
            b[0],
            b[1] * a[0],
            b[1] * a[1],
            b[1],
            a[0],
            a[1],
            1.0,
        ]
    };
    let f = if indices.len() == 8 {
        let rows: [[f64; 9]; 8] = std::array::from_fn(|k| row(indices[k]));
        linalg::null_vector_8x9(&rows)?
    } else {
        let mut ata = [[0.0; 9]; 9];
        for &i in indices {
            add_outer(&mut ata, &row(i));
        }
        symmetrise(&mut ata);
        linalg::smallest_eigenvector(ata)
    };
    let fhat = linalg::from_row_major(&f);
    // Rank 2: F(I − v₃v₃ᵀ), v₃ the eigenvector of FᵀF of smallest eigenvalue.
    let ftf = linalg::mul(&linalg::transpose(&fhat), &fhat);
    let v3 = linalg::smallest_eigenvector(ftf);
    let mut proj = [[0.0; 3]; 3];
    for (i, row) in proj.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = if i == j { 1.0 } else { 0.0 } - v3[i] * v3[j];
        }
    }
    let fhat = linalg::mul(&fhat, &proj);
    let mut f = linalg::mul(&linalg::mul(&linalg::transpose(&t2), &fhat), &t1);
    linalg::normalise_frobenius(&mut f);
    f.iter().flatten().all(|v| v.is_finite()).then_some(f)
}

/// The homography of the correspondences `indices` (at least 4) by the normalised DLT
/// (module docs), scaled to unit Frobenius norm. None for a degenerate configuration
/// (collinear or coincident points, a singular result), too few points, or an index beyond
/// either slice.
pub fn homography_dlt(p1: &[Point], p2: &[Point], indices: &[usize]) -> Option<Mat3> {
    if indices.len() < 4 {
        return None;
    }
    let t1 = normalising_transform(p1, indices)?;
    let t2 = normalising_transform(p2, indices)?;
    let rows_of = |i: usize| -> [[f64; 9]; 2] {
        let a = apply(&t1, &p1[i]);
        let b = apply(&t2, &p2[i]);
        [
            [
                -a[0],
                -a[1],
                -1.0,
                0.0,
                0.0,
                0.0,
                b[0] * a[0],
                b[0] * a[1],
                b[0],
            ],
            [
                0.0,
                0.0,
                0.0,
                -a[0],
                -a[1],
                -1.0,
                b[1] * a[0],
                b[1] * a[1],
                b[1],
            ],
        ]
    };
    let h = if indices.len() == 4 {
        let mut rows = [[0.0; 9]; 8];
        for (k, &i) in indices.iter().enumerate() {
            let [r0, r1] = rows_of(i);
            rows[2 * k] = r0;
            rows[2 * k + 1] = r1;
        }
        linalg::null_vector_8x9(&rows)?
    } else {
        let mut ata = [[0.0; 9]; 9];
        for &i in indices {
            let [r0, r1] = rows_of(i);
            add_outer(&mut ata, &r0);
            add_outer(&mut ata, &r1);
        }
        symmetrise(&mut ata);
        linalg::smallest_eigenvector(ata)
    };
    let hhat = linalg::from_row_major(&h);
    let t2_inv = linalg::inverse(&t2)?;
    let mut h = linalg::mul(&linalg::mul(&t2_inv, &hhat), &t1);
    linalg::normalise_frobenius(&mut h);
    // A homography of rank < 3 maps the plane to a line or a point: degenerate.
    linalg::inverse(&h)?;
    h.iter().flatten().all(|v| v.is_finite()).then_some(h)
}

/// Squared distances (x₂ to the line F x₁ in image 2, x₁ to the line Fᵀ x₂ in image 1);
/// infinite when a line is undefined.
#[inline]
pub fn epipolar_distances_sq(f: &Mat3, x1: &Point, x2: &Point) -> (f64, f64) {
    let a = [x1[0], x1[1], 1.0];
    let b = [x2[0], x2[1], 1.0];
    let l2 = linalg::mul_vec(f, &a);
    let l1 = linalg::mul_transpose_vec(f, &b);
    let num = b[0] * l2[0] + b[1] * l2[1] + l2[2];
    let num2 = num * num;
    let d2 = l2[0] * l2[0] + l2[1] * l2[1];
    let d1 = l1[0] * l1[0] + l1[1] * l1[1];
    let e2 = if d2 > 0.0 { num2 / d2 } else { f64::INFINITY };
    let e1 = if d1 > 0.0 { num2 / d1 } else { f64::INFINITY };
    (e2, e1)
}

/// Squared transfer errors (‖x₂ − π(H x₁)‖², ‖x₁ − π(H⁻¹ x₂)‖²); infinite for a point
/// mapped to infinity.
#[inline]
pub fn transfer_errors_sq(h: &Mat3, h_inv: &Mat3, x1: &Point, x2: &Point) -> (f64, f64) {
    let project = |m: &Mat3, p: &Point, q: &Point| -> f64 {
        let v = linalg::mul_vec(m, &[p[0], p[1], 1.0]);
        if v[2].abs() < 1e-12 {
            return f64::INFINITY;
        }
        let (u, w) = (v[0] / v[2], v[1] / v[2]);
        (u - q[0]).powi(2) + (w - q[1]).powi(2)
    };
    (project(h, x1, x2), project(h_inv, x2, x1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Projects world points with a camera (R, t) and intrinsics f = 500, c = (320, 240).
    fn project(r: &Mat3, t: &[f64; 3], x: &[f64; 3]) -> Point {
        let c = linalg::mul_vec(r, x);
        let c = [c[0] + t[0], c[1] + t[1], c[2] + t[2]];
        [500.0 * c[0] / c[2] + 320.0, 500.0 * c[1] / c[2] + 240.0]
    }

    fn rot_y(a: f64) -> Mat3 {
        [
            [a.cos(), 0.0, a.sin()],
            [0.0, 1.0, 0.0],
            [-a.sin(), 0.0, a.cos()],
        ]
    }

    #[test]
    fn eight_point_fits_exact_correspondences() {
        let identity = rot_y(0.0);
        let r = rot_y(0.1);
        let t = [0.5, 0.1, 0.05];
        let mut p1 = Vec::new();
        let mut p2 = Vec::new();
        for i in 0..30 {
            let x = [
                ((i * 37) % 17) as f64 - 8.0,
                ((i * 11) % 7) as f64 - 3.0,
                10.0 + ((i * 13) % 19) as f64,
            ];
            p1.push(project(&identity, &[0.0; 3], &x));
            p2.push(project(&r, &t, &x));
        }
        for n in [8usize, 30] {
            let idx: Vec<usize> = (0..n).collect();
            let f = fundamental_eight_point(&p1, &p2, &idx).unwrap();
            assert!(linalg::det(&f).abs() < 1e-9);
            for i in 0..30 {
                let (a, b) = epipolar_distances_sq(&f, &p1[i], &p2[i]);
                assert!(a < 1e-12 && b < 1e-12, "n = {n}, point {i}: {a} {b}");
            }
        }
    }

    #[test]
    fn dlt_fits_a_plane() {
        // Points on the plane z = 10 seen by two cameras: an exact homography.
        let r = rot_y(0.05);
        let t = [1.0, 0.2, 0.3];
        let mut p1 = Vec::new();
        let mut p2 = Vec::new();
        for i in 0..20 {
            let x = [((i * 7) % 9) as f64 - 4.0, ((i * 5) % 6) as f64 - 3.0, 10.0];
            p1.push(project(&rot_y(0.0), &[0.0; 3], &x));
            p2.push(project(&r, &t, &x));
        }
        // Points 1, 2 and 3 are collinear, so the minimal sample is 0, 1, 4, 5.
        assert!(homography_dlt(&p1, &p2, &[0, 1, 2, 3]).is_none());
        for idx in [vec![0usize, 1, 4, 5], (0..20).collect()] {
            let n = idx.len();
            let h = homography_dlt(&p1, &p2, &idx).unwrap();
            let h_inv = linalg::inverse(&h).unwrap();
            for i in 0..20 {
                let (a, b) = transfer_errors_sq(&h, &h_inv, &p1[i], &p2[i]);
                assert!(a < 1e-12 && b < 1e-12, "n = {n}, point {i}: {a} {b}");
            }
        }
        // Four collinear points: degenerate.
        let line: Vec<Point> = (0..4).map(|i| [i as f64, 2.0 * i as f64]).collect();
        assert!(homography_dlt(&line, &p2[..4], &[0, 1, 2, 3]).is_none());
    }
}
