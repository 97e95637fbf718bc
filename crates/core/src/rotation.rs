//! The rotation of eq. 5: argmin_R Σ w |R b_rest − b_curr|² over proper rotations, given the
//! moment matrix A = Σ w b_curr b_restᵀ. The minimiser maximises tr(Rᵀ A); it is the polar
//! factor of A when det A > 0 and U diag(1, 1, det UVᵀ) Vᵀ in general.
//!
//! Computed by Horn's closed form (J. Opt. Soc. Am. A 4:629, 1987): the unit quaternion is the
//! top eigenvector of a traceless symmetric 4×4 matrix N(A). Its top eigenvalue comes from
//! Newton on the characteristic polynomial started above the spectrum (monotone, as in
//! Theobald's QCP, Acta Cryst. A 61:478, 2005), the eigenvector from the adjugate of
//! N − λI. When the top eigenvalue is (nearly) repeated the rotation is not unique (collinear
//! or planar regions) and the adjugate vanishes: a Jacobi eigen-solver then picks one. A unit
//! quaternion always gives an orthonormal R with det +1, reflections and degenerate inputs
//! included.

use crate::linalg::{det, frobenius, Mat3, IDENTITY};

type Mat4 = [[f64; 4]; 4];

/// Horn's matrix N with qᵀ N q = tr(R(q)ᵀ A) for unit quaternions q = (w, x, y, z).
fn horn_matrix(a: &Mat3) -> Mat4 {
    // S = Aᵀ in Horn's notation (S_xy = Σ rest_x current_y).
    let s = |i: usize, j: usize| a[j][i];
    let (sxx, sxy, sxz) = (s(0, 0), s(0, 1), s(0, 2));
    let (syx, syy, syz) = (s(1, 0), s(1, 1), s(1, 2));
    let (szx, szy, szz) = (s(2, 0), s(2, 1), s(2, 2));
    [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ]
}

/// Coefficients (e2, e3, e4) of det(λI − N) = λ⁴ + e2 λ² − e3 λ + e4 for N = horn_matrix(A):
/// e2 = −2‖A‖², e3 = 8 det A (both closed forms), e4 = det N by complementary 2×2 minors.
fn characteristic(a: &Mat3, n: &Mat4) -> (f64, f64, f64) {
    let e2 = -2.0 * frobenius(a).powi(2);
    let e3 = 8.0 * det(a);
    let m = |r0: usize, r1: usize, c0: usize, c1: usize| n[r0][c0] * n[r1][c1] - n[r0][c1] * n[r1][c0];
    let e4 = m(0, 1, 0, 1) * m(2, 3, 2, 3) - m(0, 1, 0, 2) * m(2, 3, 1, 3)
        + m(0, 1, 0, 3) * m(2, 3, 1, 2)
        + m(0, 1, 1, 2) * m(2, 3, 0, 3)
        - m(0, 1, 1, 3) * m(2, 3, 0, 2)
        + m(0, 1, 2, 3) * m(2, 3, 0, 1);
    (e2, e3, e4)
}

/// Largest eigenvalue λ of a traceless symmetric N by Newton from the upper bound `upper`
/// (monotone: every root of P′ and P″ lies below the top root of the real-rooted P), and
/// P′(λ) = Π_{k≠top} (λ − λ_k), the product of the spectral gaps.
fn top_eigenvalue((e2, e3, e4): (f64, f64, f64), upper: f64) -> (f64, f64) {
    let mut lambda = upper;
    let mut dp = 0.0;
    for _ in 0..100 {
        let p = ((lambda * lambda + e2) * lambda - e3) * lambda + e4;
        dp = (4.0 * lambda * lambda + 2.0 * e2) * lambda - e3;
        if dp.is_nan() || dp <= 0.0 {
            break;
        }
        let step = p / dp;
        lambda -= step;
        if step.abs() <= 1e-15 * upper {
            break;
        }
    }
    (lambda, dp)
}

/// Column `c` of adj(P) for symmetric P: the cofactors of the rows other than c.
fn adjugate_column(p: &Mat4, c: usize) -> [f64; 4] {
    let rows: [usize; 3] = match c {
        0 => [1, 2, 3],
        1 => [0, 2, 3],
        2 => [0, 1, 3],
        _ => [0, 1, 2],
    };
    let [r0, r1, r2] = rows.map(|r| p[r]);
    // 2×2 minors of the last two rows, columns (j, k).
    let m = |j: usize, k: usize| r1[j] * r2[k] - r1[k] * r2[j];
    let (m01, m02, m03, m12, m13, m23) = (m(0, 1), m(0, 2), m(0, 3), m(1, 2), m(1, 3), m(2, 3));
    // Minor without column j, expanded along the first remaining row.
    let d0 = r0[1] * m23 - r0[2] * m13 + r0[3] * m12;
    let d1 = r0[0] * m23 - r0[2] * m03 + r0[3] * m02;
    let d2 = r0[0] * m13 - r0[1] * m03 + r0[3] * m01;
    let d3 = r0[0] * m12 - r0[1] * m02 + r0[2] * m01;
    let sign = if c.is_multiple_of(2) { 1.0 } else { -1.0 };
    [sign * d0, -sign * d1, sign * d2, -sign * d3]
}

/// Eigenvector of the top eigenvalue from adj(N − λI) = P′(λ) v vᵀ, or None when the gap
/// product P′(λ) is too small to trust (a (nearly) repeated top eigenvalue).
fn adjugate_eigenvector(n: &Mat4, lambda: f64, gaps: f64) -> Option<[f64; 4]> {
    // With ‖A‖_F = 1 the gaps are O(1); below 1e-6 cancellation would cost more digits than
    // the Jacobi solver loses.
    if gaps.is_nan() || gaps <= 1e-6 {
        return None;
    }
    let mut p = *n;
    for (i, row) in p.iter_mut().enumerate() {
        row[i] -= lambda;
    }
    // Column c has norm P′(λ)|v_c| and some |v_c| ≥ 1/2: take the first that is large enough.
    let mut best = [0.0; 4];
    let mut best_norm2 = 0.0;
    for c in 0..4 {
        let col = adjugate_column(&p, c);
        let n2: f64 = col.iter().map(|x| x * x).sum();
        if n2 > best_norm2 {
            best_norm2 = n2;
            best = col;
        }
        if n2 >= 0.2 * gaps * gaps {
            break;
        }
    }
    let inv = 1.0 / best_norm2.sqrt();
    inv.is_finite().then(|| best.map(|x| x * inv))
}

/// Top eigenvector of a symmetric 4×4 matrix by cyclic Jacobi rotations.
fn jacobi_top_eigenvector(n: &Mat4) -> [f64; 4] {
    let mut a = *n;
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off < 1e-60 {
            break;
        }
        for p in 0..3 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                let (row_p, row_q) = (a[p], a[q]);
                for k in 0..4 {
                    a[p][k] = c * row_p[k] - s * row_q[k];
                    a[q][k] = s * row_p[k] + c * row_q[k];
                }
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let top = (0..4).fold(0, |b, i| if a[i][i] > a[b][b] { i } else { b });
    let q = [v[0][top], v[1][top], v[2][top], v[3][top]];
    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    q.map(|x| x / norm)
}

/// Rotation matrix of a unit quaternion (w, x, y, z).
pub fn quaternion_to_matrix(q: [f64; 4]) -> Mat3 {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// The proper rotation R maximising tr(Rᵀ A); the identity for a zero or non-finite A.
pub fn nearest_rotation(a: &Mat3) -> Mat3 {
    let scale = frobenius(a);
    if !(scale.is_finite() && scale > 1e-300) {
        return IDENTITY;
    }
    // Normalising makes every threshold below scale-free and keeps the quartic far from overflow.
    let an = a.map(|row| row.map(|x| x / scale));
    let n = horn_matrix(&an);
    let (lambda, gaps) = top_eigenvalue(characteristic(&an, &n), 3f64.sqrt());
    let q = adjugate_eigenvector(&n, lambda, gaps).unwrap_or_else(|| jacobi_top_eigenvector(&n));
    quaternion_to_matrix(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{mat_mul, transpose};

    fn assert_rotation(r: &Mat3) {
        let rtr = mat_mul(&transpose(r), r);
        for i in 0..3 {
            for j in 0..3 {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((rtr[i][j] - e).abs() < 1e-12, "not orthonormal: {r:?}");
            }
        }
        assert!((det(r) - 1.0).abs() < 1e-12, "det {}", det(r));
    }

    fn objective(r: &Mat3, a: &Mat3) -> f64 {
        (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| r[i][j] * a[i][j])
            .sum()
    }

    fn rot(axis: [f64; 3], angle: f64) -> Mat3 {
        let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        let (s, c) = (angle / 2.0).sin_cos();
        quaternion_to_matrix([c, s * axis[0] / n, s * axis[1] / n, s * axis[2] / n])
    }

    #[test]
    fn recovers_rotation_of_stretched_shape() {
        let r0 = rot([1.0, 2.0, -0.5], 2.1);
        let k = [[2.0, 0.3, 0.1], [0.3, 1.0, -0.2], [0.1, -0.2, 0.05]]; // SPD
        let r = nearest_rotation(&mat_mul(&r0, &k));
        for i in 0..3 {
            for j in 0..3 {
                assert!((r[i][j] - r0[i][j]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn reflections_and_degenerate_inputs_give_proper_rotations() {
        let cases: [Mat3; 6] = [
            [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
            [[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 0.0]],
            [[0.0; 3]; 3],
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]],
            [[1e-200, 0.0, 0.0], [0.0, -3e-200, 0.0], [0.0, 0.0, 2e-200]],
        ];
        for a in cases.iter() {
            assert_rotation(&nearest_rotation(a));
        }
    }

    #[test]
    fn maximises_the_objective_against_perturbations() {
        // Deterministic pseudo-random matrices (xorshift), including reflections.
        let mut state = 0x2545F4914F6CDD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state as f64 / u64::MAX as f64) * 2.0 - 1.0
        };
        for _ in 0..2000 {
            let a: Mat3 = [
                [next(), next(), next()],
                [next(), next(), next()],
                [next(), next(), next()],
            ];
            let r = nearest_rotation(&a);
            assert_rotation(&r);
            let best = objective(&r, &a);
            for axis in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]] {
                for angle in [1e-3, -1e-3] {
                    let perturbed = mat_mul(&rot(axis, angle), &r);
                    assert!(objective(&perturbed, &a) <= best + 1e-12);
                }
            }
        }
    }
}
