//! The C ABI of docs/web.md. Every export checks its handle and pointers (null, alignment,
//! and on wasm32 the module's memory bounds), reports failures as a status or a null/NaN
//! result with a message (`ck_error_ptr`/`ck_error_len`), and never unwinds across the ABI.

use std::alloc::{alloc, dealloc, Layout};
use std::cell::RefCell;
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::heart::{label_slot, precision, weight_model, Heart, HeartInput, Params, Vec3};
use cardiokin_core::cavity::cavity_volume;
use cardiokin_core::curve::{Curve, Kind};

const OK: i32 = 0;
const FAILED: i32 = 1;
const ALIGN: usize = 8;

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
    /// Live handles: a freed or made-up handle is refused instead of dereferenced.
    static LIVE: RefCell<Vec<usize>> = const { RefCell::new(Vec::new()) };
}

fn set_error(msg: String) {
    LAST_ERROR.with(|e| *e.borrow_mut() = msg);
}

/// Runs `f`, turning an error (or a panic, where the target unwinds) into a message.
fn guard<T>(what: &str, fallback: T, f: impl FnOnce() -> Result<T, String>) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => v,
        Ok(Err(msg)) => {
            set_error(format!("{what}: {msg}"));
            fallback
        }
        Err(_) => {
            set_error(format!("{what}: internal error"));
            fallback
        }
    }
}

fn status(what: &str, f: impl FnOnce() -> Result<(), String>) -> i32 {
    guard(what, FAILED, || f().map(|()| OK))
}

#[cfg(target_arch = "wasm32")]
fn memory_end() -> usize {
    core::arch::wasm32::memory_size(0) * 65536
}

#[cfg(not(target_arch = "wasm32"))]
fn memory_end() -> usize {
    usize::MAX
}

/// The `len` elements at `ptr` as a slice, after checking what can be checked.
///
/// # Safety
/// The caller (the host) promises that `ptr` points to `len` initialised elements it
/// owns; what is checked here is null, alignment and (on wasm32) the memory bounds.
unsafe fn slice<'a, T>(name: &str, ptr: *const T, len: usize) -> Result<&'a [T], String> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(format!("{name} is a null pointer"));
    }
    if !(ptr as usize).is_multiple_of(std::mem::align_of::<T>()) {
        return Err(format!(
            "{name} at {} is not aligned to {} bytes",
            ptr as usize,
            std::mem::align_of::<T>()
        ));
    }
    let bytes = len
        .checked_mul(std::mem::size_of::<T>())
        .filter(|&b| b <= isize::MAX as usize)
        .ok_or_else(|| format!("{name}: {len} elements overflow the address space"))?;
    match (ptr as usize).checked_add(bytes) {
        Some(end) if end <= memory_end() => Ok(std::slice::from_raw_parts(ptr, len)),
        _ => Err(format!(
            "{name}: {len} elements at {} run past the memory",
            ptr as usize
        )),
    }
}

/// A live heart behind a handle, or an error naming the handle.
///
/// # Safety
/// Live handles come from `ck_heart_new`; the host must not use one concurrently.
unsafe fn heart<'a>(h: *mut Heart) -> Result<&'a mut Heart, String> {
    let live = LIVE.with(|l| l.borrow().contains(&(h as usize)));
    if !live {
        return Err(format!("{} is not a live heart handle", h as usize));
    }
    Ok(&mut *h)
}

/// `count · per` without wrapping (usize is 32 bits on wasm32).
fn elements(name: &str, count: usize, per: usize) -> Result<usize, String> {
    count
        .checked_mul(per)
        .ok_or_else(|| format!("{name}: {count} × {per} elements overflow"))
}

fn vec3s(flat: &[f64]) -> Vec<Vec3> {
    flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

// -- memory -------------------------------------------------------------------------------

/// `bytes` of 8-byte aligned memory for the host to fill; null on failure.
#[no_mangle]
pub extern "C" fn ck_alloc(bytes: usize) -> *mut u8 {
    guard("ck_alloc", std::ptr::null_mut(), || {
        let layout = Layout::from_size_align(bytes.max(1), ALIGN).map_err(|e| e.to_string())?;
        // SAFETY: the layout has a non-zero size.
        let ptr = unsafe { alloc(layout) };
        if ptr.is_null() {
            return Err(format!("out of memory for {bytes} bytes"));
        }
        Ok(ptr)
    })
}

/// Gives back memory from `ck_alloc(bytes)` (the same `bytes`).
///
/// # Safety
/// `ptr` must come from `ck_alloc(bytes)` and not have been freed.
#[no_mangle]
pub unsafe extern "C" fn ck_free(ptr: *mut u8, bytes: usize) {
    if ptr.is_null() {
        return;
    }
    if let Ok(layout) = Layout::from_size_align(bytes.max(1), ALIGN) {
        dealloc(ptr, layout);
    }
}

#[no_mangle]
pub extern "C" fn ck_error_ptr() -> *const u8 {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

#[no_mangle]
pub extern "C" fn ck_error_len() -> usize {
    LAST_ERROR.with(|e| e.borrow().len())
}

// -- the heart ----------------------------------------------------------------------------

/// Builds a heart from the model arrays (n vertices, m tets); null on error.
///
/// # Safety
/// Each pointer must point to its array (3n, 4m, 3n, n, n, n elements).
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn ck_heart_new(
    rest: *const f64,
    n: u32,
    tets: *const u32,
    m: u32,
    fibers: *const f64,
    masses: *const f64,
    labels: *const u8,
    delay: *const f64,
    weights: u32,
) -> *mut Heart {
    guard("ck_heart_new", std::ptr::null_mut(), || {
        let (n, m) = (n as usize, m as usize);
        let rest = vec3s(slice("rest", rest, elements("rest", n, 3)?)?);
        let tets: Vec<[u32; 4]> = slice("tets", tets, elements("tets", m, 4)?)?
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect();
        let fibers = vec3s(slice("fibers", fibers, elements("fibers", n, 3)?)?);
        let input = HeartInput {
            rest: &rest,
            tets: &tets,
            fibers: &fibers,
            masses: slice("masses", masses, n)?,
            labels: slice("labels", labels, n)?,
            delay: slice("delay", delay, n)?,
        };
        let heart = Box::into_raw(Box::new(Heart::new(input, weight_model(weights)?)?));
        LIVE.with(|l| l.borrow_mut().push(heart as usize));
        Ok(heart)
    })
}

/// Frees a heart (an unknown handle is ignored).
///
/// # Safety
/// `h` must not be in use by the host elsewhere.
#[no_mangle]
pub unsafe extern "C" fn ck_heart_free(h: *mut Heart) {
    let known = LIVE.with(|l| {
        let mut l = l.borrow_mut();
        let at = l.iter().position(|&p| p == h as usize);
        at.map(|i| l.swap_remove(i)).is_some()
    });
    if known {
        drop(Box::from_raw(h));
    }
}

/// A label's curve (kind 0 linear, 1 smooth; label 255 = the default curve).
///
/// # Safety
/// `phases` and `values` must point to `k` numbers each.
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_curve(
    h: *mut Heart,
    label: u32,
    kind: u32,
    phases: *const f64,
    values: *const f64,
    k: u32,
) -> i32 {
    status("ck_heart_set_curve", || {
        let heart = heart(h)?;
        heart.set_curve(label, abi_curve(kind, phases, values, k)?)
    })
}

/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_excluded(h: *mut Heart, label: u32, excluded: u32) -> i32 {
    status("ck_heart_set_excluded", || heart(h)?.set_excluded(label, excluded != 0))
}

/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_params(
    h: *mut Heart,
    max_contraction: f64,
    iterations: u32,
    dt: f64,
    damping: f64,
    cycle: f64,
    volume_preservation: u32,
) -> i32 {
    let p = step_params(max_contraction, iterations, dt, damping, cycle, volume_preservation);
    status("ck_heart_set_params", || heart(h)?.set_params(p))
}

/// The step parameters as the ABI passes them (`volume_preservation`: 0 off, else on).
fn step_params(
    max_contraction: f64,
    iterations: u32,
    dt: f64,
    damping: f64,
    cycle: f64,
    volume_preservation: u32,
) -> Params {
    Params {
        max_contraction,
        iterations,
        dt,
        damping,
        cycle,
        volume_preservation: volume_preservation != 0,
    }
}

/// Checks step parameters as `ck_heart_set_params` does, without a heart: a page whose
/// solver runs in a worker refuses bad input at once, with the core's own message.
#[no_mangle]
pub extern "C" fn ck_check_params(
    max_contraction: f64,
    iterations: u32,
    dt: f64,
    damping: f64,
    cycle: f64,
    volume_preservation: u32,
) -> i32 {
    let p = step_params(max_contraction, iterations, dt, damping, cycle, volume_preservation);
    status("ck_heart_set_params", || p.check())
}

/// Checks a curve for `label` as `ck_heart_set_curve` does, without a heart.
///
/// # Safety
/// `phases` and `values` must each hold `k` numbers.
#[no_mangle]
pub unsafe extern "C" fn ck_check_curve(label: u32, kind: u32, phases: *const f64, values: *const f64, k: u32) -> i32 {
    status("ck_heart_set_curve", || {
        label_slot(label)?;
        abi_curve(kind, phases, values, k).map(|_| ())
    })
}

/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_weights(h: *mut Heart, weights: u32) -> i32 {
    status("ck_heart_set_weights", || heart(h)?.set_weights(weight_model(weights)?))
}

/// Regions of `rings` rings of neighbours (1, the paper's, for a new heart; at most
/// `cardiokin_core::regions::MAX_REGION_RINGS`), keeping the state.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_region_rings(h: *mut Heart, rings: u32) -> i32 {
    status("ck_heart_set_region_rings", || {
        heart(h)?.set_region_rings(rings as usize)
    })
}

/// The region rings of a heart, −1 for a bad handle.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_region_rings(h: *mut Heart) -> i32 {
    heart(h).map_or(-1, |h| h.region_rings() as i32)
}

/// Splits the fibre's expansion at the transmural share β ∈ [0, 1] about `normals`, 3 numbers
/// per vertex (β = 1/2, the paper's and a new heart's, ignores them), keeping the state.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused); `normals` must point to 3n
/// numbers, n the heart's vertex count.
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_transmural_share(h: *mut Heart, share: f64, normals: *const f64) -> i32 {
    status("ck_heart_set_transmural_share", || {
        let heart = heart(h)?;
        let n = heart.n_vertices();
        let flat = slice("normals", normals, elements("normals", n, 3)?)?;
        heart.set_transmural_share(share, &vec3s(flat))
    })
}

/// A^mc per vertex (n numbers, each in [0, 1)) in place of the parameters' one, as a
/// regional `[contraction]` gives it; a null pointer returns to the parameters' A^mc.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused); `values` must be null or
/// point to n numbers, n the heart's vertex count.
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_vertex_max_contraction(h: *mut Heart, values: *const f64) -> i32 {
    status("ck_heart_set_vertex_max_contraction", || {
        let heart = heart(h)?;
        if values.is_null() {
            return heart.set_vertex_max_contraction(None);
        }
        let n = heart.n_vertices();
        heart.set_vertex_max_contraction(Some(slice("values", values, n)?))
    })
}

/// The transmural share β of a heart, NaN for a bad handle.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_transmural_share(h: *mut Heart) -> f64 {
    heart(h).map_or(f64::NAN, |h| h.transmural_share())
}

/// Switches the shape matching to f32 (0, a new heart's) or f64 (1), keeping the state.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_precision(h: *mut Heart, code: u32) -> i32 {
    status("ck_heart_set_precision", || {
        heart(h)?.set_precision(precision(code)?);
        Ok(())
    })
}

/// 0 for f32, 1 for f64, −1 for a bad handle.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_precision(h: *mut Heart) -> i32 {
    match heart(h) {
        Ok(heart) => match heart.precision() {
            cardiokin_core::Precision::F32 => 0,
            cardiokin_core::Precision::F64 => 1,
        },
        Err(_) => -1,
    }
}

/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_step(h: *mut Heart) -> i32 {
    status("ck_heart_step", || heart(h)?.step())
}

/// The pericardium and anchors (docs/algorithm.md, "Supports"): `k` rest surface triangles
/// (3k vertex indices), `ns` sliding vertices on them with a `stiffness` each, `na` anchored
/// vertices with `anchor_stiffness` (per frame, in [0, 1]), `np` of them placing the heart.
/// Replaces any earlier supports.
///
/// # Safety
/// `surface`, `sliding`, `stiffness`, `anchored` and `placing` must point to 3k, ns, ns, na
/// and np numbers.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn ck_heart_set_supports(
    h: *mut Heart,
    surface: *const u32,
    k: u32,
    sliding: *const u32,
    ns: u32,
    stiffness: *const f64,
    anchored: *const u32,
    na: u32,
    anchor_stiffness: f64,
    placing: *const u32,
    np: u32,
) -> i32 {
    status("ck_heart_set_supports", || {
        let heart = heart(h)?;
        let tris: Vec<[u32; 3]> = slice("surface", surface, elements("surface", k as usize, 3)?)?
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let sliding = slice("sliding", sliding, ns as usize)?;
        let stiffness = slice("stiffness", stiffness, ns as usize)?;
        let anchored = slice("anchored", anchored, na as usize)?;
        let placing = slice("placing", placing, np as usize)?;
        heart.set_supports(&tris, sliding, stiffness, anchored, anchor_stiffness, placing)
    })
}

/// Removes the supports (the heart floats).
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_clear_supports(h: *mut Heart) -> i32 {
    status("ck_heart_clear_supports", || {
        heart(h)?.clear_supports();
        Ok(())
    })
}

/// The time (s); NaN for an unknown handle.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_time(h: *mut Heart) -> f64 {
    guard("ck_heart_time", f64::NAN, || Ok(heart(h)?.time()))
}

/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_time(h: *mut Heart, t: f64) -> i32 {
    status("ck_heart_set_time", || heart(h)?.set_time(t))
}

/// 3n positions (mm), valid until the next call into the module; null for an unknown
/// handle.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_positions(h: *mut Heart) -> *const f64 {
    guard("ck_heart_positions", std::ptr::null(), || {
        Ok(heart(h)?.positions().as_ptr() as *const f64)
    })
}

/// n contraction values of the last frame.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_contraction(h: *mut Heart) -> *const f64 {
    guard("ck_heart_contraction", std::ptr::null(), || {
        Ok(heart(h)?.contraction().as_ptr())
    })
}

/// External force (µN) on one vertex, kept until changed.
///
/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_set_force(h: *mut Heart, vertex: u32, fx: f64, fy: f64, fz: f64) -> i32 {
    status("ck_heart_set_force", || heart(h)?.set_force(vertex, [fx, fy, fz]))
}

/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_clear_forces(h: *mut Heart) -> i32 {
    status("ck_heart_clear_forces", || {
        heart(h)?.clear_forces();
        Ok(())
    })
}

/// # Safety
/// `h` must be a handle from `ck_heart_new` (others are refused).
#[no_mangle]
pub unsafe extern "C" fn ck_heart_reset(h: *mut Heart) -> i32 {
    status("ck_heart_reset", || {
        heart(h)?.reset();
        Ok(())
    })
}

// -- stateless helpers ----------------------------------------------------------------------

/// The curve of `k` knots at `phases` and `values` (kind 0 linear, 1 smooth), checked.
///
/// # Safety
/// `phases` and `values` must point to `k` numbers each (null, alignment and bounds are
/// checked).
unsafe fn abi_curve(kind: u32, phases: *const f64, values: *const f64, k: u32) -> Result<Curve, String> {
    let (phases, values) = (
        slice("phases", phases, k as usize)?,
        slice("values", values, k as usize)?,
    );
    Kind::from_code(kind)
        .and_then(|kind| Curve::new(kind, phases, values))
        .map_err(|e| e.to_string())
}

/// A curve's value at `phase`; NaN (with a message) for invalid knots.
///
/// # Safety
/// `phases` and `values` must point to `k` numbers each.
#[no_mangle]
pub unsafe extern "C" fn ck_curve_eval(kind: u32, phases: *const f64, values: *const f64, k: u32, phase: f64) -> f64 {
    guard("ck_curve_eval", f64::NAN, || {
        Ok(abi_curve(kind, phases, values, k)?.eval(phase))
    })
}

/// Closed cavity volume (mm³) of `k` triangles and `n_loops` openings (their vertex
/// lists one after the other in `loops`, `loop_lengths` long); NaN on error.
///
/// # Safety
/// `positions` must hold every vertex the triangles and loops name, 3 numbers each.
#[no_mangle]
pub unsafe extern "C" fn ck_cavity_volume(
    positions: *const f64,
    tris: *const u32,
    k: u32,
    loops: *const u32,
    loop_lengths: *const u32,
    n_loops: u32,
) -> f64 {
    guard("ck_cavity_volume", f64::NAN, || {
        let flat = slice("tris", tris, elements("tris", k as usize, 3)?)?;
        let lengths = slice("loop_lengths", loop_lengths, n_loops as usize)?;
        let total = lengths
            .iter()
            .try_fold(0usize, |sum, &l| sum.checked_add(l as usize))
            .ok_or("loop_lengths overflow")?;
        let loop_flat = slice("loops", loops, total)?;
        // Every index is then in range: the positions are checked to hold them all.
        let n = flat.iter().chain(loop_flat).map(|&v| v as usize + 1).max().unwrap_or(0);
        let x = vec3s(slice("positions", positions, elements("positions", n, 3)?)?);
        let tris: Vec<[u32; 3]> = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let mut parts = Vec::with_capacity(lengths.len());
        let mut start = 0;
        for &l in lengths {
            parts.push(&loop_flat[start..start + l as usize]);
            start += l as usize;
        }
        Ok(cavity_volume(&x, &tris, &parts))
    })
}
