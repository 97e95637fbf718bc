//! The regions in pairs of consecutive regions for the moment gather (eq. 4–5): each pair's
//! member lists are padded to the larger region and stored lane-major, so one pass over a
//! pair's slots accumulates two regions at once in 128-bit vectors (SSE2, wasm simd128), and
//! W/2 consecutive pairs fill a group's W rotation lanes without transposes (W = 4, 8 or 16:
//! the layout does not depend on W). Two lanes, not four: the twelve
//! moment accumulators of four lanes overflow the sixteen 128-bit registers and spill every
//! slot, which measured slower. Weights, positions and sums are of the kernel's float type `F`.

use crate::lanes::{Lanes, MAX_LANES};
use crate::precision::{Float, Vec3F};
use crate::regions::Regions;

/// Regions per pair.
const PAIR: usize = 2;

pub struct RegionGroups<F> {
    /// Slots of pair h: `offsets[h]..offsets[h + 1]`.
    offsets: Vec<u32>,
    /// Per slot, lane l: a member of region `PAIR h + l`; padding repeats the region's own
    /// vertex with weight 0, which adds exact zeros.
    members: Vec<[u32; PAIR]>,
    weights: Vec<[F; PAIR]>,
    n_regions: usize,
}

/// Σ_i w (y_i − y_r) and Σ_i w (y_i − y_r)(x0_i − c0_r)ᵀ per lane.
pub struct Moments<F, const W: usize> {
    pub sum: [Lanes<F, W>; 3],
    pub m: [[Lanes<F, W>; 3]; 3],
}

impl<F: Float> RegionGroups<F> {
    /// `weights` are w_i^r in the CSR order of `regions`.
    pub fn new(regions: &Regions, weights: &[f64]) -> Self {
        let n = regions.len();
        // Whole groups of the widest width, so that group g of W regions is pairs W/PAIR g, …
        // for every W.
        let n_pairs = n.div_ceil(MAX_LANES) * (MAX_LANES / PAIR);
        let mut offsets = Vec::with_capacity(n_pairs + 1);
        let mut members = Vec::new();
        let mut lane_weights = Vec::new();
        offsets.push(0);
        for h in 0..n_pairs {
            // Lanes past the last region repeat it; their results are discarded.
            let rs: [usize; PAIR] = std::array::from_fn(|l| (h * PAIR + l).min(n - 1));
            let width = rs.iter().map(|&r| regions.range(r).len()).max().unwrap_or(0);
            for k in 0..width {
                let mut slot = [0u32; PAIR];
                let mut w = [F::default(); PAIR];
                for (l, &r) in rs.iter().enumerate() {
                    let range = regions.range(r);
                    if k < range.len() {
                        slot[l] = regions.members[range.start + k];
                        w[l] = F::of(weights[range.start + k]);
                    } else {
                        slot[l] = r as u32;
                    }
                }
                members.push(slot);
                lane_weights.push(w);
            }
            offsets.push(members.len() as u32);
        }
        RegionGroups {
            offsets,
            members,
            weights: lane_weights,
            n_regions: n,
        }
    }

    /// Region of lane l in group g of W regions (the last region for lanes past the end).
    #[inline]
    pub fn region<const W: usize>(&self, g: usize, l: usize) -> usize {
        (g * W + l).min(self.n_regions - 1)
    }

    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.offsets.len() * size_of::<u32>() + self.members.len() * (size_of::<[u32; PAIR]>() + size_of::<[F; PAIR]>())
    }

    /// The moment sums of group g (W regions) from the shape `y`, relative to each region's
    /// own vertex (`anchor`) and rest centre `c0`, summed in member order as the scalar
    /// definition.
    #[inline(always)]
    pub fn moments<const W: usize>(
        &self,
        g: usize,
        y: &[Vec3F<F>],
        rest: &[Vec3F<F>],
        anchor: &[Vec3F<F>; W],
        c0: &[Vec3F<F>; W],
    ) -> Moments<F, W> {
        let mut sum = [Lanes([F::default(); W]); 3];
        let mut m = [[Lanes([F::default(); W]); 3]; 3];
        for half in 0..W / PAIR {
            let h = g * (W / PAIR) + half;
            let lanes = half * PAIR..(half + 1) * PAIR;
            let (hs, hm) = self.pair_moments(h, y, rest, &anchor[lanes.clone()], &c0[lanes]);
            for l in 0..PAIR {
                for a in 0..3 {
                    sum[a].0[half * PAIR + l] = hs[a][l];
                    for b in 0..3 {
                        m[a][b].0[half * PAIR + l] = hm[a][b][l];
                    }
                }
            }
        }
        Moments { sum, m }
    }

    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn pair_moments(
        &self,
        h: usize,
        y: &[Vec3F<F>],
        rest: &[Vec3F<F>],
        anchor: &[Vec3F<F>],
        c0: &[Vec3F<F>],
    ) -> ([[F; PAIR]; 3], [[[F; PAIR]; 3]; 3]) {
        let range = self.offsets[h] as usize..self.offsets[h + 1] as usize;
        let mut sum = [[F::default(); PAIR]; 3];
        let mut m = [[[F::default(); PAIR]; 3]; 3];
        // Plain loops: `from_fn` and `map` here were left as out-of-line calls.
        for (slot, w) in self.members[range.clone()].iter().zip(&self.weights[range]) {
            let (mut p, mut q) = ([[F::default(); PAIR]; 3], [[F::default(); PAIR]; 3]);
            for l in 0..PAIR {
                let (yi, xi) = (y[slot[l] as usize], rest[slot[l] as usize]);
                for a in 0..3 {
                    p[a][l] = yi[a] - anchor[l][a];
                    q[a][l] = xi[a] - c0[l][a];
                }
            }
            for a in 0..3 {
                let mut wp = [F::default(); PAIR];
                for l in 0..PAIR {
                    wp[l] = w[l] * p[a][l];
                }
                for l in 0..PAIR {
                    sum[a][l] += wp[l];
                    for b in 0..3 {
                        m[a][b][l] += wp[l] * q[b][l];
                    }
                }
            }
        }
        (sum, m)
    }
}
