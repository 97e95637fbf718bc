//! Vertex reordering for memory locality: reverse Cuthill–McKee over the tet adjacency.
//!
//! A region's members are its 1-ring, so the solver's gathers read positions at the
//! members' indices. An imported or generated mesh may number its vertices in any order;
//! numbered by RCM, a region's members lie close together in memory (small bandwidth), so
//! the gathers stay in cache. The permutation is applied where data enters the solver and
//! undone where it leaves (`Permutation::to_internal`, `Permutation::to_user`), so users
//! never see it.

use crate::error::CoreError;
use crate::regions::Regions;
use std::collections::VecDeque;

/// A bijection between the user's vertex numbering and the solver's.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Permutation {
    /// `user_of_internal[i]`: the user's index of internal vertex i.
    pub user_of_internal: Vec<u32>,
    /// `internal_of_user[u]`: the internal index of user vertex u.
    pub internal_of_user: Vec<u32>,
}

impl Permutation {
    /// The permutation whose internal vertex i is user vertex `order[i]`; None unless
    /// `order` holds every index below its length exactly once.
    pub fn from_order(order: Vec<u32>) -> Option<Self> {
        let mut inverse = vec![u32::MAX; order.len()];
        for (i, &u) in order.iter().enumerate() {
            let slot = inverse.get_mut(u as usize)?;
            if *slot != u32::MAX {
                return None;
            }
            *slot = i as u32;
        }
        Some(Permutation {
            user_of_internal: order,
            internal_of_user: inverse,
        })
    }

    pub fn identity(n: usize) -> Self {
        let order: Vec<u32> = (0..n as u32).collect();
        Permutation {
            user_of_internal: order.clone(),
            internal_of_user: order,
        }
    }

    /// A fixed scrambled numbering of `n` vertices (a Fisher–Yates shuffle driven by a
    /// linear congruential generator from `seed`): what an unordered mesh file gives, for
    /// tests and benchmarks of the order.
    pub fn scrambled(n: usize, seed: u64) -> Self {
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut state = seed;
        for i in (1..n).rev() {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            order.swap(i, (state >> 33) as usize % (i + 1));
        }
        Permutation::from_order(order).expect("a shuffle is a permutation")
    }

    pub fn len(&self) -> usize {
        self.user_of_internal.len()
    }

    pub fn is_empty(&self) -> bool {
        self.user_of_internal.is_empty()
    }

    /// Per-vertex values in user order → internal order.
    pub fn to_internal<T: Copy>(&self, user: &[T]) -> Vec<T> {
        self.user_of_internal.iter().map(|&u| user[u as usize]).collect()
    }

    /// Per-vertex values in internal order → user order.
    pub fn to_user<T: Copy>(&self, internal: &[T]) -> Vec<T> {
        self.internal_of_user.iter().map(|&i| internal[i as usize]).collect()
    }

    /// User vertex indices (tets, triangles, index lists) → internal indices.
    pub fn renumber<const K: usize>(&self, cells: &[[u32; K]]) -> Vec<[u32; K]> {
        cells
            .iter()
            .map(|c| c.map(|u| self.internal_of_user[u as usize]))
            .collect()
    }
}

/// The reverse Cuthill–McKee order of a tet mesh (`order[i]` = the user vertex placed at i):
/// every connected component in turn, from the lowest-numbered unvisited vertex's
/// pseudo-peripheral vertex, breadth first with neighbours by ascending degree (ties by
/// index), the whole sequence reversed. Deterministic: depends on the mesh only.
pub fn reverse_cuthill_mckee(n_vertices: usize, tets: &[[u32; 4]]) -> Result<Permutation, CoreError> {
    let graph = Regions::from_tets(n_vertices, tets)?;
    let degree = |v: u32| graph.range(v as usize).len();
    let mut placed = vec![false; n_vertices];
    let mut order = Vec::with_capacity(n_vertices);
    for seed in 0..n_vertices as u32 {
        if placed[seed as usize] {
            continue;
        }
        let start = pseudo_peripheral(&graph, seed);
        let first = order.len();
        order.push(start);
        placed[start as usize] = true;
        let mut head = first;
        while head < order.len() {
            let v = order[head];
            head += 1;
            let mut next: Vec<u32> = neighbours(&graph, v).filter(|&w| !placed[w as usize]).collect();
            next.sort_unstable_by_key(|&w| (degree(w), w));
            for w in next {
                placed[w as usize] = true;
                order.push(w);
            }
        }
    }
    order.reverse();
    Ok(Permutation::from_order(order).expect("every vertex placed once"))
}

fn neighbours(graph: &Regions, v: u32) -> impl Iterator<Item = u32> + '_ {
    graph.members[graph.range(v as usize)]
        .iter()
        .copied()
        .filter(move |&w| w != v)
}

/// George and Liu's pseudo-peripheral vertex of `seed`'s component: breadth-first level
/// structures from the last level's vertex of least degree, while they grow deeper.
fn pseudo_peripheral(graph: &Regions, seed: u32) -> u32 {
    let mut root = seed;
    let (mut depth, mut last) = levels(graph, root);
    loop {
        let candidate = *last
            .iter()
            .min_by_key(|&&w| (graph.range(w as usize).len(), w))
            .expect("the last level is not empty");
        let (d, l) = levels(graph, candidate);
        if d <= depth {
            return root;
        }
        (root, depth, last) = (candidate, d, l);
    }
}

/// The depth of the breadth-first level structure from `root` and its last level.
fn levels(graph: &Regions, root: u32) -> (usize, Vec<u32>) {
    let mut level = vec![usize::MAX; graph.len()];
    level[root as usize] = 0;
    let mut queue = VecDeque::from([root]);
    let mut depth = 0;
    let mut last = vec![root];
    while let Some(v) = queue.pop_front() {
        let l = level[v as usize];
        for w in neighbours(graph, v) {
            if level[w as usize] == usize::MAX {
                level[w as usize] = l + 1;
                if l + 1 > depth {
                    depth = l + 1;
                    last.clear();
                }
                last.push(w);
                queue.push_back(w);
            }
        }
    }
    (depth, last)
}

/// The bandwidth of a tet mesh: the largest index difference between two vertices of one
/// tet (what RCM makes small).
pub fn bandwidth(tets: &[[u32; 4]]) -> u32 {
    tets.iter()
        .map(|t| t.iter().max().unwrap() - t.iter().min().unwrap())
        .max()
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A structured n×n×n block of Kuhn-split cubes (6 tets each).
    fn block(n: u32) -> (usize, Vec<[u32; 4]>) {
        let id = |i: u32, j: u32, k: u32| (i * (n + 1) + j) * (n + 1) + k;
        let mut tets = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let c = |d: u32| id(i + (d & 1), j + (d >> 1 & 1), k + (d >> 2));
                    for path in [[1, 3], [1, 5], [2, 3], [2, 6], [4, 5], [4, 6]] {
                        tets.push([c(0), c(path[0]), c(path[1]), c(7)]);
                    }
                }
            }
        }
        (((n + 1) * (n + 1) * (n + 1)) as usize, tets)
    }

    fn shuffled(n: usize, tets: &[[u32; 4]], seed: u64) -> Vec<[u32; 4]> {
        Permutation::scrambled(n, seed).renumber(tets)
    }

    #[test]
    fn the_order_is_a_bijection_and_its_inverse_undoes_it() {
        let (n, tets) = block(4);
        let p = reverse_cuthill_mckee(n, &shuffled(n, &tets, 7)).unwrap();
        let mut seen = p.user_of_internal.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..n as u32).collect::<Vec<_>>());
        let values: Vec<u32> = (0..n as u32).map(|u| u * 3 + 1).collect();
        assert_eq!(p.to_user(&p.to_internal(&values)), values);
        for u in 0..n {
            assert_eq!(p.user_of_internal[p.internal_of_user[u] as usize] as usize, u);
        }
    }

    #[test]
    fn from_order_refuses_what_is_not_a_permutation() {
        assert!(Permutation::from_order(vec![0, 0, 1]).is_none());
        assert!(Permutation::from_order(vec![0, 3, 1]).is_none());
        assert!(Permutation::from_order(vec![2, 0, 1]).is_some());
    }

    #[test]
    fn the_bandwidth_of_a_shuffled_block_falls_to_near_its_structured_one() {
        let (n, tets) = block(6);
        let given = bandwidth(&tets);
        for seed in [1, 2, 3] {
            let mixed = shuffled(n, &tets, seed);
            let p = reverse_cuthill_mckee(n, &mixed).unwrap();
            let ordered = bandwidth(&p.renumber(&mixed));
            assert!(ordered <= bandwidth(&mixed), "{ordered} > {}", bandwidth(&mixed));
            // The lexicographic numbering's bandwidth (n+1)² + (n+1) + 1 = 57 is what a good
            // order reaches on a cube; RCM's level sets are diagonal planes, at most about
            // twice as wide. 2× bounds that while a shuffle's (about n_vertices) fails it.
            assert!(ordered <= 2 * given, "RCM bandwidth {ordered}, structured {given}");
        }
    }

    #[test]
    fn the_order_depends_on_the_mesh_only() {
        let (n, tets) = block(5);
        let mixed = shuffled(n, &tets, 11);
        assert_eq!(
            reverse_cuthill_mckee(n, &mixed).unwrap(),
            reverse_cuthill_mckee(n, &mixed).unwrap()
        );
    }

    #[test]
    fn separate_pieces_are_each_ordered_whole() {
        let (n, tets) = block(2);
        let mut two = tets.clone();
        two.extend(tets.iter().map(|t| t.map(|v| v + n as u32)));
        let p = reverse_cuthill_mckee(2 * n, &two).unwrap();
        // Each piece occupies one contiguous range of internal indices.
        let piece = |i: usize| p.user_of_internal[i] as usize / n;
        assert!((1..2 * n).filter(|&i| piece(i) != piece(i - 1)).count() == 1);
    }

    #[test]
    fn a_vertex_in_no_tet_is_refused_as_the_solver_refuses_it() {
        assert!(reverse_cuthill_mckee(5, &[[0, 1, 2, 3]]).is_err());
    }
}
