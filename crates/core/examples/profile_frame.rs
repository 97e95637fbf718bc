//! Times frames of a structured block mesh (for profiling the kernel without Python).
use cardiokin_core::{Solver, StepParams, WeightModel};

fn main() {
    let n_side: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let threads: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let (nx, ny, nz) = (n_side, n_side, n_side / 2);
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
                let c = |a: usize, b: usize, d: usize| id(i + a, j + b, k + d);
                // Kuhn split (6 tets) is fine for timing.
                let cube = [
                    c(0, 0, 0),
                    c(1, 0, 0),
                    c(0, 1, 0),
                    c(1, 1, 0),
                    c(0, 0, 1),
                    c(1, 0, 1),
                    c(0, 1, 1),
                    c(1, 1, 1),
                ];
                for t in [
                    [0, 1, 3, 7],
                    [0, 3, 2, 7],
                    [0, 2, 6, 7],
                    [0, 6, 4, 7],
                    [0, 4, 5, 7],
                    [0, 5, 1, 7],
                ] {
                    let q = t.map(|v| cube[v]);
                    let vol = cardiokin_core::linalg::tet_volume(
                        p[q[0] as usize],
                        p[q[1] as usize],
                        p[q[2] as usize],
                        p[q[3] as usize],
                    );
                    tets.push(if vol < 0.0 { [q[0], q[2], q[1], q[3]] } else { q });
                }
            }
        }
    }
    let n = p.len();
    let fibers: Vec<[f64; 3]> = (0..n).map(|i| [1.0, (i as f64 * 0.1).sin(), 0.2]).collect();
    let t0 = std::time::Instant::now();
    let mut s = Solver::new(&p, &tets, &fibers, &vec![1e-3; n], WeightModel::Anisotropic, threads).unwrap();
    let setup = t0.elapsed().as_secs_f64();
    let c = vec![0.8; n];
    let params = StepParams {
        max_contraction: 0.5,
        ..Default::default()
    };
    let frames: usize = std::env::args().nth(3).and_then(|s| s.parse().ok()).unwrap_or(30);
    // Median and minimum over frames: on a shared machine the mean carries other processes'
    // load, and the minimum is the closest to the undisturbed cost.
    let mut times: Vec<f64> = (0..frames)
        .map(|_| {
            let t0 = std::time::Instant::now();
            s.step(&c, &params).unwrap();
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let (ms, best) = (times[frames / 2], times[0]);
    let pairs = s.regions().members.len();
    println!(
        "vertices {n} pairs/vertex {:.1} setup {setup:.3} s  median {ms:.2} min {best:.2} ms/frame  {:.2} ns/pair/iter  {} B/vertex",
        pairs as f64 / n as f64,
        ms * 1e6 / (pairs * 10) as f64,
        s.memory_bytes() / n
    );
}
