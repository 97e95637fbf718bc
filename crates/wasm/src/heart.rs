//! `Heart`: the core solver with the timing of `cardiokin.simulation.Simulation` (per-label
//! curves, per-vertex activation delays, excluded labels) and its step parameters.

use cardiokin_core::{Precision, Solver, StepParams, SupportSpec, WeightModel};

use cardiokin_core::curve::Curve;

pub type Vec3 = [f64; 3];

/// The label number that addresses the default curve.
pub const DEFAULT_CURVE: usize = 255;
const LABELS: usize = 256;

/// The rest state everything is rebuilt from when the weight model changes.
struct Rest {
    positions: Vec<Vec3>,
    tets: Vec<[u32; 4]>,
    fibers: Vec<Vec3>,
    masses: Vec<f64>,
}

/// The supports as given, kept to set them again on a rebuilt solver.
#[derive(Clone)]
struct OwnedSupports {
    surface: Vec<[u32; 3]>,
    sliding: Vec<u32>,
    sliding_stiffness: Vec<f64>,
    anchored: Vec<u32>,
    anchor_stiffness: f64,
    placing: Vec<u32>,
}

impl OwnedSupports {
    fn spec(&self) -> SupportSpec<'_> {
        SupportSpec {
            surface: &self.surface,
            sliding: &self.sliding,
            sliding_stiffness: &self.sliding_stiffness,
            anchored: &self.anchored,
            anchor_stiffness: self.anchor_stiffness,
            placing: &self.placing,
        }
    }
}

/// A regional A^mc: `s = 1 − c·A^mc` takes one A^mc, so the core gets c·A_v/max A and max A
/// (as `cardiokin.simulation.Simulation` does).
struct VertexAmc {
    values: Vec<f64>,
    top: f64,
    /// The contraction handed to the core (kept: a frame allocates nothing).
    scaled: Vec<f64>,
}

impl VertexAmc {
    /// The core's (c, A^mc) pair for the curves' contraction `c`.
    fn scale(&mut self, c: &[f64]) -> (&[f64], f64) {
        if self.top == 0.0 {
            self.scaled.fill(0.0); // no vertex contracts
        } else {
            for ((out, &ci), &a) in self.scaled.iter_mut().zip(c).zip(&self.values) {
                *out = ci * (a / self.top);
            }
        }
        (&self.scaled, self.top)
    }
}

pub struct Heart {
    rest: Rest,
    solver: Solver,
    /// f32 unless set: the page's real-time path (docs/decisions.md, "f32 path").
    supports: Option<OwnedSupports>,
    /// The wall normals and transmural share as given, where the expansion is split.
    wall: Option<(Vec<Vec3>, f64)>,
    /// A^mc per vertex where it is regional, replacing the parameters' one.
    vertex_amc: Option<VertexAmc>,
    labels: Vec<u8>,
    delay: Vec<f64>,
    /// Curves by label; `DEFAULT_CURVE` holds the default (Fig. 5A until set).
    curves: Vec<Option<Curve>>,
    excluded: [bool; LABELS],
    params: StepParams,
    cycle: f64,
    time: f64,
    contraction: Vec<f64>,
    forces: Vec<Vec3>,
}

/// The arrays a heart is built from (units mm, g, s).
pub struct HeartInput<'a> {
    pub rest: &'a [Vec3],
    pub tets: &'a [[u32; 4]],
    pub fibers: &'a [Vec3],
    pub masses: &'a [f64],
    pub labels: &'a [u8],
    pub delay: &'a [f64],
}

pub fn weight_model(code: u32) -> Result<WeightModel, String> {
    match code {
        0 => Ok(WeightModel::Anisotropic),
        1 => Ok(WeightModel::Isotropic),
        _ => Err(format!("weights must be 0 (anisotropic) or 1 (isotropic), got {code}")),
    }
}

/// The precision of a new heart: the viewer's real-time path; f64 on request (ck_heart_set_precision).
pub const DEFAULT_PRECISION: Precision = Precision::F32;

/// One thread: the wasm core runs in the page's single thread.
fn new_solver(rest: &Rest, weights: WeightModel, precision: Precision) -> Result<Solver, String> {
    let mut solver =
        Solver::new(&rest.positions, &rest.tets, &rest.fibers, &rest.masses, weights, 1).map_err(|e| e.to_string())?;
    solver.set_precision(precision);
    Ok(solver)
}

pub fn precision(code: u32) -> Result<Precision, String> {
    match code {
        0 => Ok(Precision::F32),
        1 => Ok(Precision::F64),
        _ => Err(format!("precision must be 0 (f32) or 1 (f64), got {code}")),
    }
}

impl Heart {
    pub fn new(input: HeartInput<'_>, weights: WeightModel) -> Result<Heart, String> {
        let n = input.rest.len();
        for (name, len) in [
            ("fibers", input.fibers.len()),
            ("masses", input.masses.len()),
            ("labels", input.labels.len()),
            ("delay", input.delay.len()),
        ] {
            if len != n {
                return Err(format!("{name} has {len} entries, expected one per vertex ({n})"));
            }
        }
        if let Some(i) = input.delay.iter().position(|d| !d.is_finite()) {
            return Err(format!("delay of vertex {i} is not finite"));
        }
        let rest = Rest {
            positions: input.rest.to_vec(),
            tets: input.tets.to_vec(),
            fibers: input.fibers.to_vec(),
            masses: input.masses.to_vec(),
        };
        let solver = new_solver(&rest, weights, DEFAULT_PRECISION)?;
        let mut curves = vec![None; LABELS];
        curves[DEFAULT_CURVE] = Some(Curve::paper_fig5a());
        Ok(Heart {
            rest,
            solver,
            supports: None,
            wall: None,
            vertex_amc: None,
            labels: input.labels.to_vec(),
            delay: input.delay.to_vec(),
            curves,
            excluded: [false; LABELS],
            params: StepParams::default(),
            cycle: 1.0,
            time: 0.0,
            contraction: vec![0.0; n],
            forces: vec![[0.0; 3]; n],
        })
    }

    pub fn n_vertices(&self) -> usize {
        self.labels.len()
    }

    /// A label's curve (`DEFAULT_CURVE` = the default one).
    pub fn set_curve(&mut self, label: u32, curve: Curve) -> Result<(), String> {
        let slot = label_slot(label)?;
        self.curves[slot] = Some(curve);
        Ok(())
    }

    pub fn set_excluded(&mut self, label: u32, excluded: bool) -> Result<(), String> {
        let slot = label_slot(label)?;
        if slot == DEFAULT_CURVE {
            return Err(format!("label {DEFAULT_CURVE} names the default curve, not a label"));
        }
        self.excluded[slot] = excluded;
        Ok(())
    }

    /// Checked as `cardiokin.simulation.check_parameters`.
    pub fn set_params(&mut self, p: Params) -> Result<(), String> {
        p.check()?;
        self.params.max_contraction = p.max_contraction;
        self.params.stiffness_iterations = p.iterations as usize;
        self.params.dt = p.dt;
        self.params.damping = p.damping;
        self.params.volume_preservation = p.volume_preservation;
        self.cycle = p.cycle;
        Ok(())
    }

    /// Rebuilds the solver with another weight model, keeping positions, velocities,
    /// forces, supports and the region rings.
    pub fn set_weights(&mut self, weights: WeightModel) -> Result<(), String> {
        let mut solver = new_solver(&self.rest, weights, self.solver.precision())?;
        let err = |e: cardiokin_core::CoreError| e.to_string();
        solver.set_region_rings(self.solver.region_rings()).map_err(err)?;
        if let Some((normals, share)) = &self.wall {
            solver.set_transmural_share(*share, normals).map_err(err)?;
        }
        solver
            .set_state(self.solver.positions(), self.solver.velocities())
            .map_err(err)?;
        solver.set_forces(&self.forces).map_err(err)?;
        let spec = self.supports.as_ref().map(OwnedSupports::spec);
        solver.set_supports(spec.as_ref()).map_err(err)?;
        self.solver = solver;
        Ok(())
    }

    /// Regions of `rings` rings of neighbours (1, the paper's, for a new heart), keeping the
    /// state; the core refuses a count outside 1 to `MAX_REGION_RINGS`.
    pub fn set_region_rings(&mut self, rings: usize) -> Result<(), String> {
        self.solver.set_region_rings(rings).map_err(|e| e.to_string())
    }

    pub fn region_rings(&self) -> usize {
        self.solver.region_rings()
    }

    /// Splits the fibre's expansion at the transmural share β about the wall normals (one per
    /// vertex); β = 1/2, the paper's and a new heart's, drops them. Refused as the core
    /// refuses them, and then nothing changes.
    pub fn set_transmural_share(&mut self, share: f64, normals: &[Vec3]) -> Result<(), String> {
        self.solver
            .set_transmural_share(share, normals)
            .map_err(|e| e.to_string())?;
        let split = self.solver.transmural_share() != cardiokin_core::contraction::PAPER_TRANSMURAL_SHARE;
        self.wall = split.then(|| (normals.to_vec(), share));
        Ok(())
    }

    pub fn transmural_share(&self) -> f64 {
        self.solver.transmural_share()
    }

    /// Switches the float type of the shape matching, keeping the state.
    pub fn set_precision(&mut self, precision: Precision) {
        self.solver.set_precision(precision);
    }

    pub fn precision(&self) -> Precision {
        self.solver.precision()
    }

    /// The pericardium (rest surface triangles, sliding vertices, a stiffness per sliding
    /// vertex), anchors (vertices, stiffness) and the anchors that place the heart, as
    /// `cardiokin.supports.Supports`; checked by the core.
    pub fn set_supports(
        &mut self,
        surface: &[[u32; 3]],
        sliding: &[u32],
        sliding_stiffness: &[f64],
        anchored: &[u32],
        anchor_stiffness: f64,
        placing: &[u32],
    ) -> Result<(), String> {
        let owned = OwnedSupports {
            surface: surface.to_vec(),
            sliding: sliding.to_vec(),
            sliding_stiffness: sliding_stiffness.to_vec(),
            anchored: anchored.to_vec(),
            anchor_stiffness,
            placing: placing.to_vec(),
        };
        self.solver
            .set_supports(Some(&owned.spec()))
            .map_err(|e| e.to_string())?;
        self.supports = Some(owned);
        Ok(())
    }

    /// Lets the heart float.
    pub fn clear_supports(&mut self) {
        self.supports = None;
        // Removing supports cannot fail.
        let _ = self.solver.set_supports(None);
    }

    /// c_r(t) = curve_label((t − delay_r) mod T / T), 0 for excluded labels.
    pub fn contraction_at(&self, t: f64, out: &mut [f64]) {
        let default = self.curves[DEFAULT_CURVE].as_ref();
        for (r, c) in out.iter_mut().enumerate() {
            let label = self.labels[r] as usize;
            if self.excluded[label] {
                *c = 0.0;
                continue;
            }
            let phase = (t - self.delay[r]).rem_euclid(self.cycle) / self.cycle;
            *c = match self.curves[label].as_ref().or(default) {
                Some(curve) => curve.eval(phase),
                None => 0.0,
            };
        }
    }

    /// A^mc per vertex, each in [0, 1), in place of the parameters' one (`None`: that one
    /// again), as `cardiokin.simulation.Simulation`'s `vertex_max_contraction`.
    pub fn set_vertex_max_contraction(&mut self, values: Option<&[f64]>) -> Result<(), String> {
        let Some(values) = values else {
            self.vertex_amc = None;
            return Ok(());
        };
        let n = self.n_vertices();
        if values.len() != n {
            return Err(format!(
                "vertex max contraction has {} entries, expected one per vertex ({n})",
                values.len()
            ));
        }
        if let Some(i) = values.iter().position(|a| !(0.0..1.0).contains(a)) {
            return Err(format!(
                "max contraction of vertex {i} must be in [0, 1), got {}",
                values[i]
            ));
        }
        let top = values.iter().copied().fold(0.0, f64::max);
        self.vertex_amc = Some(VertexAmc {
            values: values.to_vec(),
            top,
            scaled: vec![0.0; n],
        });
        Ok(())
    }

    /// One frame: t + dt, the contraction there, the core step (on error nothing changes).
    pub fn step(&mut self) -> Result<(), String> {
        let t = self.time + self.params.dt;
        let mut c = std::mem::take(&mut self.contraction);
        self.contraction_at(t, &mut c);
        let result = match &mut self.vertex_amc {
            None => self.solver.step(&c, &self.params),
            Some(regional) => {
                let (scaled, top) = regional.scale(&c);
                let params = StepParams {
                    max_contraction: top,
                    ..self.params.clone()
                };
                self.solver.step(scaled, &params)
            }
        }
        .map_err(|e| e.to_string());
        self.contraction = c;
        result?;
        self.time = t;
        Ok(())
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn set_time(&mut self, t: f64) -> Result<(), String> {
        if !t.is_finite() {
            return Err(format!("time must be finite, got {t}"));
        }
        self.time = t;
        Ok(())
    }

    pub fn positions(&self) -> &[Vec3] {
        self.solver.positions()
    }

    pub fn contraction(&self) -> &[f64] {
        &self.contraction
    }

    pub fn set_force(&mut self, vertex: u32, force: Vec3) -> Result<(), String> {
        let n = self.n_vertices();
        let i = vertex as usize;
        if i >= n {
            return Err(format!("vertex {vertex} does not exist (the model has {n})"));
        }
        if !force.iter().all(|f| f.is_finite()) {
            return Err(format!("force on vertex {vertex} must be finite, got {force:?}"));
        }
        self.forces[i] = force;
        self.solver.set_forces(&self.forces).map_err(|e| e.to_string())
    }

    pub fn clear_forces(&mut self) {
        self.forces.fill([0.0; 3]);
        // Zero forces of the right length are always accepted.
        let _ = self.solver.set_forces(&self.forces);
    }

    /// Rest shape, zero velocity, t = 0 (curves, parameters and forces are kept).
    pub fn reset(&mut self) {
        let still = vec![[0.0; 3]; self.n_vertices()];
        // The rest positions were accepted at construction, so this cannot fail.
        let _ = self.solver.set_state(&self.rest.positions, &still);
        self.time = 0.0;
        self.contraction.fill(0.0);
    }
}

pub(crate) fn label_slot(label: u32) -> Result<usize, String> {
    if label as usize >= LABELS {
        return Err(format!("label must be in 0..=255, got {label}"));
    }
    Ok(label as usize)
}

/// The step parameters of `ck_heart_set_params`.
#[derive(Debug, Clone, Copy)]
pub struct Params {
    pub max_contraction: f64,
    pub iterations: u32,
    pub dt: f64,
    pub damping: f64,
    pub cycle: f64,
    pub volume_preservation: bool,
}

impl Params {
    pub(crate) fn check(&self) -> Result<(), String> {
        if !(0.0..1.0).contains(&self.max_contraction) {
            return Err(format!(
                "max_contraction (A^mc) must be in [0, 1), got {}",
                self.max_contraction
            ));
        }
        if !(self.cycle.is_finite() && self.cycle > 0.0) {
            return Err(format!(
                "cycle must be a positive number of seconds, got {}",
                self.cycle
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(format!("dt must be a positive number of seconds, got {}", self.dt));
        }
        if self.dt > self.cycle {
            return Err(format!(
                "dt ({} s) must not exceed the cycle ({} s)",
                self.dt, self.cycle
            ));
        }
        if self.iterations < 1 {
            return Err("stiffness_iterations (M) must be a whole number >= 1, got 0".into());
        }
        if !(0.0..=1.0).contains(&self.damping) {
            return Err(format!("damping must be in [0, 1], got {}", self.damping));
        }
        Ok(())
    }
}
