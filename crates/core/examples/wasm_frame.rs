//! Frame timing in WebAssembly: the same block mesh as `profile_frame`, driven from a host
//! (`node crates/core/examples/wasm_frame.mjs FILE.wasm N_SIDE FRAMES`) that owns the clock,
//! since wasm32-unknown-unknown has none. Build with
//! `RUSTFLAGS="-C target-feature=+simd128 -C link-arg=--export=setup -C link-arg=--export=frame"
//!  cargo build -p cardiokin-core --release --target wasm32-unknown-unknown --no-default-features
//!  --example wasm_frame`.
use cardiokin_core::{Solver, StepParams, WeightModel};
use std::cell::RefCell;

mod common;

thread_local! {
    static SOLVER: RefCell<Option<Solver>> = const { RefCell::new(None) };
}

/// Builds the n×n×(n/2) Kuhn block of `profile_frame`; returns the vertex count.
#[no_mangle]
pub extern "C" fn setup(n_side: u32) -> u32 {
    let (p, tets, fibers) = common::kuhn_block(n_side as usize);
    let n = p.len();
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
