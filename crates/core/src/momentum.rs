//! The rigid part of a per-vertex field, removed so that shape matching moves no centre of
//! mass and spins nothing (docs/algorithm.md, "Momentum").
//!
//! Overlapping regions with different weights and contractions blend into goals whose
//! mass-weighted mean differs from the current centre of mass (and whose mass-weighted moment
//! about it is not zero), so eq. 8 would inject linear and angular momentum from nowhere.
//! `RigidFrame::remove_rigid` takes out a + ω × (x_i − c), the rigid velocity field with the
//! field's own linear and angular momentum: the mass-weighted orthogonal projection onto the
//! fields with none, so it never lengthens a field (the update stays unconditionally stable).
//! Sums run sequentially in vertex order (bit-identical for any thread count).

use crate::linalg::{add, cross, dot, mat_vec, scale, sub, Mat3, Vec3};

/// A singular inertia tensor (every vertex on one line) has det ≤ this · (tr/2)³: there the
/// rotation is left in and only the translation removed.
const SINGULAR_INERTIA: f64 = 1e-12;

/// The centre of mass and the inverse inertia tensor of the current positions.
pub(crate) struct RigidFrame {
    centre: Vec3,
    inverse_mass: f64,
    /// I⁻¹ about the centre; None where I is singular.
    inverse_inertia: Option<Mat3>,
}

impl RigidFrame {
    /// c = Σ m x / Σ m and I = Σ m (|r|² E − r rᵀ) with r = x − c.
    pub(crate) fn new(x: &[Vec3], masses: &[f64]) -> Self {
        let mut total = 0.0;
        let mut moment = [0.0; 3];
        for (&p, &m) in x.iter().zip(masses) {
            total += m;
            moment = add(moment, scale(p, m));
        }
        let centre = scale(moment, 1.0 / total);
        let inertia = inertia(x.iter().zip(masses).map(|(&p, &m)| (sub(p, centre), m)));
        RigidFrame {
            centre,
            inverse_mass: 1.0 / total,
            inverse_inertia: inverse_spd(&inertia),
        }
    }

    /// field_i −= a + ω × (x_i − c) with a = Σ m f / Σ m, ω = I⁻¹ Σ m (x − c) × f: afterwards
    /// Σ m f = 0 and Σ m (x − c) × f = 0. (The solver does the same with `rigid_part` and
    /// `rigid_velocity` on a field of either precision; this is the form the tests check.)
    #[cfg(test)]
    pub(crate) fn remove_rigid(&self, x: &[Vec3], masses: &[f64], field: &mut [Vec3]) {
        let motion = self.rigid_part(x, masses, |i| field[i]);
        self.subtract(x, motion, field);
    }

    /// (a, ω) of the field f(i), i over the vertices, summed in vertex order.
    pub(crate) fn rigid_part(&self, x: &[Vec3], masses: &[f64], f: impl Fn(usize) -> Vec3) -> (Vec3, Vec3) {
        let mut linear = [0.0; 3];
        let mut angular = [0.0; 3];
        for (i, (&p, &m)) in x.iter().zip(masses).enumerate() {
            let v = f(i);
            linear = add(linear, scale(v, m));
            angular = add(angular, scale(cross(sub(p, self.centre), v), m));
        }
        let spin = self.inverse_inertia.map_or([0.0; 3], |inv| mat_vec(&inv, angular));
        (scale(linear, self.inverse_mass), spin)
    }

    /// out_i −= a + ω × (x_i − c).
    pub(crate) fn subtract(&self, x: &[Vec3], motion: (Vec3, Vec3), out: &mut [Vec3]) {
        for (&p, o) in x.iter().zip(out.iter_mut()) {
            *o = sub(*o, self.rigid_velocity(p, motion));
        }
    }

    /// a + ω × (p − c), the rigid field (a, ω) at p.
    #[inline]
    pub(crate) fn rigid_velocity(&self, p: Vec3, (shift, spin): (Vec3, Vec3)) -> Vec3 {
        add(shift, cross(spin, sub(p, self.centre)))
    }
}

/// I = Σ m (|r|² E − r rᵀ) of (offset r, mass m) pairs, summed in their order.
pub(crate) fn inertia(terms: impl Iterator<Item = (Vec3, f64)>) -> Mat3 {
    let mut inertia = [[0.0; 3]; 3];
    for (r, m) in terms {
        let r2 = dot(r, r);
        for a in 0..3 {
            for b in 0..3 {
                let diagonal = if a == b { r2 } else { 0.0 };
                inertia[a][b] += m * (diagonal - r[a] * r[b]);
            }
        }
    }
    inertia
}

/// Whether points of an inertia tensor (`inertia`) fix a rotation about its centre: false
/// where they all lie on one line through it (the tensor is singular, `SINGULAR_INERTIA`).
pub(crate) fn fixes_a_turn(inertia: &Mat3) -> bool {
    inverse_spd(inertia).is_some()
}

/// The inverse of a symmetric positive semi-definite 3×3 matrix by its adjugate, or None where
/// it is (numerically) singular.
fn inverse_spd(a: &Mat3) -> Option<Mat3> {
    let adj: Mat3 = std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            // Cofactor (j, i) of a; a is symmetric, so also (i, j).
            let (r0, r1) = ((j + 1) % 3, (j + 2) % 3);
            let (c0, c1) = ((i + 1) % 3, (i + 2) % 3);
            a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]
        })
    });
    let det = a[0][0] * adj[0][0] + a[0][1] * adj[1][0] + a[0][2] * adj[2][0];
    let half_trace = 0.5 * (a[0][0] + a[1][1] + a[2][2]);
    // Also None for a NaN determinant.
    let regular = det > SINGULAR_INERTIA * half_trace * half_trace * half_trace;
    regular.then(|| adj.map(|row| row.map(|x| x / det)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{mat_mul, norm, IDENTITY};

    fn cloud() -> (Vec<Vec3>, Vec<f64>) {
        let x: Vec<Vec3> = (0..40)
            .map(|i| {
                let t = i as f64;
                [(0.7 * t).sin() * 9.0 + 40.0, (1.3 * t).cos() * 5.0, 0.25 * t - 3.0]
            })
            .collect();
        let m = (0..40).map(|i| 1.0 + (i % 7) as f64 * 0.3).collect();
        (x, m)
    }

    fn momenta(x: &[Vec3], m: &[f64], f: &[Vec3], c: Vec3) -> (Vec3, Vec3) {
        let mut p = [0.0; 3];
        let mut l = [0.0; 3];
        for i in 0..x.len() {
            p = add(p, scale(f[i], m[i]));
            l = add(l, scale(cross(sub(x[i], c), f[i]), m[i]));
        }
        (p, l)
    }

    #[test]
    fn removes_linear_and_angular_momentum() {
        let (x, m) = cloud();
        let frame = RigidFrame::new(&x, &m);
        let mut f: Vec<Vec3> = (0..x.len())
            .map(|i| [(i as f64).sin() + 2.0, (2.0 * i as f64).cos(), 0.1 * i as f64])
            .collect();
        frame.remove_rigid(&x, &m, &mut f);
        let (p, l) = momenta(&x, &m, &f, frame.centre);
        // Sums of ~40 terms of size ≤ 10² (mass · lever · field): round-off ~1e-13.
        assert!(norm(p) < 1e-12 && norm(l) < 1e-11, "{p:?} {l:?}");
    }

    #[test]
    fn a_rigid_field_is_removed_entirely_and_a_free_one_kept() {
        let (x, m) = cloud();
        let frame = RigidFrame::new(&x, &m);
        let (a, w) = ([1.0, -2.0, 0.5], [0.3, 0.1, -0.2]);
        let mut rigid: Vec<Vec3> = x.iter().map(|&p| add(a, cross(w, sub(p, frame.centre)))).collect();
        frame.remove_rigid(&x, &m, &mut rigid);
        // Round-off of fields of size ~5 mm/s: ~1e-14.
        assert!(rigid.iter().all(|f| norm(*f) < 1e-12));
        // A projection: what it leaves has no rigid part left to remove.
        let mut free: Vec<Vec3> = (0..x.len())
            .map(|i| [(i as f64).cos(), 0.5, (0.3 * i as f64).sin()])
            .collect();
        frame.remove_rigid(&x, &m, &mut free);
        let mut again = free.clone();
        frame.remove_rigid(&x, &m, &mut again);
        assert!(free.iter().zip(&again).all(|(a, b)| norm(sub(*a, *b)) < 1e-12));
    }

    #[test]
    fn never_lengthens_a_field() {
        let (x, m) = cloud();
        let frame = RigidFrame::new(&x, &m);
        let f: Vec<Vec3> = (0..x.len()).map(|i| [(3.0 * i as f64).sin(), 1.0, -0.5]).collect();
        let mut g = f.clone();
        frame.remove_rigid(&x, &m, &mut g);
        let energy = |v: &[Vec3]| v.iter().zip(&m).map(|(f, m)| m * dot(*f, *f)).sum::<f64>();
        assert!(energy(&g) <= energy(&f));
    }

    #[test]
    fn inverse_of_an_inertia_and_of_a_line() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let inv = inverse_spd(&a).unwrap();
        let e = mat_mul(&a, &inv);
        for i in 0..3 {
            for j in 0..3 {
                assert!((e[i][j] - IDENTITY[i][j]).abs() < 1e-14);
            }
        }
        // Points on the x axis: I = diag(0, s, s) has no inverse.
        assert!(inverse_spd(&[[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]]).is_none());
    }
}
