//! Overlapping local regions N_i (paper, "Kinematic Approach"): vertex i plus its 1-ring
//! through tetrahedron edges, stored CSR with members sorted ascending.

use crate::error::{input, CoreError};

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
