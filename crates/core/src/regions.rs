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
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(tets.len() * 12 + n_vertices);
        for (t, tet) in tets.iter().enumerate() {
            for &v in tet {
                if v as usize >= n_vertices {
                    return input(format!(
                        "tet {t} references vertex {v}, but there are {n_vertices} vertices"
                    ));
                }
            }
            for a in 0..4 {
                for b in 0..4 {
                    if a != b {
                        edges.push((tet[a], tet[b]));
                    }
                }
            }
        }
        edges.extend((0..n_vertices as u32).map(|i| (i, i)));
        edges.sort_unstable();
        edges.dedup();
        let mut offsets = vec![0usize; n_vertices + 1];
        for &(i, _) in &edges {
            offsets[i as usize + 1] += 1;
        }
        for i in 0..n_vertices {
            if offsets[i + 1] == 1 {
                return input(format!("vertex {i} belongs to no tetrahedron"));
            }
            offsets[i + 1] += offsets[i];
        }
        let members = edges.into_iter().map(|(_, j)| j).collect();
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
    fn rejects_bad_indices_and_lonely_vertices() {
        assert!(Regions::from_tets(3, &[[0, 1, 2, 3]]).is_err());
        let e = Regions::from_tets(5, &[[0, 1, 2, 3]]).unwrap_err();
        assert!(e.to_string().contains("vertex 4"));
    }
}
