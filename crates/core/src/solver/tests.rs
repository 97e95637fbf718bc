use super::*;
use crate::contraction::{fiber_scaling, orthotropic_tensor};
use crate::linalg::{det, transpose};
use crate::rotation::quaternion_to_matrix;

/// An nx×ny×nz block of unit cubes split into 5 tets in a checkerboard (no handedness).
fn block(nx: usize, ny: usize, nz: usize) -> (Vec<Vec3>, Vec<[u32; 4]>) {
    let id = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
    let mut p = Vec::new();
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                p.push([i as f64 * 2.0, j as f64 * 1.5, k as f64]);
            }
        }
    }
    let mut tets = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let c = |a: usize, b: usize, d: usize| id(i + a, j + b, k + d);

                let even = (i + j + k) % 2 == 0;
                let corners: [[u32; 4]; 5] = if even {
                    [
                        [c(0, 0, 0), c(1, 1, 0), c(1, 0, 1), c(0, 1, 1)],
                        [c(1, 0, 0), c(0, 0, 0), c(1, 1, 0), c(1, 0, 1)],
                        [c(0, 1, 0), c(0, 0, 0), c(1, 1, 0), c(0, 1, 1)],
                        [c(0, 0, 1), c(0, 0, 0), c(1, 0, 1), c(0, 1, 1)],
                        [c(1, 1, 1), c(1, 1, 0), c(1, 0, 1), c(0, 1, 1)],
                    ]
                } else {
                    [
                        [c(1, 0, 0), c(0, 1, 0), c(0, 0, 1), c(1, 1, 1)],
                        [c(0, 0, 0), c(1, 0, 0), c(0, 1, 0), c(0, 0, 1)],
                        [c(1, 1, 0), c(1, 0, 0), c(0, 1, 0), c(1, 1, 1)],
                        [c(1, 0, 1), c(1, 0, 0), c(0, 0, 1), c(1, 1, 1)],
                        [c(0, 1, 1), c(0, 1, 0), c(0, 0, 1), c(1, 1, 1)],
                    ]
                };
                for t in corners {
                    let v = tet_volume(p[t[0] as usize], p[t[1] as usize], p[t[2] as usize], p[t[3] as usize]);
                    tets.push(if v < 0.0 { [t[0], t[2], t[1], t[3]] } else { t });
                }
            }
        }
    }
    (p, tets)
}

fn solver(model: WeightModel, threads: usize) -> Solver {
    let (p, tets) = block(4, 3, 3);
    let n = p.len();
    let fibers: Vec<Vec3> = (0..n).map(|i| [1.0, (i as f64 * 0.37).sin(), 0.3]).collect();
    Solver::new(&p, &tets, &fibers, &vec![1e-3; n], model, threads).unwrap()
}

fn max_diff(a: &[Vec3], b: &[Vec3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| norm(sub(*x, *y))).fold(0.0, f64::max)
}

#[test]
fn zero_contraction_keeps_the_rest_shape() {
    for model in [WeightModel::Anisotropic, WeightModel::Isotropic] {
        let mut s = solver(model, 1);
        let rest = s.positions().to_vec();
        let zero = vec![0.0; s.n_vertices()];
        for _ in 0..20 {
            s.step(
                &zero,
                &StepParams {
                    max_contraction: 0.5,
                    ..Default::default()
                },
            )
            .unwrap();
        }
        assert!(max_diff(s.positions(), &rest) < 1e-10);
    }
}

#[test]
fn rigid_motion_stays_rigid() {
    let mut s = solver(WeightModel::Anisotropic, 1);
    let r = quaternion_to_matrix({
        let q = [0.8f64, 0.3, -0.4, 0.33];
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        q.map(|x| x / n)
    });
    let moved: Vec<Vec3> = s
        .positions()
        .iter()
        .map(|&x| add(mat_vec(&r, x), [5.0, -2.0, 1.0]))
        .collect();
    s.set_state(&moved, &vec![[0.0; 3]; moved.len()]).unwrap();
    let zero = vec![0.0; s.n_vertices()];
    for _ in 0..10 {
        s.step(&zero, &StepParams::default()).unwrap();
    }
    assert!(max_diff(s.positions(), &moved) < 1e-10);
}

#[test]
fn contraction_keeps_volume_when_corrected() {
    let mut s = solver(WeightModel::Anisotropic, 1);
    let c = vec![1.0; s.n_vertices()];
    for _ in 0..10 {
        s.step(
            &c,
            &StepParams {
                max_contraction: 0.4,
                ..Default::default()
            },
        )
        .unwrap();
    }
    // Integration with ζ = 1 lands exactly on the corrected goal.
    assert!((s.tissue_volume() / s.rest_volume() - 1.0).abs() < 1e-10);
}

/// Five frames of a delayed contraction with little damping (the state carries over) from a
/// solver in `precision` on `isa` with `threads`.
fn five_frames(precision: Precision, isa: Isa, threads: usize) -> Vec<Vec3> {
    let mut s = solver(WeightModel::Anisotropic, threads);
    s.set_precision(precision);
    s.set_isa(isa).unwrap();
    let c: Vec<f64> = (0..s.n_vertices()).map(|i| (i % 7) as f64 / 7.0).collect();
    for _ in 0..5 {
        s.step(
            &c,
            &StepParams {
                max_contraction: 0.3,
                damping: 0.2,
                ..Default::default()
            },
        )
        .unwrap();
    }
    s.positions().to_vec()
}

#[test]
fn bit_identical_for_any_thread_count() {
    for precision in [Precision::F32, Precision::F64] {
        let runs: Vec<_> = [1, 2, 3]
            .map(|threads| five_frames(precision, Isa::best(), threads))
            .into();
        assert!(runs.windows(2).all(|w| w[0] == w[1]), "{precision:?}");
    }
}

#[test]
fn every_instruction_set_gives_the_same_result_bit_for_bit() {
    // No level fuses multiply-adds, so each evaluates the same IEEE operations in the same
    // order: the results must agree exactly, not within a tolerance.
    for precision in [Precision::F32, Precision::F64] {
        let reference = five_frames(precision, Isa::Baseline, 1);
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            assert_eq!(five_frames(precision, isa, 2), reference, "{precision:?} {isa:?}");
        }
    }
}

#[test]
fn f32_follows_f64_over_a_beat() {
    // 100 frames of a travelling contraction wave, one beat at dt = 0.01 s.
    let run = |precision| {
        let mut s = solver(WeightModel::Anisotropic, 1);
        s.set_precision(precision);
        assert_eq!(s.precision(), precision);
        let mut volumes = Vec::new();
        for frame in 0..100 {
            let phase = std::f64::consts::TAU * frame as f64 / 100.0;
            let c: Vec<f64> = s
                .setup
                .rest
                .iter()
                .map(|x| 0.5 - 0.5 * (phase + 0.3 * x[0]).cos())
                .collect();
            s.step(&c, &StepParams::default()).unwrap();
            volumes.push(s.tissue_volume());
        }
        (s.positions().to_vec(), volumes)
    };
    let (x32, v32) = run(Precision::F32);
    let (x64, v64) = run(Precision::F64);
    // The target for f32 against the f64 reference: 0.01 mm on a beating heart.
    assert!(max_diff(&x32, &x64) < 0.01, "{} mm", max_diff(&x32, &x64));
    // The volume correction runs in f64 in both precisions and holds V0 to round-off, so
    // only the blended goals' f32 round-off (relative ~1e-7) may show in the volume.
    for (a, b) in v32.iter().zip(&v64) {
        assert!((a - b).abs() <= 1e-6 * b, "{a} vs {b}");
    }
}

#[test]
fn extreme_parameters_stay_finite_or_refuse() {
    let mut s = solver(WeightModel::Isotropic, 1);
    let inverted: Vec<Vec3> = s.positions().iter().map(|&x| [-x[0], x[1], x[2]]).collect();
    s.set_state(&inverted, &vec![[0.0; 3]; inverted.len()]).unwrap();
    s.set_forces(&vec![[1e9, -1e9, 3e8]; inverted.len()]).unwrap();
    let c = vec![1.0; s.n_vertices()];
    for _ in 0..30 {
        let p = StepParams {
            max_contraction: 0.95,
            dt: 0.1,
            damping: 0.0,
            ..Default::default()
        };
        if s.step(&c, &p).is_err() {
            break;
        }
        assert!(s.positions().iter().all(|&x| is_finite3(x)));
    }
    assert!(s.positions().iter().all(|&x| is_finite3(x)));
}

#[test]
fn fixed_axes_do_not_move() {
    let mut s = solver(WeightModel::Anisotropic, 1);
    let rest = s.positions().to_vec();
    let fixed: Vec<u8> = (0..rest.len())
        .map(|i| {
            if i % 5 == 0 {
                7
            } else if i % 5 == 1 {
                4
            } else {
                0
            }
        })
        .collect();
    s.set_fixed(&fixed).unwrap();
    let c = vec![1.0; s.n_vertices()];
    for _ in 0..5 {
        s.step(
            &c,
            &StepParams {
                max_contraction: 0.5,
                gravity: [0.0, 0.0, -9800.0],
                ..Default::default()
            },
        )
        .unwrap();
    }
    for (i, x) in s.positions().iter().enumerate() {
        for a in 0..3 {
            if fixed[i] & (1 << a) != 0 {
                assert_eq!(x[a], rest[i][a]);
            }
        }
    }
}

#[test]
fn bad_input_is_an_error_naming_it() {
    let mut s = solver(WeightModel::Anisotropic, 1);
    let n = s.n_vertices();
    let e = s.step(&vec![0.0; n - 1], &StepParams::default()).unwrap_err();
    assert!(e.to_string().contains("contraction"));
    let e = s
        .step(
            &vec![0.0; n],
            &StepParams {
                dt: -1.0,
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("dt"));
    let e = s
        .step(
            &vec![0.0; n],
            &StepParams {
                max_contraction: 1.0,
                ..Default::default()
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("max_contraction"));
    let (p, mut tets) = block(1, 1, 1);
    tets[0].swap(0, 1);
    let e = Solver::new(
        &p,
        &tets,
        &vec![[1.0, 0.0, 0.0]; p.len()],
        &vec![1.0; p.len()],
        WeightModel::Anisotropic,
        1,
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("tet 0"));
}

#[test]
fn rotations_of_a_contracting_solve_are_proper() {
    let s = solver(WeightModel::Anisotropic, 1);
    let t = contraction_tensor([0.0, 0.6, 0.8], 0.6);
    let fit = match_region(&s.setup, &s.positions, &t, 10, f64::NAN);
    // linear = R T, so R = (R T) T⁻¹ must be a rotation.
    let inv_t = contraction_tensor([0.0, 0.6, 0.8], 1.0 / 0.6);
    let r = mat_mul(&fit.linear(), &inv_t);
    let rtr = mat_mul(&transpose(&r), &r);
    assert!((det(&r) - 1.0).abs() < 1e-12 && (rtr[0][0] - 1.0).abs() < 1e-12);
}

#[test]
fn lane_groups_match_the_one_region_reference_bit_for_bit() {
    // 4×2×1 cubes: 30 vertices, so the last group of four is padded; a twisted, contracting
    // state so that every region has a non-trivial rotation.
    let (p, tets) = block(4, 2, 1);
    assert_ne!(p.len() % LANES, 0);
    let n = p.len();
    let fibers: Vec<Vec3> = (0..n).map(|i| [1.0, (i as f64 * 0.37).sin(), 0.3]).collect();
    let mut s = Solver::new(&p, &tets, &fibers, &vec![1e-3; n], WeightModel::Anisotropic, 1).unwrap();
    let twisted: Vec<Vec3> = p
        .iter()
        .map(|&x| {
            let (sin, cos) = (0.2 * x[2]).sin_cos();
            [cos * x[0] - sin * x[1], sin * x[0] + cos * x[1], 1.1 * x[2]]
        })
        .collect();
    let c: Vec<f64> = (0..n).map(|i| (i % 5) as f64 / 4.0).collect();
    // The paper's tensor, then the orthotropic split about a smooth field of wall normals.
    for share in [PAPER_TRANSMURAL_SHARE, 0.8] {
        let normals: Vec<Vec3> = (0..n).map(|i| [0.1, -0.3, 1.0 + (i as f64 * 0.2).cos()]).collect();
        s.set_transmural_share(share, &normals).unwrap();
        s.update_scalings(&c, 0.4);
        let tensor = |r: usize| match &s.setup.wall {
            Some(w) => orthotropic_tensor(s.setup.fibers[r], w.normals[r], fiber_scaling(c[r], 0.4), share),
            None => contraction_tensor(s.setup.fibers[r], fiber_scaling(c[r], 0.4)),
        };
        let Kernels::F64(k) = &mut s.kernel else {
            panic!("a new solver runs in f64")
        };
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            // Cold starts, as the reference's.
            k.fits.fill(RegionFit::default());
            for (y, &x) in k.shape.iter_mut().zip(&twisted) {
                *y = point_of::<f64>(x);
            }
            k.match_regions_at(&s.setup, isa);
            for r in 0..n {
                let reference = match_region(&s.setup, &twisted, &tensor(r), r, f64::NAN);
                assert_eq!(k.fits[r].rows, reference.rows, "region {r}, {isa:?}, β = {share}");
            }
        }
    }
}

#[test]
fn memory_stays_under_a_kilobyte_per_vertex() {
    let mut s = solver(WeightModel::Anisotropic, 1);
    // The budget of the kernel layout (docs/performance.md); a block mesh has ~14 members per
    // region, like the heart meshes.
    let f64_bytes = s.memory_bytes();
    assert!(f64_bytes < 1024 * s.n_vertices(), "{} B", f64_bytes / s.n_vertices());
    s.set_precision(Precision::F32);
    // f32 halves the kernel's per-pair storage (blend and gather weights, fits, its shapes),
    // and issue 12 asks for at most 600 B per vertex.
    let f32_bytes = s.memory_bytes();
    assert!(f32_bytes < f64_bytes * 85 / 100, "{} B", f32_bytes / s.n_vertices());
    assert!(f32_bytes <= 600 * s.n_vertices(), "{} B", f32_bytes / s.n_vertices());
}

#[test]
fn a_free_model_gains_no_momentum() {
    // Per-region contraction (a delay pattern) and anisotropic weights make the blended goals'
    // mass centre and moment differ from the current ones; ζ = 0 would accumulate that.
    let (p, tets) = block(4, 3, 3);
    let n = p.len();
    let fibers: Vec<Vec3> = (0..n).map(|i| [1.0, (i as f64 * 0.37).sin(), 0.3]).collect();
    let masses: Vec<f64> = (0..n).map(|i| 1e-3 * (1.0 + (i % 3) as f64)).collect();
    let mut s = Solver::new(&p, &tets, &fibers, &masses, WeightModel::Anisotropic, 1).unwrap();
    let total: f64 = masses.iter().sum();
    let centre = |x: &[Vec3]| {
        let sum = x.iter().zip(&masses).fold([0.0; 3], |c, (&x, &m)| add(c, scale(x, m)));
        scale(sum, 1.0 / total)
    };
    let start = centre(s.positions());
    let params = StepParams {
        max_contraction: 0.5,
        damping: 0.0,
        ..Default::default()
    };
    for frame in 0..40 {
        let c: Vec<f64> = (0..n)
            .map(|i| 0.5 + 0.5 * (0.3 * frame as f64 + i as f64).sin())
            .collect();
        s.step(&c, &params).unwrap();
    }
    let (x, v) = (s.positions(), s.velocities());
    let c = centre(x);
    let (mut linear, mut angular, mut speeds, mut moments) = ([0.0; 3], [0.0; 3], 0.0, 0.0);
    for i in 0..n {
        linear = add(linear, scale(v[i], masses[i]));
        angular = add(angular, scale(crate::linalg::cross(sub(x[i], c), v[i]), masses[i]));
        speeds += masses[i] * norm(v[i]);
        moments += masses[i] * norm(sub(x[i], c)) * norm(v[i]);
    }
    // Round-off: positions ≤ 8 mm rounded at ~1e-15 relative per frame over 40 frames, sums of
    // 80 terms; the drift without the projection is ~1e-3 of these scales.
    assert!(norm(sub(c, start)) < 1e-11, "centre moved {:?}", sub(c, start));
    assert!(norm(linear) < 1e-10 * speeds, "{linear:?} against {speeds}");
    assert!(norm(angular) < 1e-10 * moments, "{angular:?} against {moments}");
}

#[test]
fn supports_hold_under_extreme_forces_and_restart_tracking_on_a_new_state() {
    // The block's bottom face (z = 0) is the pericardium its vertices slide on; the top
    // corner is anchored. Huge forces, A^mc and h: every committed state is finite; without
    // forces, at k = 1 and ζ = 1, the held vertices are back on their supports.
    let (p, tets) = block(4, 3, 3);
    let n = p.len();
    let fibers: Vec<Vec3> = (0..n).map(|i| [1.0, (i as f64 * 0.37).sin(), 0.3]).collect();
    let mut s = Solver::new(&p, &tets, &fibers, &vec![1e-3; n], WeightModel::Anisotropic, 1).unwrap();
    let bottom: Vec<u32> = (0..n as u32).filter(|&i| p[i as usize][2] == 0.0).collect();
    let surface: Vec<[u32; 3]> = s
        .boundary_faces()
        .iter()
        .filter(|f| f.iter().all(|&v| p[v as usize][2] == 0.0))
        .copied()
        .collect();
    let top = (n - 1) as u32;
    let spec = SupportSpec {
        surface: &surface,
        sliding: &bottom,
        sliding_stiffness: &vec![1.0; bottom.len()],
        anchored: &[top],
        anchor_stiffness: 1.0,
        placing: &[top],
    };
    s.set_supports(Some(&spec)).unwrap();
    let forces: Vec<Vec3> = (0..n)
        .map(|i| [1e9 * (i as f64).sin(), -3e8, 1e9 * (i as f64).cos()])
        .collect();
    s.set_forces(&forces).unwrap();
    let c = vec![1.0; n];
    let params = StepParams {
        max_contraction: 0.95,
        dt: 0.1,
        ..Default::default()
    };
    for _ in 0..10 {
        if s.step(&c, &params).is_ok() {
            assert!(s.positions().iter().all(|&x| is_finite3(x)));
        }
    }
    s.set_forces(&vec![[0.0; 3]; n]).unwrap();
    s.set_state(&p, &vec![[0.0; 3]; n]).unwrap(); // tracking restarts from the rest shape
    for _ in 0..3 {
        s.step(&c, &params).unwrap();
    }
    let x = s.positions();
    for &v in &bottom {
        // On the face z = 0, within round-off of coordinates ≤ 8 mm.
        assert!(x[v as usize][2].abs() < 1e-12, "vertex {v}: z = {}", x[v as usize][2]);
    }
    assert!(max_diff(&x[top as usize..], &p[top as usize..]) < 1e-12);
    let report = s.support_report().unwrap();
    assert_eq!((report.sliding, report.anchored), (bottom.len(), 1));
}

#[test]
fn wider_regions_keep_rest_rigid_motion_volume_and_the_state() {
    let zero_params = StepParams {
        max_contraction: 0.5,
        ..Default::default()
    };
    let mut s = solver(WeightModel::Anisotropic, 1);
    let pairs = s.regions().members.len();
    s.set_region_rings(2).unwrap();
    assert_eq!(s.region_rings(), 2);
    assert!(s.regions().members.len() > 2 * pairs, "two rings hold more members");
    // The rest shape is kept, a rigid motion stays rigid, the corrected volume is kept.
    let rest = s.positions().to_vec();
    let zero = vec![0.0; s.n_vertices()];
    for _ in 0..10 {
        s.step(&zero, &zero_params).unwrap();
    }
    assert!(max_diff(s.positions(), &rest) < 1e-10);
    let moved: Vec<Vec3> = rest.iter().map(|&x| add(x, [5.0, -2.0, 1.0])).collect();
    s.set_state(&moved, &vec![[0.0; 3]; moved.len()]).unwrap();
    for _ in 0..10 {
        s.step(&zero, &StepParams::default()).unwrap();
    }
    assert!(max_diff(s.positions(), &moved) < 1e-10);
    let c = vec![1.0; s.n_vertices()];
    for _ in 0..10 {
        s.step(&c, &zero_params).unwrap();
    }
    assert!((s.tissue_volume() / s.rest_volume() - 1.0).abs() < 1e-10);
    // Changing the rings keeps the state; a bad count is refused and changes nothing.
    let before = s.positions().to_vec();
    s.set_region_rings(1).unwrap();
    assert_eq!(s.positions(), before.as_slice());
    assert_eq!(s.regions().members.len(), pairs);
    assert!(s.set_region_rings(0).is_err() && s.region_rings() == 1);
}

#[test]
fn a_state_set_from_outside_gives_the_same_frames_whatever_came_before() {
    for precision in [Precision::F32, Precision::F64] {
        let mut s = solver(WeightModel::Anisotropic, 1);
        s.set_precision(precision);
        let (rest, still) = (s.positions().to_vec(), vec![[0.0; 3]; s.n_vertices()]);
        let c: Vec<f64> = (0..s.n_vertices()).map(|i| (i % 7) as f64 / 7.0).collect();
        let params = StepParams {
            max_contraction: 0.3,
            damping: 0.2,
            ..Default::default()
        };
        let frames = |s: &mut Solver, count: usize| {
            (0..count)
                .map(|_| {
                    s.step(&c, &params).unwrap();
                    s.positions().to_vec()
                })
                .collect::<Vec<_>>()
        };
        let first = frames(&mut s, 4);
        frames(&mut s, 7); // a history: the warm starts now differ from a fresh solver's
        s.set_state(&rest, &still).unwrap();
        assert_eq!(frames(&mut s, 4), first, "{precision:?}");
    }
}

/// `solver` with its expansion split at `share`, about a smooth field of wall normals.
fn split_solver(threads: usize, share: f64) -> Solver {
    let mut s = solver(WeightModel::Anisotropic, threads);
    let normals: Vec<Vec3> = (0..s.n_vertices())
        .map(|i| [0.2, -0.4, 1.0 + (i as f64 * 0.11).cos()])
        .collect();
    s.set_transmural_share(share, &normals).unwrap();
    s
}

#[test]
fn the_split_contraction_keeps_its_homogeneous_shape() {
    // Every region's target is the same T, so y = T x0 fits each region exactly with R = I
    // (the polar factor of T S T, S the weighted rest spread, is I), and det T = 1 leaves the
    // volume correction nothing to do: the shape is a fixed point, to round-off, for any β.
    // A wrong split (the normal's and the in-wall scalings exchanged, a sign) moves it.
    let (p, tets) = block(4, 3, 3);
    let n = p.len();
    let (d, wall) = ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
    let centre = scale(p.iter().fold([0.0; 3], |a, &x| add(a, x)), 1.0 / n as f64);
    for share in [0.0, 0.3, 0.5, 0.8, 1.0] {
        let mut s = Solver::new(&p, &tets, &vec![d; n], &vec![1e-3; n], WeightModel::Anisotropic, 1).unwrap();
        s.set_transmural_share(share, &vec![wall; n]).unwrap();
        assert_eq!(s.transmural_share(), share);
        let t = orthotropic_tensor(d, wall, fiber_scaling(1.0, 0.4), share);
        let x: Vec<Vec3> = p.iter().map(|&x| add(mat_vec(&t, sub(x, centre)), centre)).collect();
        s.set_state(&x, &vec![[0.0; 3]; n]).unwrap();
        let params = StepParams {
            max_contraction: 0.4,
            ..Default::default()
        };
        s.step(&vec![1.0; n], &params).unwrap();
        assert!(
            max_diff(s.positions(), &x) < 1e-9,
            "β = {share}: {} mm",
            max_diff(s.positions(), &x)
        );
    }
}

#[test]
fn the_split_contraction_is_deterministic_and_f32_follows_f64() {
    let frames = |precision, isa, threads| {
        let mut s = split_solver(threads, 0.8);
        s.set_precision(precision);
        s.set_isa(isa).unwrap();
        let c: Vec<f64> = (0..s.n_vertices()).map(|i| (i % 7) as f64 / 7.0).collect();
        for _ in 0..5 {
            s.step(&c, &StepParams::default()).unwrap();
        }
        s.positions().to_vec()
    };
    for precision in [Precision::F32, Precision::F64] {
        let reference = frames(precision, Isa::Baseline, 1);
        for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
            for threads in [1, 2, 3] {
                assert_eq!(
                    frames(precision, isa, threads),
                    reference,
                    "{precision:?} {isa:?} {threads}"
                );
            }
        }
    }
    // As f32_follows_f64_over_a_beat: the 0.01 mm.
    let gap = max_diff(
        &frames(Precision::F32, Isa::best(), 1),
        &frames(Precision::F64, Isa::best(), 1),
    );
    assert!(gap < 0.01, "{gap} mm");
}

#[test]
fn the_split_differs_from_the_papers_tensor_and_half_is_the_paper() {
    let run = |s: &mut Solver| {
        let c = vec![0.8; s.n_vertices()];
        for _ in 0..3 {
            s.step(&c, &StepParams::default()).unwrap();
        }
        s.positions().to_vec()
    };
    let paper = run(&mut solver(WeightModel::Anisotropic, 1));
    assert_eq!(
        run(&mut split_solver(1, 0.5)),
        paper,
        "β = 1/2 must be eq. 2 bit for bit"
    );
    assert!(max_diff(&run(&mut split_solver(1, 0.9)), &paper) > 1e-3);
}

#[test]
fn bad_wall_normals_are_refused_naming_the_vertex() {
    let mut s = solver(WeightModel::Anisotropic, 1);
    let n = s.n_vertices();
    let good: Vec<Vec3> = vec![[0.0, 0.0, 1.0]; n];
    let refused = |s: &mut Solver, share, normals: &[Vec3]| match s.set_transmural_share(share, normals) {
        Err(CoreError::Input(m)) => m,
        other => panic!("accepted: {other:?}"),
    };
    assert!(refused(&mut s, 1.2, &good).contains("transmural share must be in [0, 1]"));
    assert!(refused(&mut s, f64::NAN, &good).contains("transmural share"));
    assert!(refused(&mut s, 0.8, &good[1..]).contains("wall normals"));
    for bad in [[0.0; 3], [f64::NAN, 0.0, 1.0], s.setup.fibers[5]] {
        let mut normals = good.clone();
        normals[5] = bad;
        assert!(
            refused(&mut s, 0.8, &normals).contains("wall normal of vertex 5"),
            "{bad:?}"
        );
    }
    assert_eq!(s.transmural_share(), PAPER_TRANSMURAL_SHARE, "refused: nothing changed");
}
