//! The C ABI on the host: handles, pointers, statuses and messages, and the timing of a
//! small heart (a cube of six tets).

use cardiokin_wasm::abi::*;
use cardiokin_wasm::Heart;

fn error() -> String {
    let bytes = unsafe { std::slice::from_raw_parts(ck_error_ptr(), ck_error_len()) };
    String::from_utf8(bytes.to_vec()).unwrap()
}

/// The unit cube's corners (vertex i at (i&1, i>>1&1, i>>2&1)) and its six Kuhn tets,
/// ordered positively.
fn cube() -> (Vec<f64>, Vec<u32>) {
    let x: Vec<[f64; 3]> = (0..8)
        .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
        .collect();
    let mut tets = [
        [0, 1, 3, 7],
        [0, 1, 5, 7],
        [0, 2, 3, 7],
        [0, 2, 6, 7],
        [0, 4, 5, 7],
        [0, 4, 6, 7],
    ];
    for t in tets.iter_mut() {
        let e = |k: usize| [0, 1, 2].map(|a| x[t[k] as usize][a] - x[t[0] as usize][a]);
        let (a, b, c) = (e(1), e(2), e(3));
        let det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]);
        if det < 0.0 {
            t.swap(2, 3);
        }
    }
    (x.concat(), tets.concat())
}

struct Cube {
    h: *mut Heart,
}

impl Cube {
    /// Labels: vertices 0-3 label 1, 4-7 label 2; delay 0.1 s on vertex 7.
    fn new() -> Cube {
        let (x, tets) = cube();
        let fibers: Vec<f64> = (0..8).flat_map(|_| [1.0, 0.0, 0.0]).collect();
        let masses = [0.125; 8];
        let labels = [1u8, 1, 1, 1, 2, 2, 2, 2];
        let mut delay = [0.0; 8];
        delay[7] = 0.1;
        let h = unsafe {
            ck_heart_new(
                x.as_ptr(),
                8,
                tets.as_ptr(),
                6,
                fibers.as_ptr(),
                masses.as_ptr(),
                labels.as_ptr(),
                delay.as_ptr(),
                0,
            )
        };
        assert!(!h.is_null(), "{}", error());
        Cube { h }
    }

    fn positions(&self) -> Vec<f64> {
        unsafe { std::slice::from_raw_parts(ck_heart_positions(self.h), 24).to_vec() }
    }

    fn contraction(&self) -> Vec<f64> {
        unsafe { std::slice::from_raw_parts(ck_heart_contraction(self.h), 8).to_vec() }
    }
}

impl Drop for Cube {
    fn drop(&mut self) {
        unsafe { ck_heart_free(self.h) };
    }
}

#[test]
fn a_heart_steps_and_contracts_by_its_curves_and_delays() {
    let c = Cube::new();
    let h = c.h;
    unsafe {
        // Label 1: a ramp 0 → 1 over the cycle; label 2: the default curve (a constant
        // 0.5 here); cycle 1 s, dt 0.25 s.
        let (p, v) = ([0.0, 1.0], [0.0, 1.0]);
        assert_eq!(ck_heart_set_curve(h, 1, 0, p.as_ptr(), v.as_ptr(), 2), 0, "{}", error());
        let half = [0.5, 0.5];
        assert_eq!(ck_heart_set_curve(h, 255, 1, p.as_ptr(), half.as_ptr(), 2), 0);
        assert_eq!(ck_heart_set_params(h, 0.3, 4, 0.25, 1.0, 1.0, 1), 0, "{}", error());
        assert_eq!(ck_heart_step(h), 0, "{}", error());
        assert_eq!(ck_heart_time(h), 0.25);
        let c1 = c.contraction();
        // Exact binary fractions: phase 0.25 on label 1, 0.5 on label 2.
        assert_eq!(&c1[..4], &[0.25; 4]);
        assert_eq!(&c1[4..7], &[0.5; 3]);
        assert_eq!(c1[7], 0.5);
        // Excluding label 2 zeroes it on the next frame.
        assert_eq!(ck_heart_set_excluded(h, 2, 1), 0);
        assert_eq!(ck_heart_step(h), 0);
        assert_eq!(&c.contraction()[4..], &[0.0; 4]);
        assert_eq!(&c.contraction()[..4], &[0.5; 4]);
        // The delay wraps: vertex 3 (label 1, no delay) at t = 0.75 has phase 0.75.
        assert_eq!(ck_heart_set_excluded(h, 2, 0), 0);
        assert_eq!(ck_heart_set_time(h, 0.5), 0);
        assert_eq!(ck_heart_step(h), 0);
        assert_eq!(c.contraction()[3], 0.75);
        // Positions moved and stay finite; reset restores the rest shape and the clock.
        let (rest, _) = cube();
        assert!(c.positions().iter().all(|x| x.is_finite()));
        assert_ne!(c.positions(), rest);
        assert_eq!(ck_heart_reset(h), 0);
        assert_eq!(c.positions(), rest);
        assert_eq!(ck_heart_time(h), 0.0);
    }
}

#[test]
fn a_delayed_vertex_reads_its_curve_earlier_in_the_cycle() {
    let c = Cube::new();
    unsafe {
        let (p, v) = ([0.0, 1.0], [0.0, 1.0]);
        assert_eq!(ck_heart_set_curve(c.h, 2, 0, p.as_ptr(), v.as_ptr(), 2), 0);
        assert_eq!(ck_heart_set_params(c.h, 0.3, 2, 0.25, 1.0, 1.0, 1), 0);
        assert_eq!(ck_heart_step(c.h), 0);
        let k = c.contraction();
        assert_eq!(k[6], 0.25);
        // Vertex 7 has delay 0.1 s: phase 0.15 (up to the rounding of 0.25 − 0.1).
        assert!((k[7] - 0.15).abs() < 1e-15, "{}", k[7]);
        // A delay past t wraps round the cycle: t − delay = −0.1 → phase 0.9.
        assert_eq!(ck_heart_set_time(c.h, -0.25), 0);
        assert_eq!(ck_heart_step(c.h), 0);
        assert!((c.contraction()[7] - 0.9).abs() < 1e-15);
    }
}

#[test]
fn forces_move_the_pulled_vertex_and_switching_weights_keeps_the_state() {
    let c = Cube::new();
    unsafe {
        assert_eq!(ck_heart_set_params(c.h, 0.0, 10, 0.01, 1.0, 1.0, 1), 0);
        assert_eq!(ck_heart_set_force(c.h, 7, 0.0, 0.0, 1e4), 0, "{}", error());
        assert_eq!(ck_heart_step(c.h), 0);
        let z = c.positions()[3 * 7 + 2];
        assert!(z > 1.0, "pulled vertex at z = {z}");
        let before = c.positions();
        assert_eq!(ck_heart_set_weights(c.h, 1), 0, "{}", error());
        assert_eq!(c.positions(), before);
        assert_eq!(ck_heart_clear_forces(c.h), 0);
        assert_eq!(ck_heart_set_force(c.h, 8, 0.0, 0.0, 1.0), 1);
        assert!(error().contains("vertex 8"), "{}", error());
        assert_eq!(ck_heart_set_force(c.h, 0, f64::NAN, 0.0, 1.0), 1);
    }
}

#[test]
fn a_heart_starts_in_f32_and_switches_precision_keeping_its_state() {
    let (f32_run, f64_run) = (Cube::new(), Cube::new());
    unsafe {
        assert_eq!(ck_heart_precision(f32_run.h), 0);
        assert_eq!(ck_heart_set_precision(f64_run.h, 1), 0, "{}", error());
        assert_eq!(ck_heart_precision(f64_run.h), 1);
        for c in [&f32_run, &f64_run] {
            assert_eq!(ck_heart_set_params(c.h, 0.3, 10, 0.25, 1.0, 1.0, 1), 0);
            assert_eq!(ck_heart_step(c.h), 0);
        }
        let (a, b) = (f32_run.positions(), f64_run.positions());
        // Different float types give different round-off, but the same shape: f32 keeps
        // about 7 digits of these unit-cube coordinates.
        assert_ne!(a, b);
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-5), "{a:?} vs {b:?}");
        // Switching keeps the state, and a weight switch keeps the precision.
        assert_eq!(ck_heart_set_precision(f32_run.h, 1), 0);
        assert_eq!(f32_run.positions(), a);
        assert_eq!(ck_heart_set_weights(f32_run.h, 1), 0);
        assert_eq!(ck_heart_precision(f32_run.h), 1);
        assert_eq!(ck_heart_set_precision(f32_run.h, 2), 1);
        assert!(error().contains("precision"), "{}", error());
        assert_eq!(ck_heart_precision(std::ptr::dangling_mut()), -1);
    }
}

#[test]
fn bad_parameters_are_refused_with_a_message_and_change_nothing() {
    let c = Cube::new();
    unsafe {
        assert_eq!(ck_heart_set_params(c.h, 1.0, 10, 0.01, 1.0, 1.0, 1), 1);
        assert!(error().contains("max_contraction"), "{}", error());
        assert_eq!(ck_heart_set_params(c.h, 0.5, 0, 0.01, 1.0, 1.0, 1), 1);
        assert!(error().contains("stiffness_iterations"));
        assert_eq!(ck_heart_set_params(c.h, 0.5, 10, 2.0, 1.0, 1.0, 1), 1);
        assert!(error().contains("must not exceed the cycle"));
        assert_eq!(ck_heart_set_params(c.h, 0.5, 10, 0.01, 1.5, 1.0, 1), 1);
        assert_eq!(ck_heart_set_params(c.h, 0.5, 10, 0.01, 1.0, f64::INFINITY, 1), 1);
        assert_eq!(ck_heart_set_weights(c.h, 7), 1);
        assert_eq!(ck_heart_set_time(c.h, f64::NAN), 1);
        assert_eq!(ck_heart_set_excluded(c.h, 255, 1), 1);
        assert_eq!(ck_heart_set_excluded(c.h, 300, 1), 1);
        let (p, v) = ([0.0, 0.5, 0.4], [0.0, 1.0, 0.0]);
        assert_eq!(ck_heart_set_curve(c.h, 1, 0, p.as_ptr(), v.as_ptr(), 3), 1);
        assert!(error().contains("phase 2"), "{}", error());
        assert_eq!(ck_heart_time(c.h), 0.0);
    }
}

#[test]
fn null_freed_and_made_up_handles_and_bad_pointers_are_refused() {
    unsafe {
        let null = std::ptr::null_mut();
        assert_eq!(ck_heart_step(null), 1);
        assert!(error().contains("not a live heart handle"), "{}", error());
        assert!(ck_heart_time(null).is_nan());
        assert!(ck_heart_positions(null).is_null());
        let made_up = 0x1000 as *mut Heart;
        assert_eq!(ck_heart_reset(made_up), 1);
        ck_heart_free(made_up); // ignored, not dereferenced
        let c = Cube::new();
        let h = c.h;
        drop(c);
        assert_eq!(ck_heart_step(h), 1);

        // A null array, an unaligned one, a bad weight code, a mismatched tet index.
        let (x, tets) = cube();
        let f: Vec<f64> = (0..8).flat_map(|_| [1.0, 0.0, 0.0]).collect();
        let (m, l, d) = ([0.125; 8], [0u8; 8], [0.0; 8]);
        let new = |rest: *const f64, tets: *const u32, weights: u32| {
            ck_heart_new(
                rest,
                8,
                tets,
                6,
                f.as_ptr(),
                m.as_ptr(),
                l.as_ptr(),
                d.as_ptr(),
                weights,
            )
        };
        assert!(new(std::ptr::null(), tets.as_ptr(), 0).is_null());
        assert!(error().contains("rest is a null pointer"), "{}", error());
        let bytes = ck_alloc(8 * 25);
        let unaligned = bytes.add(1) as *const f64;
        assert!(new(unaligned, tets.as_ptr(), 0).is_null());
        assert!(error().contains("not aligned"), "{}", error());
        ck_free(bytes, 8 * 25);
        assert!(new(x.as_ptr(), tets.as_ptr(), 2).is_null());
        assert!(error().contains("weights"));
        let mut bad = tets.clone();
        bad[5] = 9;
        assert!(new(x.as_ptr(), bad.as_ptr(), 0).is_null());
        assert!(error().contains("ck_heart_new"), "{}", error());
    }
}

#[test]
fn memory_from_ck_alloc_is_aligned_and_reusable() {
    unsafe {
        for bytes in [0usize, 1, 7, 8, 1000] {
            let p = ck_alloc(bytes);
            assert!(!p.is_null());
            assert_eq!(p as usize % 8, 0);
            ck_free(p, bytes);
        }
        ck_free(std::ptr::null_mut(), 8); // a null free is a no-op
    }
}

#[test]
fn stateless_curve_and_cavity_helpers() {
    unsafe {
        let (p, v) = ([0.0, 0.25, 0.5, 0.75, 1.0], [0.0, 0.0, 1.0, 1.0, 0.0]);
        assert_eq!(ck_curve_eval(0, p.as_ptr(), v.as_ptr(), 5, 0.375), 0.5);
        assert!(ck_curve_eval(3, p.as_ptr(), v.as_ptr(), 5, 0.375).is_nan());
        assert!(error().contains("kind"));

        // The cube's bottom and sides, open at the top, closed by the lid over its loop.
        let (x, _) = cube();
        let tris: [u32; 30] = [
            0, 1, 3, 0, 3, 2, 0, 4, 5, 0, 5, 1, 1, 5, 7, 1, 7, 3, 3, 7, 6, 3, 6, 2, 2, 6, 4, 2, 4, 0,
        ];
        let lp = [4u32, 5, 7, 6];
        let lens = [4u32];
        let vol = ck_cavity_volume(x.as_ptr(), tris.as_ptr(), 10, lp.as_ptr(), lens.as_ptr(), 1);
        // 14 triple products of numbers ≤ 1: round-off of a few ulps.
        assert!((vol - 1.0).abs() < 1e-14, "{vol}");
        let nan = ck_cavity_volume(std::ptr::null(), tris.as_ptr(), 10, lp.as_ptr(), lens.as_ptr(), 1);
        assert!(nan.is_nan());
    }
}

#[test]
fn supports_hold_the_heart_and_survive_a_weight_switch() {
    let c = Cube::new();
    // The bottom face z = 0 is the pericardium its corners 0-3 slide on; corner 7 is anchored.
    let surface: [u32; 6] = [0, 1, 3, 0, 3, 2];
    let sliding = [0u32, 1, 2, 3];
    let anchored = [7u32];
    let set = |k: f64| unsafe {
        let stiffness = [k; 4];
        ck_heart_set_supports(
            c.h,
            surface.as_ptr(),
            2,
            sliding.as_ptr(),
            4,
            stiffness.as_ptr(),
            anchored.as_ptr(),
            1,
            1.0,
            anchored.as_ptr(), // the anchor also places the cube
            1,
        )
    };
    assert_eq!(set(2.0), 1);
    assert!(error().contains("stiffness must be in [0, 1]"), "{}", error());
    assert_eq!(set(1.0), 0, "{}", error());
    // Vertex 1 pulled up and sideways: with ζ = 1 and k = 1 it lands h² f / m off the surface
    // (0.01² · 1e3 / 0.125 = 0.8 mm) and slides along it, frame after frame.
    assert_eq!(unsafe { ck_heart_set_force(c.h, 1, 0.0, 1e3, 1e3) }, 0);
    for round in 0..2 {
        for _ in 0..5 {
            assert_eq!(unsafe { ck_heart_step(c.h) }, 0, "{}", error());
        }
        let x = c.positions();
        assert!((x[5] - 0.8).abs() < 1e-9, "round {round}: z = {}", x[5]);
        assert!(x[4] > 0.5, "round {round}: y = {}", x[4]); // slid along +y
        let anchor = &x[21..24];
        assert!(anchor.iter().zip([1.0, 1.0, 1.0]).all(|(a, b)| (a - b).abs() < 1e-9));
        assert_eq!(unsafe { ck_heart_set_weights(c.h, 1) }, 0, "{}", error());
    }
    assert_eq!(unsafe { ck_heart_clear_supports(c.h) }, 0);
}

#[test]
fn region_rings_widen_the_regions_keep_the_state_and_survive_a_weight_switch() {
    let (one, two) = (Cube::new(), Cube::new());
    unsafe {
        assert_eq!(ck_heart_region_rings(one.h), 1);
        assert_eq!(ck_heart_set_region_rings(two.h, 2), 0, "{}", error());
        assert_eq!(ck_heart_region_rings(two.h), 2);
        assert_eq!(two.positions(), one.positions(), "widening keeps the state");
        for c in [&one, &two] {
            assert_eq!(ck_heart_set_params(c.h, 0.3, 10, 0.25, 1.0, 1.0, 1), 0);
            assert_eq!(ck_heart_step(c.h), 0);
        }
        // Wider regions give another shape under the same contraction.
        assert_ne!(one.positions(), two.positions());
        assert_eq!(ck_heart_set_weights(two.h, 1), 0);
        assert_eq!(ck_heart_region_rings(two.h), 2);
        assert_eq!(ck_heart_set_region_rings(two.h, 9), 1);
        assert!(error().contains("region_rings"), "{}", error());
        assert_eq!(ck_heart_region_rings(two.h), 2);
        assert_eq!(ck_heart_region_rings(std::ptr::dangling_mut()), -1);
    }
}

#[test]
fn a_split_expansion_changes_the_beat_survives_a_weight_switch_and_refuses_bad_normals() {
    let (paper, split) = (Cube::new(), Cube::new());
    let normals: Vec<f64> = (0..8).flat_map(|_| [0.0, 0.0, 1.0]).collect(); // ⊥ the x fibres
    unsafe {
        assert_eq!(ck_heart_transmural_share(paper.h), 0.5);
        assert_eq!(
            ck_heart_set_transmural_share(split.h, 0.9, normals.as_ptr()),
            0,
            "{}",
            error()
        );
        assert_eq!(ck_heart_transmural_share(split.h), 0.9);
        assert_eq!(ck_heart_set_weights(split.h, 1), 0);
        assert_eq!(ck_heart_set_weights(paper.h, 1), 0);
        assert_eq!(ck_heart_transmural_share(split.h), 0.9, "kept by the rebuilt solver");
        for c in [&paper, &split] {
            assert_eq!(ck_heart_set_params(c.h, 0.3, 10, 0.25, 1.0, 1.0, 1), 0);
            for _ in 0..2 {
                assert_eq!(ck_heart_step(c.h), 0);
            }
        }
        let gap = paper
            .positions()
            .iter()
            .zip(split.positions())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(gap > 1e-3, "the split moved the cube by {gap} only");
        let along: Vec<f64> = (0..8).flat_map(|_| [1.0, 0.0, 0.0]).collect();
        assert_eq!(ck_heart_set_transmural_share(split.h, 0.7, along.as_ptr()), 1);
        assert!(error().contains("wall normal of vertex 0"), "{}", error());
        assert_eq!(ck_heart_set_transmural_share(split.h, 0.7, std::ptr::null()), 1);
        assert!(error().contains("normals"), "{}", error());
        assert_eq!(ck_heart_transmural_share(split.h), 0.9, "refused: nothing changed");
        assert!(ck_heart_transmural_share(std::ptr::dangling_mut()).is_nan());
    }
}

#[test]
fn a_vertex_max_contraction_replaces_the_parameters_one() {
    let (scalar, uniform, regional) = (Cube::new(), Cube::new(), Cube::new());
    unsafe {
        for c in [&scalar, &uniform, &regional] {
            assert_eq!(ck_heart_set_params(c.h, 0.3, 10, 0.25, 1.0, 1.0, 1), 0);
        }
        // The same A^mc everywhere, given per vertex: c·(0.3/0.3) = c, the same frames.
        assert_eq!(
            ck_heart_set_vertex_max_contraction(uniform.h, [0.3; 8].as_ptr()),
            0,
            "{}",
            error()
        );
        let mut varied = [0.3; 8];
        varied[4..].fill(0.6);
        assert_eq!(ck_heart_set_vertex_max_contraction(regional.h, varied.as_ptr()), 0);
        for c in [&scalar, &uniform, &regional] {
            for _ in 0..2 {
                assert_eq!(ck_heart_step(c.h), 0, "{}", error());
            }
        }
        assert_eq!(scalar.positions(), uniform.positions());
        assert_ne!(scalar.positions(), regional.positions());
        assert_eq!(
            scalar.contraction(),
            regional.contraction(),
            "the curve's c, not the scaled one"
        );
        varied[2] = 1.0;
        assert_eq!(ck_heart_set_vertex_max_contraction(regional.h, varied.as_ptr()), 1);
        assert!(
            error().contains("max contraction of vertex 2 must be in [0, 1)"),
            "{}",
            error()
        );
        assert_eq!(ck_heart_set_vertex_max_contraction(regional.h, std::ptr::null()), 0);
    }
}

#[test]
fn the_checks_without_a_heart_agree_with_the_setters() {
    let c = Cube::new();
    let params = [
        (0.3, 10, 0.01, 1.0, 1.0),
        (1.0, 10, 0.01, 1.0, 1.0),
        (0.3, 0, 0.01, 1.0, 1.0),
        (0.3, 10, -0.01, 1.0, 1.0),
        (0.3, 10, 0.01, 2.0, 1.0),
        (0.3, 10, 0.01, 1.0, f64::NAN),
    ];
    // The first of each list is good, the others each break one rule.
    for (i, (a, m, dt, d, cycle)) in params.into_iter().enumerate() {
        let checked = ck_check_params(a, m, dt, d, cycle, 1);
        let checked_msg = error();
        let set = unsafe { ck_heart_set_params(c.h, a, m, dt, d, cycle, 1) };
        assert_eq!(checked, set, "{a} {m} {dt} {d} {cycle}");
        assert_eq!(set == 0, i == 0, "{a} {m} {dt} {d} {cycle}");
        if set != 0 {
            assert_eq!(checked_msg, error());
        }
    }
    let curves: [(u32, u32, &[f64], &[f64]); 4] = [
        (1, 0, &[0.0, 0.5], &[0.0, 1.0]),
        (256, 0, &[0.0, 0.5], &[0.0, 1.0]),
        (1, 7, &[0.0, 0.5], &[0.0, 1.0]),
        (1, 0, &[0.5, 0.0], &[0.0, 1.0]),
    ];
    for (i, (label, kind, p, v)) in curves.into_iter().enumerate() {
        let k = p.len() as u32;
        let checked = unsafe { ck_check_curve(label, kind, p.as_ptr(), v.as_ptr(), k) };
        let checked_msg = error();
        let set = unsafe { ck_heart_set_curve(c.h, label, kind, p.as_ptr(), v.as_ptr(), k) };
        assert_eq!(checked, set, "label {label} kind {kind} phases {p:?}");
        assert_eq!(set == 0, i == 0, "label {label} kind {kind} phases {p:?}");
        if set != 0 {
            assert_eq!(checked_msg, error());
        }
    }
}
