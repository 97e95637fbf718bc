//! Regression check for kernel rewrites: runs 24 frames on a few small meshes and writes every
//! frame's positions (f64, little-endian) to a file; `--compare a b` prints the worst distance.
//!
//! Usage: `dump_frames OUT [THREADS [PRECISION [ISA]]]` (f64 and the widest level by default)
//! or `dump_frames --compare A B`.
use cardiokin_core::linalg::{tet_volume, Vec3};
use cardiokin_core::{Isa, Precision, Solver, StepParams, WeightModel};

const FRAMES: usize = 24;

/// Deterministic uniform numbers in [0, 1) (xorshift64).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// An n×n×(n/2) block of cubes, split in 6 (Kuhn) or 5 (checkerboard) tets, jittered, with the
/// vertex numbering optionally shuffled (no locality).
fn block(n: usize, kuhn: bool, jitter: f64, shuffle: bool, seed: u64) -> (Vec<Vec3>, Vec<[u32; 4]>) {
    let (nx, ny, nz) = (n, n, n / 2);
    let mut next = uniform(seed);
    let count = (nx + 1) * (ny + 1) * (nz + 1);
    let mut order: Vec<u32> = (0..count as u32).collect();
    if shuffle {
        for k in (1..count).rev() {
            order.swap(k, (next() * (k + 1) as f64) as usize);
        }
    }
    let id = |i: usize, j: usize, k: usize| order[i + (nx + 1) * (j + (ny + 1) * k)];
    let mut p = vec![[0.0; 3]; count];
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                let g = [i as f64, j as f64 * 1.2, k as f64 * 0.9];
                p[id(i, j, k) as usize] = g.map(|x| 3.0 * x + 3.0 * jitter * (next() - 0.5));
            }
        }
    }
    let mut tets = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c: [u32; 8] = std::array::from_fn(|v| id(i + (v & 1), j + ((v >> 1) & 1), k + (v >> 2)));
                let split: &[[usize; 4]] = if kuhn {
                    &[
                        [0, 1, 3, 7],
                        [0, 3, 2, 7],
                        [0, 2, 6, 7],
                        [0, 6, 4, 7],
                        [0, 4, 5, 7],
                        [0, 5, 1, 7],
                    ]
                } else if (i + j + k) % 2 == 0 {
                    &[[0, 3, 5, 6], [1, 0, 3, 5], [2, 0, 3, 6], [4, 0, 5, 6], [7, 3, 5, 6]]
                } else {
                    &[[1, 2, 4, 7], [0, 1, 2, 4], [3, 1, 2, 7], [5, 1, 4, 7], [6, 2, 4, 7]]
                };
                for t in split {
                    let q = t.map(|v| c[v]);
                    let vol = tet_volume(p[q[0] as usize], p[q[1] as usize], p[q[2] as usize], p[q[3] as usize]);
                    tets.push(if vol < 0.0 { [q[0], q[2], q[1], q[3]] } else { q });
                }
            }
        }
    }
    (p, tets)
}

/// One scenario: mesh, model, per-frame parameters; returns every frame's positions.
fn run(case: usize, threads: usize, precision: Precision, isa: Isa) -> Vec<Vec3> {
    let (kuhn, jitter, shuffle, model) = match case {
        0 => (true, 0.3, false, WeightModel::Anisotropic),
        1 => (false, 0.2, false, WeightModel::Anisotropic),
        2 => (true, 0.25, true, WeightModel::Anisotropic),
        _ => (false, 0.0, true, WeightModel::Isotropic),
    };
    let (p, tets) = block(9, kuhn, jitter, shuffle, 0x9E37_79B9_7F4A_7C15 + case as u64);
    let n = p.len();
    let fibers: Vec<Vec3> = p
        .iter()
        .map(|x| [(0.3 * x[2]).cos(), (0.3 * x[2]).sin(), 0.3 + 0.05 * x[0]])
        .collect();
    let mut next = uniform(17 + case as u64);
    let masses: Vec<f64> = (0..n).map(|_| 1e-3 * (0.5 + next())).collect();
    let mut s = Solver::new(&p, &tets, &fibers, &masses, model, threads).unwrap();
    s.set_precision(precision);
    s.set_isa(isa).unwrap();
    if case == 1 {
        // Clamp the bottom layer, as the heart model clamps its base.
        let fixed: Vec<u8> = p.iter().map(|x| if x[2] < 1.0 { 7 } else { 0 }).collect();
        s.set_fixed(&fixed).unwrap();
        s.set_forces(&vec![[0.0, 0.0, -2e-3]; n]).unwrap();
    }
    let mut out = Vec::with_capacity(n * FRAMES);
    for frame in 0..FRAMES {
        let phase = frame as f64 / FRAMES as f64;
        let c: Vec<f64> = p
            .iter()
            .map(|x| (0.5 - 0.5 * (std::f64::consts::TAU * phase + 0.1 * x[0]).cos()).clamp(0.0, 1.0))
            .collect();
        let params = StepParams {
            max_contraction: 0.3,
            damping: if case == 2 { 0.2 } else { 1.0 },
            gravity: if case == 1 { [0.0, 0.0, -9800.0] } else { [0.0; 3] },
            volume_preservation: case != 3,
            ..Default::default()
        };
        s.step(&c, &params).unwrap();
        out.extend_from_slice(s.positions());
    }
    out
}

fn read(path: &str) -> Vec<f64> {
    let bytes = std::fs::read(path).unwrap();
    bytes
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--compare") {
        let (a, b) = (read(&args[2]), read(&args[3]));
        assert_eq!(a.len(), b.len(), "different lengths");
        let worst = a
            .chunks_exact(3)
            .zip(b.chunks_exact(3))
            .map(|(x, y)| (0..3).map(|k| (x[k] - y[k]).powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        let identical = a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
        println!(
            "worst distance {worst:.3e} mm over {} points; bit-identical: {identical}",
            a.len() / 3
        );
        return;
    }
    let threads: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let precision = args.get(3).map_or(Precision::F64, |p| Precision::parse(p).unwrap());
    let isa = args.get(4).map_or(Isa::best(), |i| Isa::parse(i).unwrap());
    let mut bytes = Vec::new();
    for case in 0..4 {
        for x in run(case, threads, precision, isa).iter().flatten() {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    std::fs::write(&args[1], bytes).unwrap();
}
