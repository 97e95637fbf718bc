//! Frame timing in WebAssembly: the same block mesh as `profile_frame`, driven from a host
//! (`node crates/core/examples/wasm_frame.mjs FILE.wasm N_SIDE FRAMES`) that owns the clock,
//! since wasm32-unknown-unknown has none. Build with
//! `RUSTFLAGS="-C target-feature=+simd128 -C link-arg=--export=setup -C link-arg=--export=frame"
//!  cargo build -p cardiokin-core --release --target wasm32-unknown-unknown --no-default-features
//!  --example wasm_frame`.
use cardiokin_core::linalg::tet_volume;
use cardiokin_core::{Solver, StepParams, WeightModel};
use std::cell::RefCell;

thread_local! {
    static SOLVER: RefCell<Option<Solver>> = const { RefCell::new(None) };
}

/// Builds the n×n×(n/2) Kuhn block of `profile_frame`; returns the vertex count.
#[no_mangle]
pub extern "C" fn setup(n_side: u32) -> u32 {
    let (nx, ny, nz) = (n_side as usize, n_side as usize, n_side as usize / 2);
    let id = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
    let mut p = Vec::new();
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                p.push([i as f64, j as f64, k as f64]);
            }
        }
    }
    let mut tets = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c: [u32; 8] = std::array::from_fn(|v| id(i + (v & 1), j + ((v >> 1) & 1), k + (v >> 2)));
                for t in [
                    [0, 1, 3, 7],
                    [0, 3, 2, 7],
                    [0, 2, 6, 7],
                    [0, 6, 4, 7],
                    [0, 4, 5, 7],
                    [0, 5, 1, 7],
                ] {
                    let q = t.map(|v| c[v]);
                    let vol = tet_volume(p[q[0] as usize], p[q[1] as usize], p[q[2] as usize], p[q[3] as usize]);
                    tets.push(if vol < 0.0 { [q[0], q[2], q[1], q[3]] } else { q });
                }
            }
        }
    }
    let n = p.len();
    let fibers: Vec<[f64; 3]> = (0..n).map(|i| [1.0, (i as f64 * 0.1).sin(), 0.2]).collect();
    let s = Solver::new(&p, &tets, &fibers, &vec![1e-3; n], WeightModel::Anisotropic, 1).unwrap();
    SOLVER.with(|cell| *cell.borrow_mut() = Some(s));
    n as u32
}

/// One frame at contraction 0.8 everywhere; returns x of vertex 0 so that the work is kept.
#[no_mangle]
pub extern "C" fn frame() -> f64 {
    SOLVER.with(|cell| {
        let mut guard = cell.borrow_mut();
        let s = guard.as_mut().expect("setup first");
        let c = vec![0.8; s.n_vertices()];
        let params = StepParams {
            max_contraction: 0.5,
            ..Default::default()
        };
        s.step(&c, &params).unwrap();
        s.positions()[0][0]
    })
}

fn main() {}
