//! `cardiokin._core`: a thin PyO3 layer over `cardiokin-core`. It converts arrays, maps core
//! errors to `ValueError`/`RuntimeError` with the core's message, and adds nothing else:
//! the solver, the rotation and contraction tensor, the time-contraction curves and the
//! cavity volume.

use cardiokin_core::curve::{Curve, Kind};
use cardiokin_core::linalg::Vec3;
use cardiokin_core::{CoreError, Isa, Precision, Solver as CoreSolver, StepParams, SupportSpec, WeightModel};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn to_py(e: CoreError) -> PyErr {
    match e {
        CoreError::Input(m) => PyValueError::new_err(m),
        CoreError::NonFinite(m) => PyRuntimeError::new_err(m),
    }
}

fn rows3(name: &str, a: &PyReadonlyArray2<f64>) -> PyResult<Vec<Vec3>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, 3), got {:?}",
            v.shape()
        )));
    }
    Ok(v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

fn tets4(a: &PyReadonlyArray2<i64>) -> PyResult<Vec<[u32; 4]>> {
    let v = a.as_array();
    if v.ncols() != 4 {
        return Err(PyValueError::new_err(format!(
            "tets must have shape (m, 4), got {:?}",
            v.shape()
        )));
    }
    v.rows()
        .into_iter()
        .enumerate()
        .map(|(t, r)| {
            let mut out = [0u32; 4];
            for k in 0..4 {
                out[k] = u32::try_from(r[k])
                    .map_err(|_| PyValueError::new_err(format!("tet {t} has invalid vertex index {}", r[k])))?;
            }
            Ok(out)
        })
        .collect()
}

fn indices(name: &str, a: &PyReadonlyArray1<i64>) -> PyResult<Vec<u32>> {
    a.as_array()
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            u32::try_from(v).map_err(|_| PyValueError::new_err(format!("{name}[{k}] is not a vertex index: {v}")))
        })
        .collect()
}

fn triangles(a: &PyReadonlyArray2<i64>) -> PyResult<Vec<[u32; 3]>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "surface must have shape (k, 3), got {:?}",
            v.shape()
        )));
    }
    v.rows()
        .into_iter()
        .enumerate()
        .map(|(t, r)| {
            let mut out = [0u32; 3];
            for k in 0..3 {
                out[k] = u32::try_from(r[k]).map_err(|_| {
                    PyValueError::new_err(format!("surface triangle {t} has invalid vertex index {}", r[k]))
                })?;
            }
            Ok(out)
        })
        .collect()
}

fn to_array2<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flat_map(|x| x.iter().copied()).collect();
    Array2::from_shape_vec((v.len(), 3), flat)
        .expect("n×3")
        .into_pyarray(py)
}

fn weight_model(name: &str) -> PyResult<WeightModel> {
    match name {
        "anisotropic" => Ok(WeightModel::Anisotropic),
        "isotropic" => Ok(WeightModel::Isotropic),
        other => Err(PyValueError::new_err(format!(
            "weights must be 'anisotropic' or 'isotropic', got {other:?}"
        ))),
    }
}

/// The instruction-set level: `isa` if given, else the environment's `CARDIOKIN_ISA` (to force
/// a level in tests), else the widest this CPU runs.
fn isa_level(isa: Option<&str>) -> PyResult<Isa> {
    let from_env = std::env::var("CARDIOKIN_ISA").ok();
    match (isa, from_env) {
        (Some(name), _) => Isa::parse(name).map_err(to_py),
        (None, Some(name)) => Isa::parse(&name).map_err(|e| PyValueError::new_err(format!("CARDIOKIN_ISA: {e}"))),
        (None, None) => Ok(Isa::best()),
    }
}

/// The kinematic solver state of one mesh (see docs/algorithm.md).
#[pyclass(module = "cardiokin._core")]
struct Solver {
    inner: CoreSolver,
}

#[pymethods]
impl Solver {
    #[new]
    #[pyo3(signature = (rest_points, tets, fibers, masses, weights="anisotropic", threads=0, precision="f64", isa=None, region_rings=1))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        rest_points: PyReadonlyArray2<f64>,
        tets: PyReadonlyArray2<i64>,
        fibers: PyReadonlyArray2<f64>,
        masses: PyReadonlyArray1<f64>,
        weights: &str,
        threads: usize,
        precision: &str,
        isa: Option<&str>,
        region_rings: usize,
    ) -> PyResult<Self> {
        let precision = Precision::parse(precision).map_err(to_py)?;
        let isa = isa_level(isa)?;
        let rest = rows3("rest_points", &rest_points)?;
        let tets = tets4(&tets)?;
        let fibers = rows3("fibers", &fibers)?;
        let masses = masses.as_array().to_vec();
        let model = weight_model(weights)?;
        let mut inner = py
            .allow_threads(|| CoreSolver::new(&rest, &tets, &fibers, &masses, model, threads))
            .map_err(to_py)?;
        inner.set_precision(precision);
        inner.set_isa(isa).map_err(to_py)?;
        py.allow_threads(|| inner.set_region_rings(region_rings))
            .map_err(to_py)?;
        Ok(Solver { inner })
    }

    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array2(py, self.inner.positions())
    }

    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_array2(py, self.inner.velocities())
    }

    #[getter]
    fn n_vertices(&self) -> usize {
        self.inner.n_vertices()
    }

    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }

    /// "f32" or "f64": the float type of the shape-matching iterations.
    #[getter]
    fn precision(&self) -> &'static str {
        self.inner.precision().name()
    }

    /// Rings of neighbours in every region (1: the paper's 1-rings).
    #[getter]
    fn region_rings(&self) -> usize {
        self.inner.region_rings()
    }

    /// The instruction-set level in use ("sse2", "avx2", "avx512"; "neon" on aarch64).
    #[getter]
    fn isa(&self) -> &'static str {
        self.inner.isa().name()
    }

    #[getter]
    fn region_offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.inner
            .regions()
            .offsets
            .iter()
            .map(|&x| x as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py)
    }

    #[getter]
    fn region_members<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.inner
            .regions()
            .members
            .iter()
            .map(|&x| x as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py)
    }

    #[getter]
    fn region_weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.weights().into_pyarray(py)
    }

    /// Outward boundary triangles (k, 3).
    #[getter]
    fn boundary_faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        let faces = self.inner.boundary_faces();
        let flat: Vec<i64> = faces.iter().flat_map(|f| f.iter().map(|&v| v as i64)).collect();
        Array2::from_shape_vec((faces.len(), 3), flat)
            .expect("k×3")
            .into_pyarray(py)
    }

    /// Heap bytes held by the solver.
    #[getter]
    fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes()
    }

    fn set_state(&mut self, positions: PyReadonlyArray2<f64>, velocities: PyReadonlyArray2<f64>) -> PyResult<()> {
        let x = rows3("positions", &positions)?;
        let v = rows3("velocities", &velocities)?;
        self.inner.set_state(&x, &v).map_err(to_py)
    }

    /// External forces (µN), one row per vertex.
    fn set_forces(&mut self, forces: PyReadonlyArray2<f64>) -> PyResult<()> {
        let f = rows3("forces", &forces)?;
        self.inner.set_forces(&f).map_err(to_py)
    }

    /// Splits the fibre's cross-fibre expansion: s^-β along the wall normals (one row per
    /// vertex), s^-(1-β) in the wall; β = 0.5 is the paper's tensor.
    fn set_transmural_share(&mut self, share: f64, normals: PyReadonlyArray2<f64>) -> PyResult<()> {
        let n = rows3("wall normals", &normals)?;
        self.inner.set_transmural_share(share, &n).map_err(to_py)
    }

    /// The transmural share β (0.5: the paper's tensor).
    #[getter]
    fn transmural_share(&self) -> f64 {
        self.inner.transmural_share()
    }

    /// Boolean mask (n, 3): True where that axis of that vertex is held.
    fn set_fixed(&mut self, mask: PyReadonlyArray2<bool>) -> PyResult<()> {
        let m = mask.as_array();
        if m.ncols() != 3 {
            return Err(PyValueError::new_err(format!(
                "fixed mask must have shape (n, 3), got {:?}",
                m.shape()
            )));
        }
        let bits: Vec<u8> = m
            .rows()
            .into_iter()
            .map(|r| (r[0] as u8) | (r[1] as u8) << 1 | (r[2] as u8) << 2)
            .collect();
        self.inner.set_fixed(&bits).map_err(to_py)
    }

    /// The pericardium (rest surface triangles (k, 3), sliding vertices, a stiffness per
    /// sliding vertex), anchors (vertices, stiffness) and the anchors that place the heart;
    /// see docs/algorithm.md, "Supports".
    fn set_supports(
        &mut self,
        surface: PyReadonlyArray2<i64>,
        sliding: PyReadonlyArray1<i64>,
        sliding_stiffness: PyReadonlyArray1<f64>,
        anchored: PyReadonlyArray1<i64>,
        anchor_stiffness: f64,
        placing: PyReadonlyArray1<i64>,
    ) -> PyResult<()> {
        let surface = triangles(&surface)?;
        let sliding = indices("sliding", &sliding)?;
        let anchored = indices("anchored", &anchored)?;
        let placing = indices("placing", &placing)?;
        let sliding_stiffness = sliding_stiffness.as_array().to_vec();
        let spec = SupportSpec {
            surface: &surface,
            sliding: &sliding,
            sliding_stiffness: &sliding_stiffness,
            anchored: &anchored,
            anchor_stiffness,
            placing: &placing,
        };
        self.inner.set_supports(Some(&spec)).map_err(to_py)
    }

    fn clear_supports(&mut self) -> PyResult<()> {
        self.inner.set_supports(None).map_err(to_py)
    }

    /// What the supports did in the last frame (mm), or None without supports.
    fn support_report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, pyo3::types::PyDict>>> {
        let Some(r) = self.inner.support_report() else {
            return Ok(None);
        };
        let d = pyo3::types::PyDict::new(py);
        d.set_item("sliding", r.sliding)?;
        d.set_item("anchored", r.anchored)?;
        d.set_item("mean_sliding_correction_mm", r.mean_sliding_correction)?;
        d.set_item("max_sliding_correction_mm", r.max_sliding_correction)?;
        d.set_item("mean_anchor_correction_mm", r.mean_anchor_correction)?;
        d.set_item("max_anchor_correction_mm", r.max_anchor_correction)?;
        d.set_item("placement_mm", r.placement)?;
        d.set_item("placement_deg", r.placement_angle.to_degrees())?;
        Ok(Some(d))
    }

    #[pyo3(signature = (contraction, max_contraction, stiffness_iterations=StepParams::default().stiffness_iterations, dt=StepParams::default().dt, damping=StepParams::default().damping, gravity=(0.0, 0.0, 0.0), volume_preservation=StepParams::default().volume_preservation))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        contraction: PyReadonlyArray1<f64>,
        max_contraction: f64,
        stiffness_iterations: usize,
        dt: f64,
        damping: f64,
        gravity: (f64, f64, f64),
        volume_preservation: bool,
    ) -> PyResult<()> {
        let c = contraction.as_array().to_vec();
        let params = StepParams {
            max_contraction,
            stiffness_iterations,
            dt,
            damping,
            gravity: [gravity.0, gravity.1, gravity.2],
            volume_preservation,
        };
        let inner = &mut self.inner;
        py.allow_threads(|| inner.step(&c, &params)).map_err(to_py)
    }

    /// Σ signed tet volumes of the current positions (mm³).
    fn tissue_volume(&self) -> f64 {
        self.inner.tissue_volume()
    }

    #[getter]
    fn rest_volume(&self) -> f64 {
        self.inner.rest_volume()
    }
}

fn mat_from(a: &PyReadonlyArray2<f64>, name: &str) -> PyResult<[[f64; 3]; 3]> {
    let v = a.as_array();
    if v.shape() != [3, 3] {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (3, 3), got {:?}",
            v.shape()
        )));
    }
    Ok([
        [v[[0, 0]], v[[0, 1]], v[[0, 2]]],
        [v[[1, 0]], v[[1, 1]], v[[1, 2]]],
        [v[[2, 0]], v[[2, 1]], v[[2, 2]]],
    ])
}

fn mat_to<'py>(py: Python<'py>, m: [[f64; 3]; 3]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((3, 3), m.iter().flatten().copied().collect())
        .expect("3×3")
        .into_pyarray(py)
}

/// The proper rotation nearest to `a` (maximising tr(Rᵀ a)), det +1.
#[pyfunction]
fn nearest_rotation<'py>(py: Python<'py>, a: PyReadonlyArray2<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = mat_from(&a, "a")?;
    Ok(mat_to(py, cardiokin_core::rotation::nearest_rotation(&m)))
}

/// T = s d dᵀ + s^{-1/2}(I − d dᵀ) for a unit fibre d (eq. 2).
#[pyfunction]
fn contraction_tensor<'py>(
    py: Python<'py>,
    fiber: PyReadonlyArray1<f64>,
    s: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let d = fiber.as_array();
    if d.len() != 3 || s.is_nan() || s <= 0.0 {
        return Err(PyValueError::new_err(
            "fiber must have 3 entries and s must be positive",
        ));
    }
    Ok(mat_to(
        py,
        cardiokin_core::contraction::contraction_tensor([d[0], d[1], d[2]], s),
    ))
}

/// c(phase) of the curve through the knots (kind "linear" or "smooth", i.e. PCHIP) at every
/// phase of `at`.
#[pyfunction]
fn curve_values<'py>(
    py: Python<'py>,
    kind: &str,
    phases: PyReadonlyArray1<f64>,
    values: PyReadonlyArray1<f64>,
    at: PyReadonlyArray1<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let kind = match kind {
        "linear" => Kind::Linear,
        "smooth" => Kind::Smooth,
        other => {
            return Err(PyValueError::new_err(format!(
                "curve kind must be 'linear' or 'smooth', got {other:?}"
            )))
        }
    };
    let curve = Curve::new(kind, phases.as_slice()?, values.as_slice()?).map_err(to_py)?;
    Ok(at
        .as_array()
        .iter()
        .map(|&p| curve.eval(p))
        .collect::<Vec<_>>()
        .into_pyarray(py))
}

fn indices_below(name: &str, values: impl Iterator<Item = i64>, n: usize) -> PyResult<Vec<u32>> {
    values
        .map(|v| match u32::try_from(v) {
            Ok(i) if (i as usize) < n => Ok(i),
            _ => Err(PyValueError::new_err(format!(
                "{name} names vertex {v}, but there are {n} points"
            ))),
        })
        .collect()
}

/// Volume (mm³) of the cavity bounded by `triangles` (normals into the cavity) and a fan
/// over each of `loops` (the openings, vertex indices in the surface's edge direction).
#[pyfunction]
fn cavity_volume(
    points: PyReadonlyArray2<f64>,
    triangles: PyReadonlyArray2<i64>,
    loops: Vec<PyReadonlyArray1<i64>>,
) -> PyResult<f64> {
    let x = rows3("points", &points)?;
    let t = triangles.as_array();
    if t.ncols() != 3 {
        return Err(PyValueError::new_err(format!(
            "triangles must have shape (k, 3), got {:?}",
            t.shape()
        )));
    }
    let flat = indices_below("triangles", t.iter().copied(), x.len())?;
    let tris: Vec<[u32; 3]> = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let openings = loops
        .iter()
        .map(|l| indices_below("loops", l.as_array().iter().copied(), x.len()))
        .collect::<PyResult<Vec<_>>>()?;
    let parts: Vec<&[u32]> = openings.iter().map(|l| l.as_slice()).collect();
    Ok(cardiokin_core::cavity::cavity_volume(&x, &tris, &parts))
}

/// The reverse Cuthill–McKee order of a tet mesh: `order[i]` is the vertex to place at i
/// (see `cardiokin_core::reorder`).
#[pyfunction]
fn vertex_order<'py>(
    py: Python<'py>,
    n_vertices: usize,
    tets: PyReadonlyArray2<i64>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let tets = tets4(&tets)?;
    let order = py
        .allow_threads(|| cardiokin_core::reorder::reverse_cuthill_mckee(n_vertices, &tets))
        .map_err(to_py)?;
    Ok(order
        .user_of_internal
        .iter()
        .map(|&u| u as i64)
        .collect::<Vec<_>>()
        .into_pyarray(py))
}

/// The largest index difference between two vertices of one tet.
#[pyfunction]
fn bandwidth(tets: PyReadonlyArray2<i64>) -> PyResult<u32> {
    Ok(cardiokin_core::reorder::bandwidth(&tets4(&tets)?))
}

/// `StepParams::default()` by field name (units s, mm/s²).
#[pyfunction]
fn step_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let p = StepParams::default();
    let out = PyDict::new(py);
    out.set_item("max_contraction", p.max_contraction)?;
    out.set_item("stiffness_iterations", p.stiffness_iterations)?;
    out.set_item("dt", p.dt)?;
    out.set_item("damping", p.damping)?;
    out.set_item("gravity", (p.gravity[0], p.gravity[1], p.gravity[2]))?;
    out.set_item("volume_preservation", p.volume_preservation)?;
    Ok(out)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Solver>()?;
    m.add_function(wrap_pyfunction!(nearest_rotation, m)?)?;
    m.add_function(wrap_pyfunction!(contraction_tensor, m)?)?;
    m.add_function(wrap_pyfunction!(step_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(curve_values, m)?)?;
    m.add_function(wrap_pyfunction!(cavity_volume, m)?)?;
    m.add_function(wrap_pyfunction!(vertex_order, m)?)?;
    m.add_function(wrap_pyfunction!(bandwidth, m)?)?;
    m.add("MIN_PHASE_GAP", cardiokin_core::curve::MIN_PHASE_GAP)?;
    m.add("MAX_REGION_RINGS", cardiokin_core::regions::MAX_REGION_RINGS)?;
    // The name of the target's baseline SIMD level ("sse2" on x86-64), which `isa="baseline"`
    // selects.
    m.add("BASELINE_ISA", Isa::Baseline.name())?;
    Ok(())
}
