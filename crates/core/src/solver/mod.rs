//! The simulation state and one frame of the kinematic method (paper eq. 1–8 and the volume
//! correction); the contract is docs/algorithm.md.

#[cfg(test)]
use crate::contraction::contraction_tensor;
use crate::contraction::PAPER_TRANSMURAL_SHARE;
use crate::error::{input, CoreError};
#[cfg(test)]
use crate::lanes::LANES;
use crate::linalg::{add, dot, is_finite3, norm, scale, sub, tet_volume, Vec3};
#[cfg(test)]
use crate::linalg::{mat_mul, mat_vec, Mat3};
use crate::momentum::RigidFrame;
use crate::parallel::Pool;
use crate::precision::{point_of, point_to_f64, Float, Isa, Point, Precision};
use crate::regions::Regions;
#[cfg(test)]
use crate::rotation::nearest_rotation_warm;
use crate::supports::{SupportReport, SupportSpec, Supports};
use crate::volume::{correction_step, tissue_volume, Boundary};
use crate::weights::{region_weights, WeightModel};

mod gather;
mod kernel;
use kernel::Kernel;
#[cfg(test)]
use kernel::RegionFit;

/// Default velocity damping ζ: 1 removes the carried-over velocity each frame, so the shape
/// follows the contraction curve without ringing (see docs/decisions.md).
pub const DEFAULT_DAMPING: f64 = 1.0;

/// Per-frame parameters (units: s, mm/s²). The defaults are those of the Python package's
/// `cardiokin.params.SolverParams` (a test there keeps them equal).
#[derive(Debug, Clone, PartialEq)]
pub struct StepParams {
    /// A^mc ∈ [0, 1) of eq. 1.
    pub max_contraction: f64,
    /// M, the number of repeated shape matchings (paper: 10).
    pub stiffness_iterations: usize,
    /// h, the time step (s).
    pub dt: f64,
    /// ζ ∈ [0, 1]: v' = (1 − ζ) v + …; 0 is eq. 8 literally.
    pub damping: f64,
    /// Gravitational acceleration (mm/s²), added to f/m.
    pub gravity: Vec3,
    /// The global volume correction on the goal positions.
    pub volume_preservation: bool,
}

impl Default for StepParams {
    fn default() -> Self {
        StepParams {
            max_contraction: 0.5,
            stiffness_iterations: 10,
            dt: 0.01,
            damping: DEFAULT_DAMPING,
            gravity: [0.0; 3],
            volume_preservation: true,
        }
    }
}

impl StepParams {
    fn validate(&self) -> Result<(), CoreError> {
        if !(self.max_contraction >= 0.0 && self.max_contraction < 1.0) {
            return input(format!(
                "max_contraction must be in [0, 1), got {}",
                self.max_contraction
            ));
        }
        if self.stiffness_iterations == 0 {
            return input("stiffness_iterations must be at least 1");
        }
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return input(format!("dt must be a positive number of seconds, got {}", self.dt));
        }
        if !(0.0..=1.0).contains(&self.damping) {
            return input(format!("damping must be in [0, 1], got {}", self.damping));
        }
        if !is_finite3(self.gravity) {
            return input("gravity must be finite");
        }
        Ok(())
    }
}

/// Fixed per-axis flags: bit a set ⇒ axis a of the vertex does not move.
pub type FixedAxes = u8;

/// Everything derived once from the rest shape.
struct Setup {
    rest: Vec<Vec3>,
    fibers: Vec<Vec3>,
    masses: Vec<f64>,
    regions: Regions,
    /// The weight model: w_i^r is recomputed where needed rather than kept (8 B per pair).
    model: WeightModel,
    boundary: Boundary,
    rest_volume: f64,
    /// Where the fibre's expansion is split between the wall's thickness and its plane.
    wall: Option<Wall>,
}

/// The orthotropic contraction's data (`orthotropic_scalings`): a unit wall normal ⊥ the
/// fibre per region and the transmural share β.
struct Wall {
    normals: Vec<Vec3>,
    share: f64,
}

/// The iterations' data in the solver's precision.
enum Kernels {
    F32(Kernel<f32>),
    F64(Kernel<f64>),
}

impl Setup {
    /// w_i^r per (region r, member i), CSR order of the regions.
    fn weights(&self) -> Vec<f64> {
        region_weights(&self.regions, &self.rest, &self.fibers, &self.masses, self.model)
    }
}

impl Kernels {
    /// `weights` are `setup.weights()`.
    fn new(precision: Precision, setup: &Setup, weights: &[f64]) -> Self {
        match precision {
            Precision::F32 => Kernels::F32(Kernel::new(setup, weights)),
            Precision::F64 => Kernels::F64(Kernel::new(setup, weights)),
        }
    }

    /// Forgets the rotations' warm starts (the last frame's eigenvalues).
    fn cold_start(&mut self) {
        match self {
            Kernels::F32(k) => k.cold_start(),
            Kernels::F64(k) => k.cold_start(),
        }
    }
}

pub struct Solver {
    setup: Setup,
    tets: Vec<[u32; 4]>,
    positions: Vec<Vec3>,
    velocities: Vec<Vec3>,
    /// None until forces are set (most models have none: 24 B per vertex saved).
    forces: Option<Vec<Vec3>>,
    fixed: Vec<FixedAxes>,
    kernel: Kernels,
    isa: Isa,
    /// g^M, then the corrected goal (the scratch of the steps after the iterations is the
    /// kernel's free buffer).
    shape: Vec<Vec3>,
    supports: Option<Supports>,
    /// Rings of neighbours in every region (1: the paper's).
    region_rings: usize,
    pool: Pool,
}

impl Solver {
    /// `rest` (mm), positively oriented `tets`, one fibre per vertex, `masses` (g).
    /// `threads == 0` uses every core. The iterations run in f64 on the widest instruction
    /// set of this CPU (see `set_precision`, `set_isa`).
    pub fn new(
        rest: &[Vec3],
        tets: &[[u32; 4]],
        fibers: &[Vec3],
        masses: &[f64],
        model: WeightModel,
        threads: usize,
    ) -> Result<Self, CoreError> {
        let n = rest.len();
        check_inputs(rest, tets, fibers, masses)?;
        let fibers: Vec<Vec3> = fibers.iter().map(|&d| scale(d, 1.0 / norm(d))).collect();
        let regions = Regions::from_tets(n, tets)?;
        let weights = region_weights(&regions, rest, &fibers, masses, model);
        let boundary = Boundary::from_tets(n, tets);
        let rest_volume = tissue_volume(rest, tets);
        let pool = Pool::new(threads).map_err(CoreError::Input)?;
        let setup = Setup {
            rest: rest.to_vec(),
            fibers,
            masses: masses.to_vec(),
            regions,
            model,
            boundary,
            rest_volume,
            wall: None,
        };
        Ok(Solver {
            kernel: Kernels::new(Precision::F64, &setup, &weights),
            isa: Isa::best(),
            setup,
            tets: tets.to_vec(),
            positions: rest.to_vec(),
            velocities: vec![[0.0; 3]; n],
            forces: None,
            fixed: vec![0; n],
            shape: vec![[0.0; 3]; n],
            supports: None,
            region_rings: 1,
            pool,
        })
    }

    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
    pub fn velocities(&self) -> &[Vec3] {
        &self.velocities
    }
    pub fn regions(&self) -> &Regions {
        &self.setup.regions
    }
    /// w_i^r per (region r, member i), CSR order of the regions (computed on each call).
    pub fn weights(&self) -> Vec<f64> {
        self.setup.weights()
    }
    pub fn boundary_faces(&self) -> &[[u32; 3]] {
        &self.setup.boundary.faces
    }
    pub fn rest_volume(&self) -> f64 {
        self.setup.rest_volume
    }
    pub fn tissue_volume(&self) -> f64 {
        tissue_volume(&self.positions, &self.tets)
    }
    pub fn threads(&self) -> usize {
        self.pool.threads()
    }

    pub fn precision(&self) -> Precision {
        match self.kernel {
            Kernels::F32(_) => Precision::F32,
            Kernels::F64(_) => Precision::F64,
        }
    }

    /// Switches the iterations to `precision` (rebuilding their data from the rest shape); the
    /// state is kept.
    pub fn set_precision(&mut self, precision: Precision) {
        if precision != self.precision() {
            self.kernel = Kernels::new(precision, &self.setup, &self.setup.weights());
        }
    }

    /// Rings of neighbours in every region: 1 is the paper's (vertex i and its 1-ring).
    pub fn region_rings(&self) -> usize {
        self.region_rings
    }

    /// Grows every region to `rings` rings of neighbours (1 to `MAX_REGION_RINGS`; 1 is the
    /// paper's), rebuilding the region weights and the kernel; the state (positions,
    /// velocities, supports, forces) is kept. Larger regions span more of a wall, so they
    /// couple its layers over a fixed number of rings whatever the mesh resolution
    /// (docs/anatomy.md), at about 5× the pairs for 2 rings (about 2× the frame time).
    pub fn set_region_rings(&mut self, rings: usize) -> Result<(), CoreError> {
        if rings == self.region_rings {
            return Ok(());
        }
        let regions = Regions::from_tets(self.n_vertices(), &self.tets)?.widened(rings)?;
        self.setup.regions = regions;
        self.kernel = Kernels::new(self.precision(), &self.setup, &self.setup.weights());
        self.region_rings = rings;
        Ok(())
    }

    /// The transmural share β of the fibre's volume-preserving expansion (eq. 2 splits it
    /// evenly: β = 1/2, the paper's; see `orthotropic_scalings`).
    pub fn transmural_share(&self) -> f64 {
        self.setup.wall.as_ref().map_or(PAPER_TRANSMURAL_SHARE, |w| w.share)
    }

    /// Splits each region's cross-fibre expansion: s^{−β} along its wall normal (the thickness),
    /// s^{−(1−β)} across the fibre in the wall. `normals` (one per vertex) are made
    /// perpendicular to the fibres and unit; refused where one is not finite, is zero, or lies
    /// along its fibre (within 1e-6 of parallel: no wall direction is left), or where β is
    /// outside [0, 1]. β = 1/2 returns to the paper's tensor and drops the normals.
    pub fn set_transmural_share(&mut self, share: f64, normals: &[Vec3]) -> Result<(), CoreError> {
        if !(0.0..=1.0).contains(&share) {
            return input(format!("transmural share must be in [0, 1], got {share}"));
        }
        if share == PAPER_TRANSMURAL_SHARE {
            self.setup.wall = None;
            return Ok(());
        }
        check_len("wall normals", normals.len(), self.n_vertices())?;
        let mut unit = Vec::with_capacity(normals.len());
        for (i, (&n, &d)) in normals.iter().zip(&self.setup.fibers).enumerate() {
            let across = sub(n, scale(d, dot(n, d)));
            let (length, size) = (norm(across), norm(n));
            if !(is_finite3(n) && size > 0.0 && length > 1e-6 * size) {
                return input(format!(
                    "wall normal of vertex {i} must be finite, non-zero and not along its fibre, got {n:?}"
                ));
            }
            unit.push(scale(across, 1.0 / length));
        }
        self.setup.wall = Some(Wall { normals: unit, share });
        Ok(())
    }

    /// The instruction-set level the iterations run on.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Runs the iterations on `isa`; an error if this CPU lacks it. Every level gives the
    /// same result bit for bit (no fused multiply-adds), only at a different speed.
    pub fn set_isa(&mut self, isa: Isa) -> Result<(), CoreError> {
        if !isa.available() {
            return input(format!("isa {:?} is not supported by this CPU", isa.name()));
        }
        self.isa = isa;
        Ok(())
    }

    /// Heap bytes held by the solver (its setup, state and scratch).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let s = &self.setup;
        let n = self.n_vertices();
        // rest, fibers; positions, velocities, shape; forces where set.
        let vectors = (5 + usize::from(self.forces.is_some())) * size_of::<Vec3>();
        let per_vertex = vectors
            + size_of::<f64>() // masses
            + size_of::<FixedAxes>();
        let pairs = s.regions.members.len() * size_of::<u32>();
        let kernel = match &self.kernel {
            Kernels::F32(k) => k.memory_bytes(),
            Kernels::F64(k) => k.memory_bytes(),
        };
        let offsets = (s.regions.offsets.len() + n + 1) * size_of::<usize>(); // regions, boundary
        let boundary = s.boundary.faces.len() * (size_of::<[u32; 3]>() + 3 * size_of::<(u32, u8)>());
        let supports = self.supports.as_ref().map_or(0, Supports::memory_bytes);
        let wall = s.wall.as_ref().map_or(0, |w| w.normals.len() * size_of::<Vec3>());
        n * per_vertex + pairs + offsets + boundary + kernel + self.tets.len() * size_of::<[u32; 4]>() + supports + wall
    }

    pub fn set_state(&mut self, positions: &[Vec3], velocities: &[Vec3]) -> Result<(), CoreError> {
        check_len("positions", positions.len(), self.n_vertices())?;
        check_len("velocities", velocities.len(), self.n_vertices())?;
        check_finite("positions", positions)?;
        check_finite("velocities", velocities)?;
        self.positions.copy_from_slice(positions);
        self.velocities.copy_from_slice(velocities);
        if let Some(s) = &mut self.supports {
            s.reset_tracking();
        }
        // The warm starts belong to the state they came from: a state set from outside
        // gives the same frames whatever came before it (so a reset is exact).
        self.kernel.cold_start();
        Ok(())
    }

    /// The pericardium and anchors (docs/algorithm.md, "Supports"), set up from the rest
    /// shape; `None` removes them. Kept until changed.
    pub fn set_supports(&mut self, spec: Option<&SupportSpec<'_>>) -> Result<(), CoreError> {
        self.supports = spec.map(|s| Supports::new(&self.setup.rest, s)).transpose()?;
        Ok(())
    }

    /// What the supports did in the last frame; `None` without supports.
    pub fn support_report(&self) -> Option<SupportReport> {
        self.supports.as_ref().map(Supports::report)
    }

    /// External forces per vertex (µN = g·mm/s²), kept until changed.
    pub fn set_forces(&mut self, forces: &[Vec3]) -> Result<(), CoreError> {
        check_len("forces", forces.len(), self.n_vertices())?;
        check_finite("forces", forces)?;
        self.forces = Some(forces.to_vec());
        Ok(())
    }

    /// Per-vertex fixed axes (bit 0 = x, 1 = y, 2 = z), kept until changed.
    pub fn set_fixed(&mut self, fixed: &[FixedAxes]) -> Result<(), CoreError> {
        check_len("fixed", fixed.len(), self.n_vertices())?;
        if let Some(i) = fixed.iter().position(|&f| f > 7) {
            return input(format!("fixed flags of vertex {i} must be in 0..=7, got {}", fixed[i]));
        }
        self.fixed.copy_from_slice(fixed);
        Ok(())
    }

    /// Advances one frame with contraction c_r ∈ [0, 1] per region. On error the state is
    /// unchanged.
    pub fn step(&mut self, contraction: &[f64], params: &StepParams) -> Result<(), CoreError> {
        let pool = self.pool.clone(); // a reference count, not a copy of the pool
        pool.run(|| self.frame(contraction, params))
    }

    /// `step`'s body, on a thread of the pool.
    fn frame(&mut self, contraction: &[f64], params: &StepParams) -> Result<(), CoreError> {
        params.validate()?;
        check_len("contraction", contraction.len(), self.n_vertices())?;
        if let Some(r) = contraction.iter().position(|c| !(0.0..=1.0).contains(c)) {
            return input(format!(
                "contraction of region {r} must be in [0, 1], got {}",
                contraction[r]
            ));
        }
        self.update_scalings(contraction, params.max_contraction);
        let (setup, positions) = (&self.setup, &self.positions);
        let (iterations, run) = (params.stiffness_iterations, (&self.pool, self.isa));
        match &mut self.kernel {
            Kernels::F32(k) => k.iterate(setup, positions, iterations, run, &mut self.shape),
            Kernels::F64(k) => k.iterate(setup, positions, iterations, run, &mut self.shape),
        }
        // `shape` now holds g^M; its change is made momentum-free, the supports hold it, then
        // the rest of the boundary corrects the volume.
        let frame = RigidFrame::new(&self.positions, &self.setup.masses);
        self.remove_rigid_change(&frame);
        if let Some(s) = &mut self.supports {
            s.apply(&mut self.shape, &self.pool);
        }
        if params.volume_preservation {
            let correction = VolumeCorrection {
                setup: &self.setup,
                positions: &self.positions,
                fixed: &self.fixed,
                supports: self.supports.as_ref(),
                frame: &frame,
                pool: &self.pool,
            };
            match &mut self.kernel {
                Kernels::F32(k) => correction.apply::<f32>(&mut self.shape, k.scratch()),
                Kernels::F64(k) => correction.apply::<f64>(&mut self.shape, k.scratch()),
            }
        }
        self.integrate(params)
    }

    /// The contraction tensors of this frame, kept in the kernel's precision.
    fn update_scalings(&mut self, contraction: &[f64], max_contraction: f64) {
        let share = self.transmural_share();
        match &mut self.kernel {
            Kernels::F32(k) => k.set_scalings(contraction, max_contraction, share),
            Kernels::F64(k) => k.set_scalings(contraction, max_contraction, share),
        }
    }

    /// g ← x + Π(g − x): the goal's change without its linear and angular momentum.
    fn remove_rigid_change(&mut self, frame: &RigidFrame) {
        let (g, x) = (&self.shape, &self.positions);
        let motion = frame.rigid_part(x, &self.setup.masses, |i| sub(g[i], x[i]));
        frame.subtract(&self.positions, motion, &mut self.shape);
    }

    /// Eq. 8 with damping, gravity and fixed axes; commits only a finite result: every
    /// vertex's new state is checked first, then written in place (computed twice rather than
    /// kept in a scratch pair of arrays).
    fn integrate(&mut self, p: &StepParams) -> Result<(), CoreError> {
        for i in 0..self.n_vertices() {
            let (new_x, new_v) = self.advanced(i, p);
            if !(is_finite3(new_x) && is_finite3(new_v)) {
                return Err(CoreError::NonFinite(format!(
                    "vertex {i} would leave the finite range (forces too large?)"
                )));
            }
        }
        for i in 0..self.n_vertices() {
            (self.positions[i], self.velocities[i]) = self.advanced(i, p);
        }
        if let Some(s) = &mut self.supports {
            s.commit();
        }
        Ok(())
    }

    /// Vertex i's position and velocity after this frame, towards its goal in `shape`.
    #[inline]
    fn advanced(&self, i: usize, p: &StepParams) -> (Vec3, Vec3) {
        let keep = 1.0 - p.damping;
        let (x, v, g) = (self.positions[i], self.velocities[i], self.shape[i]);
        let force = self.forces.as_ref().map_or([0.0; 3], |f| f[i]);
        let accel = add(scale(force, 1.0 / self.setup.masses[i]), p.gravity);
        let (mut new_x, mut new_v) = ([0.0; 3], [0.0; 3]);
        for a in 0..3 {
            if self.fixed[i] & (1 << a) != 0 {
                new_x[a] = x[a];
                new_v[a] = 0.0;
            } else {
                new_v[a] = keep * v[a] + (g[a] - x[a]) / p.dt + p.dt * accel[a];
                new_x[a] = x[a] + p.dt * new_v[a];
            }
        }
        (new_x, new_v)
    }
}

/// What the volume correction reads besides the goal.
struct VolumeCorrection<'a> {
    setup: &'a Setup,
    positions: &'a [Vec3],
    fixed: &'a [FixedAxes],
    supports: Option<&'a Supports>,
    frame: &'a RigidFrame,
    pool: &'a Pool,
}

impl VolumeCorrection<'_> {
    /// Pushes `shape` (the goal) along Π(u), u = ∂V/∂y, so that the tissue volume is V0; fixed
    /// axes and supported vertices are left where the goal has them. `u` is the kernel's free
    /// buffer, in its precision: in f64 exactly the gradient, in f32 the gradient rounded, for
    /// which α then restores V0 as exactly.
    fn apply<F: Float>(&self, shape: &mut [Vec3], u: &mut [Point<F>]) {
        let b = &self.setup.boundary;
        let y: &[Vec3] = shape;
        self.pool.for_chunks(u, |first, out| {
            for (k, g) in out.iter_mut().enumerate() {
                *g = point_of::<F>(b.volume_gradient(first + k, y));
            }
        });
        let (x, masses) = (self.positions, &self.setup.masses);
        let motion = self.frame.rigid_part(x, masses, |i| point_to_f64::<F>(u[i]));
        for (i, (g, &fixed)) in u.iter_mut().zip(self.fixed).enumerate() {
            let mut free = sub(point_to_f64::<F>(*g), self.frame.rigid_velocity(x[i], motion));
            let held = self.supports.is_some_and(|s| s.is_held(i));
            for (a, c) in free.iter_mut().enumerate() {
                if held || fixed & (1 << a) != 0 {
                    *c = 0.0;
                }
            }
            *g = point_of::<F>(free);
        }
        let alpha = correction_step(b.volume_cubic::<F>(shape, u), self.setup.rest_volume);
        for (y, g) in shape.iter_mut().zip(u.iter()) {
            *y = add(*y, scale(point_to_f64::<F>(*g), alpha));
        }
    }
}

/// Shape matching of region r (eq. 3–6): centre c_r, moment A = Σ w (y_i − c)(T q_i)ᵀ, R(A);
/// one region at a time, the reference the lane path is tested against.
#[cfg(test)]
fn match_region(s: &Setup, y: &[Vec3], tensor: &Mat3, r: usize, eigenvalue_guess: f64) -> RegionFit<f64> {
    let (moment, centre) = region_moment(s, y, tensor, r);
    let (rotation, eigenvalue) = nearest_rotation_warm(&moment, eigenvalue_guess);
    region_fit(s, tensor, r, &rotation, centre, eigenvalue)
}

/// c0_r = Σ w x0 / Σ w, as the kernel computes it.
#[cfg(test)]
fn rest_centre(s: &Setup, r: usize) -> Vec3 {
    rest_centres(&s.regions, &s.weights(), &s.rest).1[r]
}

/// The moment matrix A_r = Σ w (y_i − c)(T q_i)ᵀ of eq. 5 and the current centre c_r (eq. 4).
#[cfg(test)]
fn region_moment(s: &Setup, y: &[Vec3], tensor: &Mat3, r: usize) -> (Mat3, Vec3) {
    let anchor = y[r];
    let c0 = rest_centre(s, r);
    let weights = s.weights();
    let mut sum = [0.0; 3];
    let mut m = [[0.0; 3]; 3];
    for slot in s.regions.range(r) {
        let i = s.regions.members[slot] as usize;
        let w = weights[slot];
        // Relative to the region's own vertex to keep the products well-conditioned; the shift
        // drops out of the moment because Σ w q = 0.
        let p = sub(y[i], anchor);
        let q = sub(s.rest[i], c0);
        for a in 0..3 {
            sum[a] += w * p[a];
            for b in 0..3 {
                m[a][b] += w * p[a] * q[b];
            }
        }
    }
    let inv_weight_sum = rest_centres(&s.regions, &weights, &s.rest).0[r];
    let centre = add(anchor, scale(sum, inv_weight_sum));
    (mat_mul(&m, tensor), centre)
}

/// g_i^r = R T (x0_i − c0_r) + c_r as an affine map of x0_i (eq. 6).
#[cfg(test)]
fn region_fit(s: &Setup, tensor: &Mat3, r: usize, rotation: &Mat3, centre: Vec3, eigenvalue: f64) -> RegionFit<f64> {
    let linear = mat_mul(rotation, tensor);
    RegionFit::new(&linear, sub(centre, mat_vec(&linear, rest_centre(s, r))), eigenvalue)
}

fn rest_centres(regions: &Regions, weights: &[f64], rest: &[Vec3]) -> (Vec<f64>, Vec<Vec3>) {
    (0..regions.len())
        .map(|r| {
            let mut total = 0.0;
            let mut c = [0.0; 3];
            for slot in regions.range(r) {
                let w = weights[slot];
                total += w;
                c = add(c, scale(rest[regions.members[slot] as usize], w));
            }
            (1.0 / total, scale(c, 1.0 / total))
        })
        .unzip()
}

/// For vertex i and each region r ∈ N_i (regions are symmetric): w_i^r / Σ_r w_i^r.
fn blend_weights(regions: &Regions, weights: &[f64]) -> Vec<f64> {
    let mut blend = vec![0.0; weights.len()];
    for i in 0..regions.len() {
        let range = regions.range(i);
        for slot in range.clone() {
            let r = regions.members[slot];
            let in_r = regions.slot_of(r as usize, i as u32).expect("regions are symmetric");
            blend[slot] = weights[in_r];
        }
        let total: f64 = blend[range.clone()].iter().sum();
        for b in &mut blend[range] {
            *b /= total;
        }
    }
    blend
}

fn check_len(name: &str, got: usize, expected: usize) -> Result<(), CoreError> {
    if got != expected {
        return input(format!("{name} has {got} rows, expected {expected} (one per vertex)"));
    }
    Ok(())
}

fn check_finite(name: &str, v: &[Vec3]) -> Result<(), CoreError> {
    match v.iter().position(|&x| !is_finite3(x)) {
        Some(i) => input(format!("{name} of vertex {i} is not finite: {:?}", v[i])),
        None => Ok(()),
    }
}

fn check_inputs(rest: &[Vec3], tets: &[[u32; 4]], fibers: &[Vec3], masses: &[f64]) -> Result<(), CoreError> {
    let n = rest.len();
    if n == 0 || tets.is_empty() {
        return input("the mesh needs at least one vertex and one tetrahedron");
    }
    check_len("fibers", fibers.len(), n)?;
    if masses.len() != n {
        return input(format!(
            "masses has {} entries, expected {n} (one per vertex)",
            masses.len()
        ));
    }
    check_finite("rest position", rest)?;
    if let Some(i) = fibers.iter().position(|&d| !(is_finite3(d) && norm(d) > 0.0)) {
        return input(format!(
            "fiber of vertex {i} must be a finite non-zero vector, got {:?}",
            fibers[i]
        ));
    }
    if let Some(i) = masses.iter().position(|&m| !(m > 0.0 && m.is_finite())) {
        return input(format!(
            "mass of vertex {i} must be positive and finite, got {}",
            masses[i]
        ));
    }
    for (t, tet) in tets.iter().enumerate() {
        if let Some(&v) = tet.iter().find(|&&v| v as usize >= n) {
            return input(format!("tet {t} references vertex {v}, but there are {n} vertices"));
        }
        let [a, b, c, d] = tet.map(|v| rest[v as usize]);
        let volume = tet_volume(a, b, c, d);
        if volume.is_nan() || volume <= 0.0 {
            return input(format!(
                "tet {t} has non-positive volume {volume} mm³ (inverted or degenerate)"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
