//! Times frames of a structured block mesh (for profiling the kernel without Python):
//! `profile_frame N_SIDE THREADS FRAMES [ORDER]`, ORDER `block` (the structured numbering,
//! default), `scrambled` (the vertices numbered at random) or `rcm` (scrambled, then
//! numbered by reverse Cuthill–McKee as `cardiokin.Simulation` numbers them).
use cardiokin_core::reorder::{bandwidth, reverse_cuthill_mckee, Permutation};
use cardiokin_core::{Solver, StepParams, WeightModel};

mod common;

fn main() {
    let n_side: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let threads: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let order = std::env::args().nth(4).unwrap_or_else(|| "block".into());
    let (p, tets, fibers) = common::kuhn_block(n_side);
    let n = p.len();
    let numbering = match order.as_str() {
        "block" => Permutation::identity(n),
        "scrambled" => Permutation::scrambled(n, 1),
        // Scrambled, then RCM: internal vertex i is block vertex scrambled[rcm[i]].
        "rcm" => {
            let scrambled = Permutation::scrambled(n, 1);
            let rcm = reverse_cuthill_mckee(n, &scrambled.renumber(&tets)).unwrap();
            let both = rcm
                .user_of_internal
                .iter()
                .map(|&i| scrambled.user_of_internal[i as usize]);
            Permutation::from_order(both.collect()).unwrap()
        }
        other => panic!("ORDER must be block, scrambled or rcm, got {other:?}"),
    };
    let (p, tets, fibers) = (
        numbering.to_internal(&p),
        numbering.renumber(&tets),
        numbering.to_internal(&fibers),
    );
    println!("order {order}: bandwidth {}", bandwidth(&tets));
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
