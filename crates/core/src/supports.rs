//! Supports: what holds a heart in the body (docs/algorithm.md, "Supports").
//!
//! - The pericardium: sliding vertices (the epicardium) are pulled towards the closest point
//!   of a rest surface (the rest epicardium), so they slide along it instead of floating.
//! - Anchors: vertices pulled towards their rest positions (venous inlets, great vessels).
//! - Placement, before both: the anchors that place the heart (the apex) move the whole goal
//!   rigidly to put their centroid at rest, turned to align the other anchors; a rigid
//!   motion changes no region's fit and keeps the goal within its extent of the rest place.
//!
//! The two blends act on the goal positions as g ← g + k (p − g), p in a bounded set (the
//! rest surface, a rest point) and k ∈ [0, 1] a stiffness per frame, like the shape-matching
//! α: a convex blend towards a bounded set never moves a goal further from it, so the update
//! stays unconditionally stable; velocities follow from the positions (eq. 8), no penalty
//! forces. Set up once from the rest shape; each frame is a gather (one projection per sliding
//! vertex, in parallel) and a sequential write-back, so results are bit-identical for any
//! thread count; no allocation per frame.
//!
//! The closest point is searched near each sliding vertex: the surface vertex nearest to it
//! is tracked from frame to frame (a walk to ever closer neighbours, which ends because the
//! distance falls strictly), and the closest point is taken over the triangles around it.

use crate::error::{input, CoreError};
use crate::linalg::{add, cross, dot, mat_vec, norm, scale, sub, Vec3, IDENTITY};
use crate::momentum::{fixes_a_turn, inertia};
use crate::parallel::Pool;
use crate::rotation::nearest_rotation;

/// Triangles with area ≤ this · (longest edge)² are degenerate (no closest point direction).
const DEGENERATE_TRIANGLE: f64 = 1e-12;

/// The supports of a mesh, as given (indices into the mesh's vertices).
#[derive(Debug, Clone, Copy)]
pub struct SupportSpec<'a> {
    /// The rest pericardial surface: triangles of mesh vertices, at their rest positions.
    pub surface: &'a [[u32; 3]],
    /// Vertices that slide on the surface (each must be a vertex of it).
    pub sliding: &'a [u32],
    /// k of each sliding vertex's blend, in [0, 1] per frame (one per sliding vertex).
    pub sliding_stiffness: &'a [f64],
    /// Vertices held to their rest positions (disjoint from `sliding`).
    pub anchored: &'a [u32],
    /// k of the anchor blend, in [0, 1] per frame.
    pub anchor_stiffness: f64,
    /// Anchored vertices that place the heart: before the blends, the whole goal is moved
    /// rigidly so that their centroid is at its rest place, turned about it to best align
    /// the other anchors with their rest offsets (empty: no placement).
    pub placing: &'a [u32],
}

/// What the supports did to the goal in the last frame (lengths in mm).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SupportReport {
    pub sliding: usize,
    pub anchored: usize,
    /// Mean and largest |k (P(g) − g)| over the sliding vertices: the normal correction.
    pub mean_sliding_correction: f64,
    pub max_sliding_correction: f64,
    /// Mean and largest |k (x0 − g)| over the anchored vertices.
    pub mean_anchor_correction: f64,
    pub max_anchor_correction: f64,
    /// |t| of the placement (the translation of the placing centroid) and its angle (rad).
    pub placement: f64,
    pub placement_angle: f64,
}

/// A triangle surface at rest, with the adjacency the closest-point search walks on.
struct Surface {
    /// Mesh index of each surface vertex (sorted), and its rest position.
    vertices: Vec<u32>,
    rest: Vec<Vec3>,
    /// The triangles, prepared for closest-point queries.
    triangles: Vec<Triangle>,
    /// Triangles around each surface vertex (CSR).
    fan_offsets: Vec<usize>,
    fans: Vec<u32>,
    /// Surface neighbours of each surface vertex (CSR, sorted).
    neighbour_offsets: Vec<usize>,
    neighbours: Vec<u32>,
}

impl Surface {
    fn new(rest: &[Vec3], triangles: &[[u32; 3]]) -> Result<Self, CoreError> {
        let n = rest.len();
        for (t, tri) in triangles.iter().enumerate() {
            if let Some(&v) = tri.iter().find(|&&v| v as usize >= n) {
                return input(format!(
                    "pericardial surface triangle {t} references vertex {v}, but there are {n} vertices"
                ));
            }
            let [a, b, c] = tri.map(|v| rest[v as usize]);
            let area2 = norm(cross(sub(b, a), sub(c, a)));
            let longest = [sub(b, a), sub(c, b), sub(a, c)]
                .map(|e| dot(e, e))
                .into_iter()
                .fold(0.0, f64::max);
            let regular = area2 > 2.0 * DEGENERATE_TRIANGLE * longest;
            if !regular {
                return input(format!(
                    "pericardial surface triangle {t} ({tri:?}) is degenerate (zero area)"
                ));
            }
        }
        let mut vertices: Vec<u32> = triangles.iter().flatten().copied().collect();
        vertices.sort_unstable();
        vertices.dedup();
        let local = |v: u32| vertices.binary_search(&v).expect("a surface vertex") as u32;
        let local_triangles: Vec<[u32; 3]> = triangles.iter().map(|t| t.map(local)).collect();
        let triangles = local_triangles.as_slice();
        let m = vertices.len();
        let (fan_offsets, fans) = csr(
            m,
            triangles
                .iter()
                .enumerate()
                .flat_map(|(t, tri)| tri.map(|v| (v, t as u32))),
        );
        let edges = triangles
            .iter()
            .flat_map(|&[a, b, c]| [(a, b), (b, a), (b, c), (c, b), (c, a), (a, c)]);
        let (neighbour_offsets, neighbours) = csr(m, edges);
        let prepared = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| rest[vertices[v as usize] as usize]);
                Triangle::new(a, b, c)
            })
            .collect();
        Ok(Surface {
            rest: vertices.iter().map(|&v| rest[v as usize]).collect(),
            vertices,
            triangles: prepared,
            fan_offsets,
            fans,
            neighbour_offsets,
            neighbours,
        })
    }

    fn local(&self, v: u32) -> Option<u32> {
        self.vertices.binary_search(&v).ok().map(|k| k as u32)
    }

    /// From `start`, steps to the closest neighbour while one is strictly closer to p.
    fn nearest_vertex(&self, start: u32, p: Vec3) -> u32 {
        let distance = |v: u32| {
            let d = sub(self.rest[v as usize], p);
            dot(d, d)
        };
        let (mut at, mut best) = (start, distance(start));
        loop {
            let range = self.neighbour_offsets[at as usize]..self.neighbour_offsets[at as usize + 1];
            let mut next = at;
            for &k in &self.neighbours[range] {
                let d = distance(k);
                if d < best {
                    (next, best) = (k, d);
                }
            }
            if next == at {
                return at;
            }
            at = next;
        }
    }

    /// The closest point to p on the triangles around surface vertex `v` (first of ties).
    fn closest_on_fan(&self, v: u32, p: Vec3) -> Vec3 {
        let range = self.fan_offsets[v as usize]..self.fan_offsets[v as usize + 1];
        let mut best = (f64::INFINITY, self.rest[v as usize]);
        for &t in &self.fans[range] {
            let q = self.triangles[t as usize].closest(p);
            let d = sub(q, p);
            if dot(d, d) < best.0 {
                best = (dot(d, d), q);
            }
        }
        best.1
    }
}

/// CSR of (row, value) pairs over `rows` rows, values sorted and deduplicated per row.
fn csr(rows: usize, pairs: impl Iterator<Item = (u32, u32)>) -> (Vec<usize>, Vec<u32>) {
    let mut pairs: Vec<(u32, u32)> = pairs.collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut offsets = vec![0usize; rows + 1];
    for &(r, _) in &pairs {
        offsets[r as usize + 1] += 1;
    }
    for r in 0..rows {
        offsets[r + 1] += offsets[r];
    }
    (offsets, pairs.into_iter().map(|(_, v)| v).collect())
}

/// A rest triangle prepared for closest-point queries: corner a, edges ab and ac, and the dual
/// vectors that give the barycentric coordinates of a point's projection onto its plane.
#[derive(Clone, Copy)]
pub struct Triangle {
    a: Vec3,
    ab: Vec3,
    ac: Vec3,
    /// p − a = s ab + t ac + h n with s = (p − a)·dual_s, t = (p − a)·dual_t.
    dual_s: Vec3,
    dual_t: Vec3,
}

impl Triangle {
    pub fn new(a: Vec3, b: Vec3, c: Vec3) -> Self {
        let (ab, ac) = (sub(b, a), sub(c, a));
        let n = cross(ab, ac);
        let inv = 1.0 / dot(n, n);
        Triangle {
            a,
            ab,
            ac,
            dual_s: scale(cross(ac, n), inv),
            dual_t: scale(cross(n, ab), inv),
        }
    }

    /// The point of the triangle closest to p: the projection onto its plane where that falls
    /// inside, else the closest point of an edge whose side the projection lies beyond (the
    /// triangle is convex, so the closest point is on such an edge).
    pub fn closest(&self, p: Vec3) -> Vec3 {
        let ap = sub(p, self.a);
        let (s, t) = (dot(ap, self.dual_s), dot(ap, self.dual_t));
        if s >= 0.0 && t >= 0.0 && s + t <= 1.0 {
            return add(self.a, add(scale(self.ab, s), scale(self.ac, t)));
        }
        let b = add(self.a, self.ab);
        let c = add(self.a, self.ac);
        let edges = [(t < 0.0, self.a, b), (s < 0.0, self.a, c), (s + t > 1.0, b, c)];
        let mut best = (f64::INFINITY, self.a);
        for (beyond, u, v) in edges {
            if beyond {
                let q = closest_point_on_segment(p, u, v);
                let d = sub(q, p);
                if dot(d, d) < best.0 {
                    best = (dot(d, d), q);
                }
            }
        }
        best.1
    }
}

fn closest_point_on_segment(p: Vec3, a: Vec3, b: Vec3) -> Vec3 {
    let ab = sub(b, a);
    let t = (dot(sub(p, a), ab) / dot(ab, ab)).clamp(0.0, 1.0);
    add(a, scale(ab, t))
}

/// One sliding vertex's projection this frame.
#[derive(Clone, Copy, Default)]
struct Projection {
    target: Vec3,
    home: u32,
}

/// The supports of a solver (see the module docs).
pub(crate) struct Supports {
    surface: Surface,
    sliding: Vec<u32>,
    sliding_stiffness: Vec<f64>,
    anchored: Vec<u32>,
    anchor_rest: Vec<Vec3>,
    anchor_stiffness: f64,
    placing: Vec<u32>,
    /// Rest centroid of the placing vertices, and the anchors that orient the heart about it
    /// (the others, where they fix a turn about it; none: no turn).
    placing_rest: Vec3,
    orienting: Vec<u32>,
    orienting_offsets: Vec<Vec3>,
    /// Per mesh vertex: sliding or anchored (the volume correction leaves these alone).
    held: Vec<bool>,
    /// The tracked nearest surface vertex of each sliding vertex, and its rest value.
    home: Vec<u32>,
    start_home: Vec<u32>,
    /// This frame's projections and report, committed with the step.
    projections: Vec<Projection>,
    pending: SupportReport,
    report: SupportReport,
}

impl Supports {
    pub(crate) fn new(rest: &[Vec3], spec: &SupportSpec<'_>) -> Result<Self, CoreError> {
        let n = rest.len();
        if spec.sliding_stiffness.len() != spec.sliding.len() {
            return input(format!(
                "pericardium stiffness has {} values, expected one per sliding vertex ({})",
                spec.sliding_stiffness.len(),
                spec.sliding.len()
            ));
        }
        for (s, &k) in spec.sliding_stiffness.iter().enumerate() {
            check_stiffness(&format!("pericardium (sliding vertex {})", spec.sliding[s]), k)?;
        }
        check_stiffness("anchor", spec.anchor_stiffness)?;
        let surface = Surface::new(rest, spec.surface)?;
        let mut held = vec![false; n];
        for (name, list) in [("sliding", spec.sliding), ("anchored", spec.anchored)] {
            for &v in list {
                if v as usize >= n {
                    return input(format!("{name} vertex {v} does not exist (the mesh has {n})"));
                }
                if held[v as usize] {
                    return input(format!(
                        "vertex {v} is listed twice among the sliding and anchored vertices"
                    ));
                }
                held[v as usize] = true;
            }
        }
        if let Some(&v) = spec.placing.iter().find(|&&v| !spec.anchored.contains(&v)) {
            return input(format!(
                "placing vertex {v} is not anchored (placing vertices are a subset of the anchors)"
            ));
        }
        let placing_rest = centroid(rest, spec.placing);
        let orienting = orienting_anchors(rest, spec, placing_rest);
        let start_home = spec
            .sliding
            .iter()
            .map(|&v| {
                surface.local(v).ok_or_else(|| {
                    CoreError::Input(format!("sliding vertex {v} is not a vertex of the pericardial surface"))
                })
            })
            .collect::<Result<Vec<u32>, CoreError>>()?;
        Ok(Supports {
            surface,
            sliding: spec.sliding.to_vec(),
            sliding_stiffness: spec.sliding_stiffness.to_vec(),
            anchor_rest: spec.anchored.iter().map(|&v| rest[v as usize]).collect(),
            anchored: spec.anchored.to_vec(),
            anchor_stiffness: spec.anchor_stiffness,
            placing: spec.placing.to_vec(),
            placing_rest,
            orienting_offsets: orienting.iter().map(|&v| sub(rest[v as usize], placing_rest)).collect(),
            orienting,
            held,
            home: start_home.clone(),
            projections: vec![Projection::default(); spec.sliding.len()],
            start_home,
            pending: SupportReport::default(),
            report: SupportReport::default(),
        })
    }

    pub(crate) fn is_held(&self, vertex: usize) -> bool {
        self.held[vertex]
    }

    /// The goal blend: sliding goals towards the rest surface, anchored ones towards rest.
    pub(crate) fn apply(&mut self, goal: &mut [Vec3], pool: &Pool) {
        let (placement, placement_angle) = self.place(goal);
        let (surface, sliding, home) = (&self.surface, &self.sliding, &self.home);
        let shared: &[Vec3] = goal;
        pool.for_chunks(&mut self.projections, |first, out| {
            for (k, p) in out.iter_mut().enumerate() {
                let s = first + k;
                let g = shared[sliding[s] as usize];
                let near = surface.nearest_vertex(home[s], g);
                *p = Projection {
                    target: surface.closest_on_fan(near, g),
                    home: near,
                };
            }
        });
        let mut report = SupportReport {
            sliding: self.sliding.len(),
            anchored: self.anchored.len(),
            placement,
            placement_angle,
            ..SupportReport::default()
        };
        let slides = self
            .projections
            .iter()
            .zip(&self.sliding_stiffness)
            .map(|(p, &k)| (p.target, k));
        let (mean, max) = blend(goal, &self.sliding, slides);
        (report.mean_sliding_correction, report.max_sliding_correction) = (mean, max);
        let anchors = self.anchor_rest.iter().map(|&x| (x, self.anchor_stiffness));
        let (mean, max) = blend(goal, &self.anchored, anchors);
        (report.mean_anchor_correction, report.max_anchor_correction) = (mean, max);
        self.pending = report;
    }

    /// Moves the whole goal rigidly: the placing vertices' centroid to rest, turned about it to
    /// best align the orienting anchors. Shape matching keeps the heart's centre of mass, so
    /// without it a held apex would only stretch the regions around it while the rest of the
    /// heart stays where its momentum keeps it (docs/algorithm.md, "Supports"). A rigid
    /// motion changes no region's fit, and it puts the goal within its own extent of the rest
    /// placement. Returns the translation's length and the turn's angle (rad).
    fn place(&self, goal: &mut [Vec3]) -> (f64, f64) {
        if self.placing.is_empty() {
            return (0.0, 0.0);
        }
        let pivot = centroid(goal, &self.placing);
        // R = argmin Σ |R (g_i − pivot) − (x0_i − x0_pivot)|² over the orienting anchors.
        let mut moment = [[0.0; 3]; 3];
        for (&v, q) in self.orienting.iter().zip(&self.orienting_offsets) {
            let a = sub(goal[v as usize], pivot);
            for (row, &qr) in moment.iter_mut().zip(q) {
                for (m, &ac) in row.iter_mut().zip(&a) {
                    *m += qr * ac;
                }
            }
        }
        let turn = if self.orienting.is_empty() {
            IDENTITY
        } else {
            nearest_rotation(&moment)
        };
        for g in goal.iter_mut() {
            *g = add(self.placing_rest, mat_vec(&turn, sub(*g, pivot)));
        }
        let cos = ((turn[0][0] + turn[1][1] + turn[2][2] - 1.0) / 2.0).clamp(-1.0, 1.0);
        (norm(sub(self.placing_rest, pivot)), cos.acos())
    }

    /// Keeps this frame's tracking and report (the step succeeded).
    pub(crate) fn commit(&mut self) {
        for (h, p) in self.home.iter_mut().zip(&self.projections) {
            *h = p.home;
        }
        self.report = self.pending;
    }

    /// Restarts the nearest-vertex tracking from the rest shape (after a new state is set).
    pub(crate) fn reset_tracking(&mut self) {
        self.home.copy_from_slice(&self.start_home);
    }

    pub(crate) fn report(&self) -> SupportReport {
        self.report
    }

    pub(crate) fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let s = &self.surface;
        let indices = s.vertices.len() + s.fans.len() + s.neighbours.len();
        let offsets = s.fan_offsets.len() + s.neighbour_offsets.len();
        let per_sliding = 3 * size_of::<u32>() + size_of::<f64>() + size_of::<Projection>();
        (indices + 2 * self.sliding.len()) * size_of::<u32>()
            + offsets * size_of::<usize>()
            + (s.rest.len() + self.anchor_rest.len()) * size_of::<Vec3>()
            + s.triangles.len() * size_of::<Triangle>()
            + self.sliding.len() * per_sliding
            + self.anchored.len() * size_of::<u32>()
            + self.held.len()
    }
}

/// The anchors that are not placing ones, where they fix a turn about the pivot (they do not
/// all lie on one line through it: the singular-inertia test of the momentum projection).
fn orienting_anchors(rest: &[Vec3], spec: &SupportSpec<'_>, pivot: Vec3) -> Vec<u32> {
    if spec.placing.is_empty() {
        return Vec::new();
    }
    let others: Vec<u32> = spec
        .anchored
        .iter()
        .copied()
        .filter(|v| !spec.placing.contains(v))
        .collect();
    let offsets = others.iter().map(|&v| (sub(rest[v as usize], pivot), 1.0));
    if fixes_a_turn(&inertia(offsets)) {
        others
    } else {
        Vec::new()
    }
}

/// The mean of the listed points (the origin for none).
fn centroid(points: &[Vec3], vertices: &[u32]) -> Vec3 {
    let mut sum = [0.0; 3];
    for &v in vertices {
        sum = add(sum, points[v as usize]);
    }
    scale(sum, 1.0 / vertices.len().max(1) as f64)
}

/// g_v ← g_v + k (target − g_v) for each listed vertex and its (target, k), in order; the mean
/// and largest length of the change (0 for none).
fn blend(goal: &mut [Vec3], vertices: &[u32], targets: impl Iterator<Item = (Vec3, f64)>) -> (f64, f64) {
    let (mut sum, mut max) = (0.0, 0.0);
    for (&v, (target, k)) in vertices.iter().zip(targets) {
        let g = &mut goal[v as usize];
        let change = scale(sub(target, *g), k);
        *g = add(*g, change);
        let length = norm(change);
        sum += length;
        max = f64::max(max, length);
    }
    let mean = if vertices.is_empty() {
        0.0
    } else {
        sum / vertices.len() as f64
    };
    (mean, max)
}

fn check_stiffness(name: &str, k: f64) -> Result<(), CoreError> {
    if !(0.0..=1.0).contains(&k) {
        return input(format!(
            "{name} stiffness must be in [0, 1] (the fraction of the way to the support taken per frame), got {k}"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square in z = 0 as two triangles, and a tent vertex above its centre.
    fn square() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, 0.5, 2.0],
        ];
        (p, vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn closest_point_on_a_triangle_in_every_region() {
        let (a, b, c) = ([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]);
        let cases = [
            ([0.5, 0.5, 3.0], [0.5, 0.5, 0.0]),   // above the inside: the plane projection
            ([-1.0, -1.0, 1.0], [0.0, 0.0, 0.0]), // beyond a corner
            ([1.0, -2.0, 0.5], [1.0, 0.0, 0.0]),  // beyond an edge
            ([2.0, 2.0, -1.0], [1.0, 1.0, 0.0]),  // beyond the hypotenuse
            ([5.0, -1.0, 0.0], [2.0, 0.0, 0.0]),  // beyond the corner b
        ];
        let triangle = Triangle::new(a, b, c);
        for (p, expected) in cases {
            let q = triangle.closest(p);
            assert!(norm(sub(q, expected)) < 1e-15, "{p:?}: {q:?}");
        }
    }

    #[test]
    fn only_the_edges_beyond_the_projection_need_checking() {
        // Against the closest of all three edges and the inside projection, on generic
        // triangles and points (a fixed pseudo-random sequence).
        let mut seed = 0x2545_f491_u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % 20_000) as f64 / 1000.0 - 10.0
        };
        for _ in 0..2000 {
            let [a, b, c, p]: [Vec3; 4] = std::array::from_fn(|_| [next(), next(), next()]);
            let triangle = Triangle::new(a, b, c);
            let got = triangle.closest(p);
            let mut best = f64::INFINITY;
            for (u, v) in [(a, b), (b, c), (c, a)] {
                best = best.min(norm(sub(closest_point_on_segment(p, u, v), p)));
            }
            let d = norm(sub(got, p));
            // Round-off of coordinates ≤ 10: ~1e-14.
            assert!(d <= best + 1e-12, "{p:?} on {a:?} {b:?} {c:?}: {d} > {best}");
        }
    }

    #[test]
    fn sliding_goals_land_on_the_surface_and_anchors_on_rest() {
        let (rest, tris) = square();
        let spec = SupportSpec {
            surface: &tris,
            sliding: &[0, 1, 2],
            sliding_stiffness: &[1.0; 3],
            anchored: &[4],
            anchor_stiffness: 0.5,
            placing: &[],
        };
        let mut s = Supports::new(&rest, &spec).unwrap();
        let mut goal = vec![
            [0.2, 0.1, 0.7],
            [1.5, 0.4, -0.3],
            [0.9, 0.8, 0.05],
            [0.0, 1.0, 0.0],
            [0.5, 0.5, 4.0],
        ];
        s.apply(&mut goal, &Pool::new(1).unwrap());
        s.commit();
        assert_eq!(goal[0], [0.2, 0.1, 0.0]);
        assert_eq!(goal[1], [1.0, 0.4, 0.0]); // beyond the edge x = 1: onto the edge
        assert_eq!(goal[2], [0.9, 0.8, 0.0]);
        assert_eq!(goal[4], [0.5, 0.5, 3.0]); // half-way back to rest
        let r = s.report();
        assert_eq!((r.sliding, r.anchored), (3, 1));
        assert!((r.max_sliding_correction - 0.7).abs() < 1e-15 && (r.max_anchor_correction - 1.0).abs() < 1e-15);
    }

    /// The tent: the square's corners and the apex above them; 4 places, 0 to 3 orient.
    fn placed_tent(orienting: &[u32]) -> (Vec<Vec3>, Supports) {
        let (rest, _) = square();
        let mut anchored = orienting.to_vec();
        anchored.push(4);
        let spec = SupportSpec {
            surface: &[],
            sliding: &[],
            sliding_stiffness: &[],
            anchored: &anchored,
            anchor_stiffness: 0.0,
            placing: &[4],
        };
        let s = Supports::new(&rest, &spec).unwrap();
        (rest, s)
    }

    #[test]
    fn placement_takes_a_rigidly_moved_goal_back_to_rest() {
        let (rest, mut s) = placed_tent(&[0, 1, 2, 3]);
        let (sin, cos) = 0.7f64.sin_cos();
        let moved: Vec<Vec3> = rest
            .iter()
            .map(|p| [cos * p[0] - sin * p[2] + 3.0, p[1] - 2.0, sin * p[0] + cos * p[2] + 0.5])
            .collect();
        let mut goal = moved.clone();
        s.apply(&mut goal, &Pool::new(1).unwrap());
        for (g, x) in goal.iter().zip(&rest) {
            assert!(norm(sub(*g, *x)) < 1e-14, "{g:?} vs {x:?}"); // round-off of coordinates ~4
        }
        assert!((s.pending.placement_angle - 0.7).abs() < 1e-14);
    }

    #[test]
    fn placement_keeps_the_shape_and_turns_only_with_spread_anchors() {
        // One orienting corner leaves a turn free: only the translation is made. Four corners
        // (a plane off the apex) turn a deformed goal, keeping every distance (rigid).
        let (rest, mut s) = placed_tent(&[0]);
        let mut goal = rest.clone();
        goal[0] = [0.3, -0.4, 0.2];
        for g in goal.iter_mut() {
            *g = add(*g, [1.0, 2.0, 3.0]);
        }
        let before = goal.clone();
        s.apply(&mut goal, &Pool::new(1).unwrap());
        assert_eq!(goal[4], rest[4]);
        for (g, b) in goal.iter().zip(&before) {
            assert!(norm(sub(sub(*b, *g), [1.0, 2.0, 3.0])) < 1e-15);
        }
        assert_eq!(s.pending.placement_angle, 0.0);
        let (_, mut turned) = placed_tent(&[0, 1, 2, 3]);
        let mut goal = before.clone();
        turned.apply(&mut goal, &Pool::new(1).unwrap());
        for i in 0..5 {
            for j in 0..5 {
                let (d, d0) = (norm(sub(goal[i], goal[j])), norm(sub(before[i], before[j])));
                assert!((d - d0).abs() < 1e-14, "distance {i}-{j}: {d} vs {d0}");
            }
        }
    }

    #[test]
    fn placing_vertices_must_be_anchored() {
        let (rest, _) = square();
        let spec = SupportSpec {
            surface: &[],
            sliding: &[],
            sliding_stiffness: &[],
            anchored: &[1],
            anchor_stiffness: 1.0,
            placing: &[4],
        };
        let e = Supports::new(&rest, &spec).err().unwrap().to_string();
        assert!(e.contains("placing vertex 4 is not anchored"), "{e}");
    }

    #[test]
    fn a_softer_pericardium_takes_part_of_the_way() {
        let (rest, tris) = square();
        let spec = SupportSpec {
            surface: &tris,
            sliding: &[3],
            sliding_stiffness: &[0.25],
            anchored: &[],
            anchor_stiffness: 1.0,
            placing: &[],
        };
        let mut s = Supports::new(&rest, &spec).unwrap();
        let mut goal = rest.clone();
        goal[3] = [0.1, 0.9, 1.0];
        s.apply(&mut goal, &Pool::new(1).unwrap());
        assert_eq!(goal[3], [0.1, 0.9, 0.75]);
    }

    #[test]
    fn tracking_walks_to_the_nearest_vertex() {
        // A strip of 10 squares along x: a goal far along it is found by the walk.
        let rest: Vec<Vec3> = (0..11)
            .flat_map(|i| [[i as f64, 0.0, 0.0], [i as f64, 1.0, 0.0]])
            .collect();
        let tris: Vec<[u32; 3]> = (0..10u32)
            .flat_map(|i| [[2 * i, 2 * i + 2, 2 * i + 3], [2 * i, 2 * i + 3, 2 * i + 1]])
            .collect();
        let surface = Surface::new(&rest, &tris).unwrap();
        let start = surface.local(0).unwrap();
        let near = surface.nearest_vertex(start, [8.2, 0.9, 0.3]);
        assert_eq!(surface.vertices[near as usize], 17); // (8, 1)
        let q = surface.closest_on_fan(near, [8.2, 0.9, 0.3]);
        assert!(norm(sub(q, [8.2, 0.9, 0.0])) < 1e-15);
    }

    #[test]
    fn bad_supports_are_refused_with_a_reason() {
        let (rest, tris) = square();
        let make = |sliding: &[u32], anchored: &[u32], k: f64, tris: &[[u32; 3]]| {
            Supports::new(
                &rest,
                &SupportSpec {
                    surface: tris,
                    sliding,
                    sliding_stiffness: &vec![k; sliding.len()],
                    anchored,
                    anchor_stiffness: 1.0,
                    placing: &[],
                },
            )
            .err()
            .unwrap()
            .to_string()
        };
        assert!(make(&[0], &[], 1.5, &tris).contains("(sliding vertex 0) stiffness must be in [0, 1]"));
        assert!(make(&[0], &[], f64::NAN, &tris).contains("stiffness"));
        assert!(make(&[4], &[], 1.0, &tris).contains("not a vertex of the pericardial surface"));
        assert!(make(&[0], &[0], 1.0, &tris).contains("listed twice"));
        assert!(make(&[9], &[], 1.0, &tris).contains("does not exist"));
        let one_short = SupportSpec {
            surface: &tris,
            sliding: &[0, 1],
            sliding_stiffness: &[1.0],
            anchored: &[],
            anchor_stiffness: 1.0,
            placing: &[],
        };
        let e = Supports::new(&rest, &one_short).err().unwrap().to_string();
        assert!(e.contains("1 values, expected one per sliding vertex (2)"), "{e}");
        assert!(make(&[0], &[], 1.0, &[[0, 1, 7]]).contains("references vertex 7"));
        assert!(make(&[0], &[], 1.0, &[[0, 1, 1]]).contains("degenerate"));
    }
}
