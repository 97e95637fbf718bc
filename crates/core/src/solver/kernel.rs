//! The M shape-matching iterations of a frame (eq. 3–7), generic over the float type `F` of
//! their storage and per-pair arithmetic (docs/decisions.md, "f32 path"), and compiled once
//! per instruction-set level (`Isa`). A region's gather and a vertex's blend work on whole
//! points (`Point`, four entries in SIMD registers); the rotations and fits of a group of
//! regions run in lanes, one region per lane.

use super::gather::region_moments;
use super::{blend_weights, rest_centres, Setup};
use crate::contraction::{fiber_scaling, orthotropic_scalings};
use crate::lanes::{Lanes, Real};
#[cfg(test)]
use crate::linalg::Mat3;
use crate::linalg::Vec3;
use crate::parallel::Pool;
use crate::precision::{dispatch, dispatch_wide, homogeneous, point_of, point_to_f64, Float, Isa, Point};
use crate::quad::Quad;
use crate::regions::Regions;
use crate::rotation::nearest_rotations_lanes;

/// The result of one region's shape matching as an affine map of the rest positions:
/// g_i^r = R T (x0_i − c0_r) + c_r = L x0_i + o (eq. 6), in rows of four so that the blend
/// accumulates it with packed arithmetic.
#[derive(Clone, Copy)]
pub(super) struct RegionFit<F: Float> {
    /// Row a: L_a0, L_a1, L_a2, o_a.
    pub(super) rows: [Point<F>; 3],
    /// Top eigenvalue of the normalised Horn matrix, the warm start of the next fit.
    pub(super) eigenvalue: F,
}

impl<F: Float> RegionFit<F> {
    /// The fit of lane `l` of a group's L and o.
    #[inline(always)]
    fn of_lane<const W: usize>(
        linear: &[[Lanes<F, W>; 3]; 3],
        offset: &[Lanes<F, W>; 3],
        l: usize,
        eigenvalue: F,
    ) -> Self {
        let mut rows = [Point::<F>::splat(F::default()); 3];
        for (a, row) in rows.iter_mut().enumerate() {
            *row = Point::<F>::new([linear[a][0].0[l], linear[a][1].0[l], linear[a][2].0[l], offset[a].0[l]]);
        }
        RegionFit { rows, eigenvalue }
    }

    #[cfg(test)]
    pub(super) fn new(linear: &Mat3, offset: Vec3, eigenvalue: F) -> Self {
        let rows = std::array::from_fn(|a| {
            Point::<F>::new([
                F::of(linear[a][0]),
                F::of(linear[a][1]),
                F::of(linear[a][2]),
                F::of(offset[a]),
            ])
        });
        RegionFit { rows, eigenvalue }
    }

    #[cfg(test)]
    pub(super) fn linear(&self) -> Mat3 {
        std::array::from_fn(|a| std::array::from_fn(|b| self.rows[a].to_array()[b].to_f64()))
    }
}

impl<F: Float> Default for RegionFit<F> {
    fn default() -> Self {
        RegionFit {
            rows: [Point::<F>::splat(F::default()); 3],
            eigenvalue: F::splat(f64::NAN),
        }
    }
}

/// What the iterations read and write, in `F`.
pub(super) struct Kernel<F: Float> {
    /// x0, homogeneous (fourth entry 1), and c0_r = Σ w x0 / Σ w (fourth entry 0).
    pub(super) rest: Vec<Point<F>>,
    pub(super) rest_centre: Vec<Point<F>>,
    /// w_i^r per (region r, member i), CSR order of the regions.
    pub(super) weights: Vec<F>,
    /// w_i^r / Σ_r w_i^r per (vertex i, region r ∈ N_i), CSR order of N_i.
    pub(super) blend: Vec<F>,
    pub(super) fits: Vec<RegionFit<F>>,
    /// 1 / Σ_i w_i^r per region.
    inv_weight_sum: Vec<F>,
    /// (k, t, q) of T_r = k d dᵀ + t I + q n nᵀ per region for the current frame (q = 0
    /// without wall normals).
    pub(super) scalings: Vec<[F; 3]>,
    /// The shape y the next matching reads, and the blended goals it produces; after the
    /// iterations `goal` is free, the scratch of the steps that follow them.
    pub(super) shape: Vec<Point<F>>,
    pub(super) goal: Vec<Point<F>>,
}

impl<F: Float> Kernel<F> {
    /// The next fits start their rotations cold (no eigenvalue guess).
    pub(super) fn cold_start(&mut self) {
        self.fits.fill(RegionFit::default());
    }

    /// `weights` are w_i^r in the CSR order of the regions.
    pub(super) fn new(setup: &Setup, weights: &[f64]) -> Self {
        let n = setup.rest.len();
        let (inv_weight_sum, rest_centre) = rest_centres(&setup.regions, weights, &setup.rest);
        Kernel {
            rest: setup.rest.iter().map(|&x| homogeneous::<F>(x)).collect(),
            rest_centre: rest_centre.into_iter().map(point_of::<F>).collect(),
            weights: weights.iter().map(|&w| F::of(w)).collect(),
            blend: blend_weights(&setup.regions, weights).into_iter().map(F::of).collect(),
            fits: vec![RegionFit::default(); n],
            inv_weight_sum: inv_weight_sum.into_iter().map(F::of).collect(),
            scalings: vec![[F::of(0.0), F::of(1.0), F::of(0.0)]; n],
            shape: vec![Point::<F>::splat(F::default()); n],
            goal: vec![Point::<F>::splat(F::default()); n],
        }
    }

    pub(super) fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let n = self.rest.len();
        // rest, rest centres, shape, goal; fits; inverse weight sums and scalings; the region
        // and blend weights.
        n * (4 * size_of::<Point<F>>() + size_of::<RegionFit<F>>() + size_of::<[F; 4]>())
            + (self.weights.len() + self.blend.len()) * size_of::<F>()
    }

    /// `iterations` matchings and blends from `positions`; the goal g^M is written to `out`.
    pub(super) fn iterate(
        &mut self,
        setup: &Setup,
        positions: &[Vec3],
        iterations: usize,
        (pool, isa): (&Pool, Isa),
        out: &mut [Vec3],
    ) {
        for (y, &x) in self.shape.iter_mut().zip(positions) {
            *y = point_of::<F>(x);
        }
        for _ in 0..iterations {
            self.match_regions(setup, pool, isa);
            self.blend_goals(&setup.regions, pool, isa);
            std::mem::swap(&mut self.shape, &mut self.goal);
        }
        for (g, &y) in out.iter_mut().zip(&self.shape) {
            *g = point_to_f64::<F>(y);
        }
    }

    /// The buffer the iterations leave free until the next frame, for the steps after them.
    pub(super) fn scratch(&mut self) -> &mut [Point<F>] {
        &mut self.goal
    }

    /// One matching pass from `shape` on one thread, for the tests.
    #[cfg(test)]
    pub(super) fn match_regions_at(&mut self, setup: &Setup, isa: Isa) {
        self.match_regions(setup, &Pool::new(1).expect("one thread"), isa);
    }

    /// T_r = k d dᵀ + t I + q n nᵀ (eq. 2, or its orthotropic split with the transmural
    /// share β) as (k, t, q) per region; the nine entries are rebuilt inside the region loop,
    /// which is cheaper than keeping them in memory.
    pub(super) fn set_scalings(&mut self, contraction: &[f64], max_contraction: f64, share: f64) {
        for (ktq, &c) in self.scalings.iter_mut().zip(contraction) {
            let s = fiber_scaling(c, max_contraction);
            *ktq = orthotropic_scalings(s, share).map(F::of);
        }
    }

    /// Eq. 3–6 for every region, from the current `shape`, one group of regions at a time.
    fn match_regions(&mut self, setup: &Setup, pool: &Pool, isa: Isa) {
        let this = KernelView {
            fibers: &setup.fibers,
            normals: setup.wall.as_ref().map(|w| w.normals.as_slice()),
            regions: &setup.regions,
            weights: &self.weights,
            rest: &self.rest,
            rest_centre: &self.rest_centre,
            inv_weight_sum: &self.inv_weight_sum,
            scalings: &self.scalings,
            shape: &self.shape,
        };
        // CHUNK is a multiple of MAX_LANES, so every chunk starts at a group boundary.
        pool.for_chunks(&mut self.fits, |first, out| match_chunk::<F>(isa, this, first, out));
    }

    fn blend_goals(&mut self, regions: &Regions, pool: &Pool, isa: Isa) {
        let view = BlendView {
            regions,
            fits: &self.fits,
            blend: &self.blend,
            rest: &self.rest,
        };
        pool.for_chunks(&mut self.goal, |first, out| blend_chunk::<F>(isa, view, first, out));
    }
}

/// The parts of a kernel one matching pass reads.
struct KernelView<'a, F: Float> {
    fibers: &'a [Vec3],
    /// Wall normals ⊥ fibres, where the expansion is split (docs/algorithm.md).
    normals: Option<&'a [Vec3]>,
    regions: &'a Regions,
    weights: &'a [F],
    rest: &'a [Point<F>],
    rest_centre: &'a [Point<F>],
    inv_weight_sum: &'a [F],
    scalings: &'a [[F; 3]],
    shape: &'a [Point<F>],
}

impl<F: Float> Clone for KernelView<'_, F> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<F: Float> Copy for KernelView<'_, F> {}

/// The parts of a kernel one blend pass reads.
struct BlendView<'a, F: Float> {
    regions: &'a Regions,
    fits: &'a [RegionFit<F>],
    blend: &'a [F],
    rest: &'a [Point<F>],
}

impl<F: Float> Clone for BlendView<'_, F> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<F: Float> Copy for BlendView<'_, F> {}

dispatch_wide! {
    /// `match_chunk_body` at the level `isa`, in groups of that level's width.
    fn match_chunk => match_chunk_body(k: KernelView<'_, F>, first: usize, out: &mut [RegionFit<F>])
}

dispatch! {
    /// `blend_chunk_body` at the level `isa`.
    fn blend_chunk => blend_chunk_body(k: BlendView<'_, F>, first: usize, out: &mut [Point<F>])
}

/// The fits of the regions `first..first + out.len()` (whole groups of W regions), in `F`.
#[inline(always)]
fn match_chunk_body<F: Float, const W: usize, Q: Quad<Elem = F> + From<Point<F>>>(
    k: KernelView<'_, F>,
    first: usize,
    out: &mut [RegionFit<F>],
) {
    let splat = Lanes::<F, W>::splat;
    // Per-region arrays cut to the shape's length, and the weights to the members', so that
    // one bounds check covers each family.
    let n = k.shape.len();
    let (rest_centre, inv_weight_sum_of, scalings_of) = (&k.rest_centre[..n], &k.inv_weight_sum[..n], &k.scalings[..n]);
    let (fibers_of, weights) = (&k.fibers[..n], &k.weights[..k.regions.members.len()]);
    // Plain loops throughout: `from_fn` and `map` here were left as out-of-line calls.
    for (j, group) in out.chunks_mut(W).enumerate() {
        let (mut anchor, mut c0) = ([splat(0.0); 3], [splat(0.0); 3]);
        let (mut sum, mut m) = ([splat(0.0); 3], [[splat(0.0); 3]; 3]);
        let (mut fibers, mut normals, mut scalings) = ([[0.0; 3]; W], [[0.0; 3]; W], [[F::default(); 3]; W]);
        let (mut guesses, mut inv_weight_sum) = ([F::splat(f64::NAN); W], splat(0.0));
        for l in 0..W {
            // Lanes past the last region repeat it; their results are discarded.
            let r = (first + j * W + l).min(n - 1);
            let range = k.regions.range(r);
            let (y, x0) = (Q::from(k.shape[r]), Q::from(rest_centre[r]));
            let rows = region_moments::<F, Q>(
                &k.regions.members[range.clone()],
                &weights[range],
                k.shape,
                k.rest,
                y,
                x0,
            );
            let (y, x0) = (y.to_array(), x0.to_array());
            for a in 0..3 {
                let row = rows[a].to_array();
                (anchor[a].0[l], c0[a].0[l], sum[a].0[l]) = (y[a], x0[a], row[3]);
                for b in 0..3 {
                    m[a][b].0[l] = row[b];
                }
            }
            (fibers[l], scalings[l]) = (fibers_of[r], scalings_of[r]);
            if let Some(n) = k.normals {
                normals[l] = n[r];
            }
            inv_weight_sum.0[l] = inv_weight_sum_of[r];
            if let Some(fit) = group.get(l) {
                guesses[l] = fit.eigenvalue;
            }
        }
        let t = tensor_lanes::<F, W>(fibers, k.normals.map(|_| normals), scalings);
        let moment = lanes_mat_mul(&m, &t);
        let (rotations, eigenvalues) = nearest_rotations_lanes(&moment, guesses);
        // g_i^r = L x0_i + o with L = R T, o = c − L c0 (eq. 6), in `region_fit`'s order.
        let linear = lanes_mat_mul(&rotations, &t);
        let mut offset = [splat(0.0); 3];
        for a in 0..3 {
            let centre = anchor[a] + sum[a] * inv_weight_sum;
            offset[a] = centre - (linear[a][0] * c0[0] + linear[a][1] * c0[1] + linear[a][2] * c0[2]);
        }
        for (l, fit) in group.iter_mut().enumerate() {
            *fit = RegionFit::of_lane(&linear, &offset, l, eigenvalues[l]);
        }
    }
}

/// Eq. 7 for the vertices `first..first + out.len()`: every vertex gathers the goals of the
/// regions containing it. Σ_r b_r (L_r x0 + o_r) is taken as (Σ_r b_r L_r) x0 + Σ_r b_r o_r:
/// three packed multiply-adds of rows (L_a, o_a) per region instead of a matrix-vector
/// product each.
#[inline(always)]
fn blend_chunk_body<F: Float, Q: Quad<Elem = F> + From<Point<F>> + Into<Point<F>>>(
    k: BlendView<'_, F>,
    first: usize,
    out: &mut [Point<F>],
) {
    for (j, g) in out.iter_mut().enumerate() {
        let i = first + j;
        let range = k.regions.range(i);
        let mut acc = [Q::splat(F::default()); 3];
        for (&r, &b) in k.regions.members[range.clone()].iter().zip(&k.blend[range]) {
            let rows = &k.fits[r as usize].rows;
            for (x, &row) in acc.iter_mut().zip(rows) {
                *x = *x + Q::splat(b) * Q::from(row);
            }
        }
        // (L_a, o_a) · (x0, 1), the rest position being homogeneous.
        let x0 = k.rest[i].to_array();
        let mut goal = [F::default(); 4];
        for (a, row) in acc.iter().enumerate() {
            let [l0, l1, l2, o] = row.to_array();
            goal[a] = l0 * x0[0] + l1 * x0[1] + l2 * x0[2] + o * x0[3];
        }
        *g = Q::new(goal).into();
    }
}

/// `contraction_tensor` (or, with wall normals, `orthotropic_tensor`) of W regions in lanes
/// from their (k, t, q), with the same operations in the same order (in `F`, from d and n
/// rounded to `F`).
#[inline(always)]
pub(super) fn tensor_lanes<F: Float, const W: usize>(
    fibers: [Vec3; W],
    normals: Option<[Vec3; W]>,
    scalings: [[F; 3]; W],
) -> [[Lanes<F, W>; 3]; 3] {
    let zero = Lanes::<F, W>::splat(0.0);
    let (mut k, mut transverse, mut q, mut d, mut n) = (zero, zero, zero, [zero; 3], [zero; 3]);
    for l in 0..W {
        (k.0[l], transverse.0[l], q.0[l]) = (scalings[l][0], scalings[l][1], scalings[l][2]);
        for i in 0..3 {
            d[i].0[l] = F::of(fibers[l][i]);
            n[i].0[l] = F::of(normals.map_or(0.0, |n| n[l][i]));
        }
    }
    let mut t = [[zero; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = k * d[i] * d[j] + if i == j { transverse } else { zero };
        }
    }
    if normals.is_some() {
        for i in 0..3 {
            for j in 0..3 {
                t[i][j] = t[i][j] + q * n[i] * n[j];
            }
        }
    }
    t
}

/// C = A B for matrices in lanes, each entry summed in `mat_mul`'s order.
#[inline(always)]
fn lanes_mat_mul<T: Real>(a: &[[T; 3]; 3], b: &[[T; 3]; 3]) -> [[T; 3]; 3] {
    // Loops rather than nested `from_fn`, which the compiler left as out-of-line calls here.
    let mut c = [[T::splat(0.0); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}
