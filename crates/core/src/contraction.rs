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

/// The paper's split of the fibre's volume-preserving expansion: half to each cross-fibre axis.
pub const PAPER_TRANSMURAL_SHARE: f64 = 0.5;

/// (k, t, q) of the orthotropic T = k d dᵀ + t I + q n nᵀ with n ⊥ d the wall normal:
/// T = s d dᵀ + s^{−(1−β)} c cᵀ + s^{−β} n nᵀ (c = n × d, in the wall), so det T = 1 for
/// every β ∈ [0, 1], the transmural share of the expansion. β = 1/2 is eq. 2 (q = 0, the
/// same operations as `contraction_tensor`); β = 1 keeps the in-wall cross-fibre length and
/// thickens the wall by 1/s, as the sheets' shear does in a real wall (docs/algorithm.md).
#[inline]
pub fn orthotropic_scalings(s: f64, share: f64) -> [f64; 3] {
    if share == PAPER_TRANSMURAL_SHARE {
        let transverse = 1.0 / s.sqrt();
        return [s - transverse, transverse, 0.0];
    }
    let in_wall = s.powf(share - 1.0);
    [s - in_wall, in_wall, s.powf(-share) - in_wall]
}

/// T = k d dᵀ + t I + q n nᵀ from `orthotropic_scalings`; `n` a unit vector ⊥ `d`.
pub fn orthotropic_tensor(d: [f64; 3], n: [f64; 3], s: f64, share: f64) -> Mat3 {
    let [k, t, q] = orthotropic_scalings(s, share);
    std::array::from_fn(|i| std::array::from_fn(|j| k * d[i] * d[j] + if i == j { t } else { 0.0 } + q * n[i] * n[j]))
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
    fn orthotropic_keeps_volume_and_splits_the_expansion() {
        let (d, n) = ([0.6, 0.0, 0.8], [0.0, 1.0, 0.0]);
        let c = [0.8, 0.0, -0.6]; // n × d up to sign: the in-wall cross-fibre axis
        for share in [0.0, 0.25, 0.5, 0.8, 1.0] {
            for s in [0.05, 0.5, 1.0, 1.7] {
                let t = orthotropic_tensor(d, n, s, share);
                assert!((det(&t) - 1.0).abs() < 1e-12, "det {} at s={s}, β={share}", det(&t));
                assert!((norm(mat_vec(&t, d)) - s).abs() < 1e-12);
                assert!((norm(mat_vec(&t, n)) - s.powf(-share)).abs() < 1e-12);
                assert!((norm(mat_vec(&t, c)) - s.powf(share - 1.0)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn half_share_is_the_papers_tensor_bit_for_bit() {
        let (d, n) = ([0.6, 0.0, 0.8], [0.0, 1.0, 0.0]);
        for s in [0.05, 0.3, 0.8, 1.0] {
            assert_eq!(
                orthotropic_tensor(d, n, s, PAPER_TRANSMURAL_SHARE),
                contraction_tensor(d, s)
            );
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
