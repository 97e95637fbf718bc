//! The moment gather of one region (eq. 4–5), point by point: each member's offsets are
//! whole `Point`s (one vector load each) and the moment's rows are packed sums. With the
//! rest positions homogeneous (fourth entry 1) and the centres' fourth entry 0, q has a 1 in
//! its fourth entry, so row a's fourth entry gathers Σ w p_a, the sum the centre needs.
//! Every entry is summed in member order with the operations of the scalar definition
//! (`region_moment` in the tests; w p_a · 1 is w p_a exactly), so the result does not depend
//! on the level.

use crate::precision::{Float, Point};
use crate::quad::Quad;

/// Row a of Σ_i w (y_i − y_r)(x0_i − c0_r, 1)ᵀ for the region whose members are `members`
/// with weights `weights`, from the shape `y` (fourth entries 0), relative to the region's own
/// vertex `anchor` and its rest centre `c0` (fourth entry 0); `rest` is homogeneous. Computed
/// in the registers `Q` the caller's level has.
#[inline(always)]
pub fn region_moments<F: Float, Q: Quad<Elem = F> + From<Point<F>>>(
    members: &[u32],
    weights: &[F],
    y: &[Point<F>],
    rest: &[Point<F>],
    anchor: Q,
    c0: Q,
) -> [Q; 3] {
    // Equal lengths, so that the bounds check of y[i] covers rest[i] too.
    let rest = &rest[..y.len()];
    let mut rows = [Q::splat(F::default()); 3];
    for (&i, &w) in members.iter().zip(weights) {
        let i = i as usize;
        // Relative to the region's own vertex, to keep the products well-conditioned; the
        // shift drops out of the moment because Σ w q = 0.
        let wp = (Q::from(y[i]) - anchor) * Q::splat(w);
        let q = Q::from(rest[i]) - c0;
        for (a, row) in rows.iter_mut().enumerate() {
            *row = *row + wp.broadcast(a) * q;
        }
    }
    rows
}
