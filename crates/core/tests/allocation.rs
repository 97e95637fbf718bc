//! A frame allocates nothing: every buffer the step needs is made when the solver is set up
//! (docs/performance.md). Counted by a global allocator around whole frames, in both
//! precisions, on one and two threads, with the supports, forces and the volume correction
//! on. On several threads the frame is handed to the thread pool once (`Pool::run`), and the
//! pool's injection queue allocates one block per 63 jobs: one allocation per 63 frames,
//! none of them the core's. This file holds one test, so no other test allocates while it
//! counts.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use cardiokin_core::{Precision, Solver, StepParams, SupportSpec, WeightModel};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.alloc(layout)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// An n×n×n grid of unit cubes, six tets each (Kuhn), positively oriented.
fn grid(n: usize) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let m = n + 1;
    let id = |i: usize, j: usize, k: usize| (i + m * (j + m * k)) as u32;
    let mut points = Vec::new();
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                points.push([i as f64, j as f64, k as f64]);
            }
        }
    }
    let mut tets = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                for axes in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
                    let mut c = [i, j, k];
                    let mut path = vec![id(c[0], c[1], c[2])];
                    for a in axes {
                        c[a] += 1;
                        path.push(id(c[0], c[1], c[2]));
                    }
                    let x = |v: u32| points[v as usize];
                    let e = |a: u32| [0, 1, 2].map(|d| x(a)[d] - x(path[0])[d]);
                    let (u, v, w) = (e(path[1]), e(path[2]), e(path[3]));
                    let det = u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
                        + u[2] * (v[0] * w[1] - v[1] * w[0]);
                    if det < 0.0 {
                        path.swap(2, 3);
                    }
                    tets.push([path[0], path[1], path[2], path[3]]);
                }
            }
        }
    }
    (points, tets)
}

#[test]
fn a_frame_allocates_nothing() {
    let (points, tets) = grid(6);
    let n = points.len();
    let fibers: Vec<[f64; 3]> = (0..n).map(|i| [1.0, (i as f64 * 0.37).sin(), 0.3]).collect();
    let contraction: Vec<f64> = (0..n).map(|i| (i % 7) as f64 / 7.0).collect();
    let forces: Vec<[f64; 3]> = (0..n).map(|i| [(i as f64).sin(), 0.0, 1.0]).collect();
    let params = StepParams {
        max_contraction: 0.4,
        damping: 0.5,
        ..Default::default()
    };
    // Every solver is built (and its pool started) before any is counted, and all live to the
    // end: a pool's threads starting or ending would allocate inside another's count.
    let cases: Vec<(Precision, usize)> = [Precision::F32, Precision::F64]
        .into_iter()
        .flat_map(|p| [(p, 1), (p, 2)])
        .collect();
    let mut solvers: Vec<Solver> = cases
        .iter()
        .map(|&(precision, threads)| {
            let mut s = Solver::new(
                &points,
                &tets,
                &fibers,
                &vec![1e-3; n],
                WeightModel::Anisotropic,
                threads,
            )
            .unwrap();
            s.set_precision(precision);
            // The bottom face slides on itself; the top corner holds and places the block.
            let bottom: Vec<u32> = (0..n as u32).filter(|&i| points[i as usize][2] == 0.0).collect();
            let surface: Vec<[u32; 3]> = s
                .boundary_faces()
                .iter()
                .filter(|f| f.iter().all(|&v| points[v as usize][2] == 0.0))
                .copied()
                .collect();
            let top = [(n - 1) as u32];
            let stiffness = vec![0.5; bottom.len()];
            let spec = SupportSpec {
                surface: &surface,
                sliding: &bottom,
                sliding_stiffness: &stiffness,
                anchored: &top,
                anchor_stiffness: 0.5,
                placing: &top,
            };
            s.set_supports(Some(&spec)).unwrap();
            s.set_forces(&forces).unwrap();
            for _ in 0..3 {
                s.step(&contraction, &params).unwrap(); // the pool's threads start
            }
            s
        })
        .collect();
    const FRAMES: usize = 200;
    for (s, &(precision, threads)) in solvers.iter_mut().zip(&cases) {
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for _ in 0..FRAMES {
            s.step(&contraction, &params).unwrap();
        }
        let during = ALLOCATIONS.load(Ordering::SeqCst) - before;
        // One thread: none. Two: the pool's queue blocks (63 jobs each), one job a frame.
        let allowed = if threads == 1 { 0 } else { FRAMES.div_ceil(63) };
        assert!(
            during <= allowed,
            "{during} allocations in {FRAMES} frames ({precision:?}, {threads} threads; at most {allowed})"
        );
    }
}
