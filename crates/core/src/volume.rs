//! Tissue volume and the global volume correction (after Takamatsu & Kanai, volume-preserving
//! shape matching): the goal shape is pushed along the boundary normal field u = ∂V/∂y by the
//! α that solves V(g + α u) = V0.

use crate::linalg::{add, cross, dot, scale, tet_volume, Vec3};
use crate::precision::{point_to_f64, Float, Point};

/// The outward boundary triangles of a positively oriented tetrahedral mesh, and for every
/// vertex the faces it lies on (CSR), for the gather of ∂V/∂y.
#[derive(Debug, Clone)]
pub struct Boundary {
    pub faces: Vec<[u32; 3]>,
    offsets: Vec<usize>,
    /// (face, corner) pairs, grouped per vertex.
    incident: Vec<(u32, u8)>,
}

impl Boundary {
    pub fn from_tets(n_vertices: usize, tets: &[[u32; 4]]) -> Self {
        // Faces of a positive tet (a,b,c,d) with outward normals.
        let mut all: Vec<([u32; 3], [u32; 3])> = Vec::with_capacity(tets.len() * 4);
        for &[a, b, c, d] in tets {
            for f in [[b, c, d], [a, d, c], [a, b, d], [a, c, b]] {
                let mut key = f;
                key.sort_unstable();
                all.push((key, f));
            }
        }
        all.sort_unstable();
        let mut faces = Vec::new();
        let mut k = 0;
        while k < all.len() {
            let mut e = k + 1;
            while e < all.len() && all[e].0 == all[k].0 {
                e += 1;
            }
            if e - k == 1 {
                faces.push(all[k].1);
            }
            k = e;
        }
        let mut offsets = vec![0usize; n_vertices + 1];
        for f in &faces {
            for &v in f {
                offsets[v as usize + 1] += 1;
            }
        }
        for i in 0..n_vertices {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut incident = vec![(0u32, 0u8); offsets[n_vertices]];
        for (fi, f) in faces.iter().enumerate() {
            for (corner, &v) in f.iter().enumerate() {
                incident[fill[v as usize]] = (fi as u32, corner as u8);
                fill[v as usize] += 1;
            }
        }
        Boundary {
            faces,
            offsets,
            incident,
        }
    }

    /// ∂V/∂y_i = Σ_{faces (i,j,k)} (y_j × y_k)/6, zero off the boundary.
    pub fn volume_gradient(&self, i: usize, y: &[Vec3]) -> Vec3 {
        let mut g = [0.0; 3];
        for &(f, corner) in &self.incident[self.offsets[i]..self.offsets[i + 1]] {
            let face = self.faces[f as usize];
            let j = face[(corner as usize + 1) % 3] as usize;
            let k = face[(corner as usize + 2) % 3] as usize;
            g = add(g, cross(y[j], y[k]));
        }
        scale(g, 1.0 / 6.0)
    }

    /// Coefficients of the cubic V(g + α u) = a0 + a1 α + a2 α² + a3 α³, summed in face order.
    /// `u` in either precision (widened exactly).
    pub fn volume_cubic<F: Float>(&self, g: &[Vec3], u: &[Point<F>]) -> [f64; 4] {
        let mut a = [0.0; 4];
        for f in &self.faces {
            let [p0, p1, p2] = f.map(|v| g[v as usize]);
            let [u0, u1, u2] = f.map(|v| point_to_f64::<F>(u[v as usize]));
            a[0] += dot(p0, cross(p1, p2));
            a[1] += dot(u0, cross(p1, p2)) + dot(p0, cross(u1, p2)) + dot(p0, cross(p1, u2));
            a[2] += dot(p0, cross(u1, u2)) + dot(u0, cross(p1, u2)) + dot(u0, cross(u1, p2));
            a[3] += dot(u0, cross(u1, u2));
        }
        a.map(|x| x / 6.0)
    }
}

/// Σ of signed tetrahedron volumes (mm³).
pub fn tissue_volume(y: &[Vec3], tets: &[[u32; 4]]) -> f64 {
    tets.iter()
        .map(|t| tet_volume(y[t[0] as usize], y[t[1] as usize], y[t[2] as usize], y[t[3] as usize]))
        .sum()
}

/// α with V(α) = target, by Newton from 0 (at most 4 steps, stop within 1e-12 relative).
pub fn correction_step(cubic: [f64; 4], target: f64) -> f64 {
    let [a0, a1, a2, a3] = cubic;
    let mut alpha = 0.0;
    for _ in 0..4 {
        let v = a0 + alpha * (a1 + alpha * (a2 + alpha * a3));
        if (v - target).abs() <= 1e-12 * target.abs() {
            break;
        }
        let dv = a1 + alpha * (2.0 * a2 + 3.0 * alpha * a3);
        if dv.is_nan() || dv == 0.0 {
            break;
        }
        alpha -= (v - target) / dv;
    }
    if alpha.is_finite() {
        alpha
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::precision::point_of;

    fn cube() -> (Vec<Vec3>, Vec<[u32; 4]>) {
        let p: Vec<Vec3> = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        // Five-tet split, each tet positively oriented.
        let tets = vec![[0, 3, 5, 6], [1, 0, 3, 5], [2, 0, 3, 6], [4, 0, 5, 6], [7, 3, 5, 6]];
        let tets = tets
            .into_iter()
            .map(|t: [u32; 4]| {
                let v = tet_volume(p[t[0] as usize], p[t[1] as usize], p[t[2] as usize], p[t[3] as usize]);
                if v < 0.0 {
                    [t[0], t[2], t[1], t[3]]
                } else {
                    t
                }
            })
            .collect();
        (p, tets)
    }

    #[test]
    fn boundary_encloses_the_tissue_volume() {
        let (p, tets) = cube();
        let b = Boundary::from_tets(8, &tets);
        assert_eq!(b.faces.len(), 12);
        let zero = vec![point_of::<f64>([0.0; 3]); 8];
        let cubic = b.volume_cubic::<f64>(&p, &zero);
        assert!((cubic[0] - 1.0).abs() < 1e-14);
        assert!((tissue_volume(&p, &tets) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn correction_restores_the_volume() {
        let (p, tets) = cube();
        let b = Boundary::from_tets(8, &tets);
        let squeezed: Vec<Vec3> = p.iter().map(|x| [x[0] * 0.8, x[1], x[2]]).collect();
        let u: Vec<Vec3> = (0..8).map(|i| b.volume_gradient(i, &squeezed)).collect();
        let gradient: Vec<Point<f64>> = u.iter().map(|&d| point_of::<f64>(d)).collect();
        let alpha = correction_step(b.volume_cubic::<f64>(&squeezed, &gradient), 1.0);
        let moved: Vec<Vec3> = squeezed
            .iter()
            .zip(&u)
            .map(|(x, d)| add(*x, scale(*d, alpha)))
            .collect();
        assert!((tissue_volume(&moved, &tets) - 1.0).abs() < 1e-12);
    }
}
