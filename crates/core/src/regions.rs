//! Overlapping local regions N_i (paper, "Kinematic Approach"): vertex i plus its 1-ring
//! through tetrahedron edges, stored CSR with members sorted ascending.

use crate::error::{input, CoreError};

/// The widest regions `Regions::widened` builds: on a tetrahedral mesh three rings hold about
/// 12 times the members of one (two rings 5 times), as many pairs of work and memory.
pub const MAX_REGION_RINGS: usize = 3;

#[derive(Debug, Clone, PartialEq)]
pub struct Regions {
    /// `offsets[r]..offsets[r + 1]` indexes the members of region r.
    pub offsets: Vec<usize>,
    pub members: Vec<u32>,
}

impl Regions {
    /// Builds the regions of a tetrahedral mesh with `n_vertices` vertices; every vertex
    /// must belong to a tetrahedron.
    pub fn from_tets(n_vertices: usize, tets: &[[u32; 4]]) -> Result<Self, CoreError> {
        // Each tet lists its three other corners under each corner (bucketed by vertex, in
        // one pass); each vertex's bucket, with the vertex itself, sorted and deduplicated
        // is its region. Small sorts instead of one sort of every pair: several times faster.
        let mut start = vec![0usize; n_vertices + 1];
        for (t, tet) in tets.iter().enumerate() {
            for &v in tet {
                if v as usize >= n_vertices {
                    return input(format!(
                        "tet {t} references vertex {v}, but there are {n_vertices} vertices"
                    ));
                }
                start[v as usize + 1] += 3;
            }
        }
        if let Some(i) = (0..n_vertices).find(|&i| start[i + 1] == 0) {
            return input(format!("vertex {i} belongs to no tetrahedron"));
        }
        for i in 0..n_vertices {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut buckets = vec![0u32; start[n_vertices]];
        for tet in tets {
            for a in 0..4 {
                let slot = &mut fill[tet[a] as usize];
                for b in (0..4).filter(|&b| b != a) {
                    buckets[*slot] = tet[b];
                    *slot += 1;
                }
            }
        }
        let mut offsets = Vec::with_capacity(n_vertices + 1);
        let mut members = Vec::with_capacity(start[n_vertices] / 4 + n_vertices);
        let mut region = Vec::new();
        offsets.push(0);
        for i in 0..n_vertices {
            region.clear();
            region.extend_from_slice(&buckets[start[i]..start[i + 1]]);
            region.push(i as u32);
            region.sort_unstable();
            region.dedup();
            members.extend_from_slice(&region);
            offsets.push(members.len());
        }
        Ok(Regions { offsets, members })
    }

    /// The regions grown to `rings` rings: each region the union of its members' regions,
    /// `rings − 1` times (1 gives the paper's 1-rings back). Still symmetric: j is within k
    /// rings of i exactly when i is within k rings of j.
    pub fn widened(&self, rings: usize) -> Result<Self, CoreError> {
        if !(1..=MAX_REGION_RINGS).contains(&rings) {
            return input(format!("region_rings must be 1 to {MAX_REGION_RINGS}, got {rings}"));
        }
        let mut grown = self.clone();
        let mut region = Vec::new();
        for _ in 1..rings {
            let mut offsets = Vec::with_capacity(self.offsets.len());
            let mut members = Vec::new();
            offsets.push(0);
            for r in 0..grown.len() {
                region.clear();
                for &m in grown.members_of(r) {
                    region.extend_from_slice(self.members_of(m as usize));
                }
                region.sort_unstable();
                region.dedup();
                members.extend_from_slice(&region);
                offsets.push(members.len());
            }
            grown = Regions { offsets, members };
        }
        Ok(grown)
    }

    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    #[inline]
    pub fn range(&self, r: usize) -> std::ops::Range<usize> {
        self.offsets[r]..self.offsets[r + 1]
    }

    #[inline]
    pub fn members_of(&self, r: usize) -> &[u32] {
        &self.members[self.range(r)]
    }

    /// Position of `r` within region `i`'s member list (regions are symmetric, so this is the
    /// slot through which vertex `i` gathers region `r`'s goal).
    pub fn slot_of(&self, i: usize, r: u32) -> Option<usize> {
        self.members_of(i).binary_search(&r).ok().map(|k| self.offsets[i] + k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widened_regions_are_the_rings_of_rings_and_stay_symmetric() {
        // A row of tets along x: vertex i touches i-3..=i+3 (a strip of 1-rings).
        let tets: Vec<[u32; 4]> = (0..8).map(|i| [i, i + 1, i + 2, i + 3]).collect();
        let one = Regions::from_tets(11, &tets).unwrap();
        assert_eq!(one.widened(1).unwrap(), one);
        let two = one.widened(2).unwrap();
        for r in 0..11usize {
            let expected: Vec<u32> = (r.saturating_sub(6)..=(r + 6).min(10)).map(|v| v as u32).collect();
            assert_eq!(two.members_of(r), expected.as_slice(), "region {r}");
            for &m in two.members_of(r) {
                assert!(two.slot_of(m as usize, r as u32).is_some(), "{r} in {m}'s region");
            }
        }
        assert!(one.widened(0).is_err());
        let e = one.widened(MAX_REGION_RINGS + 1).unwrap_err().to_string();
        assert!(e.contains("region_rings"), "{e}");
    }

    #[test]
    fn two_tets_share_a_face() {
        let r = Regions::from_tets(5, &[[0, 1, 2, 3], [1, 2, 3, 4]]).unwrap();
        assert_eq!(r.members_of(0), &[0, 1, 2, 3]);
        assert_eq!(r.members_of(1), &[0, 1, 2, 3, 4]);
        assert_eq!(r.members_of(4), &[1, 2, 3, 4]);
        // Symmetry: i ∈ N_r ⇔ r ∈ N_i.
        for i in 0..5 {
            for &j in r.members_of(i) {
                assert!(r.members_of(j as usize).contains(&(i as u32)));
            }
        }
    }

    #[test]
    fn every_region_is_its_vertex_and_the_sorted_corners_of_its_tets() {
        // Against the definition, on a mesh of tets in no particular order.
        let tets = [[4, 0, 7, 2], [7, 1, 3, 5], [2, 6, 5, 0], [3, 4, 1, 6], [0, 5, 1, 2]];
        let r = Regions::from_tets(8, &tets).unwrap();
        for i in 0..8u32 {
            let mut expected: Vec<u32> = tets.iter().filter(|t| t.contains(&i)).flatten().copied().collect();
            expected.push(i);
            expected.sort_unstable();
            expected.dedup();
            assert_eq!(r.members_of(i as usize), expected.as_slice(), "region {i}");
        }
    }

    #[test]
    fn rejects_bad_indices_and_lonely_vertices() {
        assert!(Regions::from_tets(3, &[[0, 1, 2, 3]]).is_err());
        let e = Regions::from_tets(5, &[[0, 1, 2, 3]]).unwrap_err();
        assert!(e.to_string().contains("vertex 4"));
    }
}
