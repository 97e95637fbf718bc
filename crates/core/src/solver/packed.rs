//! Regions packed four to a group for the lane-parallel moment gather (ELLPACK layout): slot k
//! of a group holds the k-th member of each of its four regions. Shorter regions are padded
//! with weight 0 on their own vertex; adding those exact zeros leaves every sum bit-identical
//! to the scalar CSR loop, so packing changes speed only.

use crate::lanes::{F64x4, LANES};
use crate::regions::Regions;

pub(crate) struct PackedRegions {
    /// Slots of group g (regions 4g..4g+3): `offsets[g]..offsets[g + 1]`.
    offsets: Vec<usize>,
    pub members: Vec<[u32; LANES]>,
    pub weights: Vec<F64x4>,
}

impl PackedRegions {
    /// Packs the complete groups; the last `n % 4` regions stay on the scalar path.
    pub fn new(regions: &Regions, weights: &[f64]) -> Self {
        let groups = regions.len() / LANES;
        let mut offsets = Vec::with_capacity(groups + 1);
        let mut members = Vec::new();
        let mut packed = Vec::new();
        offsets.push(0);
        for g in 0..groups {
            let first = g * LANES;
            let longest = (0..LANES).map(|l| regions.range(first + l).len()).max().unwrap_or(0);
            for k in 0..longest {
                let mut idx = [0u32; LANES];
                let mut w = [0.0; LANES];
                for l in 0..LANES {
                    let r = first + l;
                    let range = regions.range(r);
                    (idx[l], w[l]) = if k < range.len() {
                        (regions.members[range.start + k], weights[range.start + k])
                    } else {
                        (r as u32, 0.0)
                    };
                }
                members.push(idx);
                packed.push(F64x4(w));
            }
            offsets.push(members.len());
        }
        PackedRegions {
            offsets,
            members,
            weights: packed,
        }
    }

    pub fn slots(&self, group: usize) -> std::ops::Range<usize> {
        self.offsets[group]..self.offsets[group + 1]
    }

    pub fn bytes(&self) -> usize {
        self.offsets.len() * std::mem::size_of::<usize>()
            + self.members.len() * (std::mem::size_of::<[u32; LANES]>() + std::mem::size_of::<F64x4>())
    }
}
