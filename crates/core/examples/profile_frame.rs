//! Times frames of a structured block mesh (for profiling the kernel without Python).
//!
//! Usage: `profile_frame N_SIDE THREADS FRAMES [PRECISIONS] [ISAS]`, the last two
//! comma-separated (default `f64` and the widest level). Every combination gets its own solver
//! and they step in turn, frame by frame, so that a shared machine's load falls on all alike.
use cardiokin_core::{Isa, Precision, Solver, StepParams, WeightModel};

mod common;

fn arg<T: std::str::FromStr>(k: usize, default: T) -> T {
    std::env::args().nth(k).and_then(|s| s.parse().ok()).unwrap_or(default)
}

fn main() {
    let (n_side, threads, frames) = (arg(1, 20usize), arg(2, 1usize), arg(3, 30usize));
    let precisions: Vec<Precision> = arg(4, "f64".to_string())
        .split(',')
        .map(|p| Precision::parse(p).unwrap())
        .collect();
    let isas: Vec<Isa> = arg(5, Isa::best().name().to_string())
        .split(',')
        .map(|i| Isa::parse(i).unwrap())
        .collect();
    let (p, tets, fibers) = common::kuhn_block(n_side);
    let n = p.len();
    let mut runs: Vec<(Solver, f64, Vec<f64>)> = Vec::new();
    for &precision in &precisions {
        for &isa in &isas {
            let t0 = std::time::Instant::now();
            let mut s = Solver::new(&p, &tets, &fibers, &vec![1e-3; n], WeightModel::Anisotropic, threads).unwrap();
            s.set_precision(precision);
            s.set_isa(isa).unwrap();
            runs.push((s, t0.elapsed().as_secs_f64(), Vec::new()));
        }
    }
    let c = vec![0.8; n];
    let params = StepParams {
        max_contraction: 0.5,
        ..Default::default()
    };
    for _ in 0..frames {
        for (s, _, times) in &mut runs {
            let t0 = std::time::Instant::now();
            s.step(&c, &params).unwrap();
            times.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    // Median and minimum over frames: on a shared machine the mean carries other processes'
    // load, and the minimum is the closest to the undisturbed cost.
    for (s, setup, times) in &mut runs {
        times.sort_by(f64::total_cmp);
        let (ms, best) = (times[frames / 2], times[0]);
        let pairs = s.regions().members.len();
        println!(
            "vertices {n} {} {} threads {} pairs/vertex {:.1} setup {setup:.3} s  median {ms:.2} min {best:.2} ms/frame  {:.2} ns/pair/iter  {} B/vertex",
            s.precision().name(),
            s.isa().name(),
            s.threads(),
            pairs as f64 / n as f64,
            best * 1e6 / (pairs * 10) as f64,
            s.memory_bytes() / n
        );
    }
}
