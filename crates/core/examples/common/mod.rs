//! The timing mesh the examples share: an n×n×(n/2) block of unit cubes, each split into six
//! tets (Kuhn), with a smoothly varying fibre. Not an example itself (no `main.rs`).
use cardiokin_core::linalg::{tet_volume, Vec3};

/// Kuhn's six tets of a cube, by corner index bits (x = 1, y = 2, z = 4).
const KUHN: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 3, 2, 7],
    [0, 2, 6, 7],
    [0, 6, 4, 7],
    [0, 4, 5, 7],
    [0, 5, 1, 7],
];

/// (points, positively oriented tets, fibres) of the block with `n_side` cubes along x and y.
pub fn kuhn_block(n_side: usize) -> (Vec<Vec3>, Vec<[u32; 4]>, Vec<Vec3>) {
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
                let c: [u32; 8] = std::array::from_fn(|v| id(i + (v & 1), j + ((v >> 1) & 1), k + (v >> 2)));
                for t in KUHN {
                    let q = t.map(|v| c[v]);
                    let vol = tet_volume(p[q[0] as usize], p[q[1] as usize], p[q[2] as usize], p[q[3] as usize]);
                    tets.push(if vol < 0.0 { [q[0], q[2], q[1], q[3]] } else { q });
                }
            }
        }
    }
    let fibers = (0..p.len()).map(|i| [1.0, (i as f64 * 0.1).sin(), 0.2]).collect();
    (p, tets, fibers)
}
