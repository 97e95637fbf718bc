//! Times frames of a structured block mesh (for profiling the kernel without Python).
//!
//! Usage: `profile_frame N_SIDE THREADS FRAMES [PRECISIONS] [ISAS] [ORDER]`; PRECISIONS and
//! ISAS comma-separated (default `f64` and the widest level); ORDER `block` (the structured
//! numbering, default), `scrambled` (the vertices numbered at random) or `rcm` (scrambled,
//! then numbered by reverse Cuthill–McKee as `cardiokin.Simulation` numbers them). Every
//! precision/level combination gets its own solver and they step in turn, frame by frame, so
//! that a shared machine's load falls on all alike.
use cardiokin_core::reorder::{bandwidth, reverse_cuthill_mckee, Permutation};
use cardiokin_core::{Isa, Precision, Solver, StepParams, WeightModel};

mod common;

fn arg<T: std::str::FromStr>(k: usize, default: T) -> T {
    std::env::args().nth(k).and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// The numbering named by `order` of the block's `n` vertices.
fn numbering(order: &str, n: usize, tets: &[[u32; 4]]) -> Permutation {
    match order {
        "block" => Permutation::identity(n),
        "scrambled" => Permutation::scrambled(n, 1),
        // Scrambled, then RCM: internal vertex i is block vertex scrambled[rcm[i]].
        "rcm" => {
            let scrambled = Permutation::scrambled(n, 1);
            let rcm = reverse_cuthill_mckee(n, &scrambled.renumber(tets)).unwrap();
            let both = rcm
                .user_of_internal
                .iter()
                .map(|&i| scrambled.user_of_internal[i as usize]);
            Permutation::from_order(both.collect()).unwrap()
        }
        other => panic!("ORDER must be block, scrambled or rcm, got {other:?}"),
    }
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
    let order = arg(6, "block".to_string());
    let (p, tets, fibers) = common::kuhn_block(n_side);
    let n = p.len();
    let numbered = numbering(&order, n, &tets);
    let (p, tets, fibers) = (
        numbered.to_internal(&p),
        numbered.renumber(&tets),
        numbered.to_internal(&fibers),
    );
    println!("order {order}: bandwidth {}", bandwidth(&tets));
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
