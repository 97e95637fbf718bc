//! The contraction function T_i(t) (paper eq. 1–2).

use crate::linalg::Mat3;

/// Scaling along the fibre, eq. 1: s = 1 − c · A^mc.
#[inline]
pub fn fiber_scaling(contraction: f64, max_contraction: f64) -> f64 {
    1.0 - contraction * max_contraction
}

/// T = D diag(s, 1/√s, 1/√s) Dᵀ = s d dᵀ + s^{-1/2} (I − d dᵀ) (eq. 2), `d` a unit fibre.
/// Written without the arbitrary d², d³ because only their span matters; det T = 1.
#[inline]
pub fn contraction_tensor(d: [f64; 3], s: f64) -> Mat3 {
    let transverse = 1.0 / s.sqrt();
    let k = s - transverse;
    let mut t = [[0.0; 3]; 3];
    for (i, row) in t.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = k * d[i] * d[j] + if i == j { transverse } else { 0.0 };
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{det, mat_vec, norm};

    #[test]
    fn keeps_volume_and_scales_fiber() {
        let d = [0.6, 0.0, 0.8];
        for s in [0.05, 0.3, 0.8, 1.0, 1.7] {
            let t = contraction_tensor(d, s);
            assert!((det(&t) - 1.0).abs() < 1e-12, "det {} at s={s}", det(&t));
            let td = mat_vec(&t, d);
            assert!((norm(td) - s).abs() < 1e-12);
            let e = [0.8, 0.0, -0.6]; // orthogonal to d
            assert!((norm(mat_vec(&t, e)) - 1.0 / s.sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn identity_without_contraction() {
        let t = contraction_tensor([0.0, 1.0, 0.0], fiber_scaling(0.0, 0.7));
        for (i, row) in t.iter().enumerate() {
            for (j, x) in row.iter().enumerate() {
                assert_eq!(*x, if i == j { 1.0 } else { 0.0 });
            }
        }
    }
}
