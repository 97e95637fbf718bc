//! Weights w_i^r of the mass centres and of the blend (paper, "Fiber direction dependent
//! weights"), laid out parallel to the region CSR.

use crate::linalg::{dot, norm, scale, sub, Vec3};
use crate::regions::Regions;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightModel {
    /// w_i^r = m_i ((d_r · v_i/|v_i|)² + 0.01): stiffer along the fibre.
    Anisotropic,
    /// w_i^r = m_i / |N_i| (Rivers & James 2007; Ijiri et al. 2008).
    Isotropic,
}

/// Floor of the directional term, the paper's 0.01.
const DIRECTION_FLOOR: f64 = 0.01;
/// Mean of (d·u)² over unit directions u: used where v_i has no direction (see docs/algorithm.md).
const UNDEFINED_DIRECTION: f64 = 1.0 / 3.0;

/// One weight per (region, member) pair, in CSR order.
pub fn region_weights(
    regions: &Regions,
    rest: &[Vec3],
    fibers: &[Vec3],
    masses: &[f64],
    model: WeightModel,
) -> Vec<f64> {
    let mut w = vec![0.0; regions.members.len()];
    for (r, &fiber) in fibers.iter().enumerate() {
        let range = regions.range(r);
        let members = regions.members_of(r);
        match model {
            WeightModel::Isotropic => {
                for (k, &i) in members.iter().enumerate() {
                    w[range.start + k] = masses[i as usize] / regions.range(i as usize).len() as f64;
                }
            }
            WeightModel::Anisotropic => {
                let v: Vec<Vec3> = offsets_from_mass_centre(members, rest, masses);
                let radius = v.iter().map(|&x| norm(x)).fold(0.0, f64::max);
                for (k, &i) in members.iter().enumerate() {
                    let len = norm(v[k]);
                    let direction = if len > 1e-9 * radius {
                        let c = dot(fiber, v[k]) / len;
                        c * c
                    } else {
                        UNDEFINED_DIRECTION
                    };
                    w[range.start + k] = masses[i as usize] * (direction + DIRECTION_FLOOR);
                }
            }
        }
    }
    w
}

/// v_i = x0_i − (mass centre of the region), for each member.
fn offsets_from_mass_centre(members: &[u32], rest: &[Vec3], masses: &[f64]) -> Vec<Vec3> {
    let mut total = 0.0;
    let mut centre = [0.0; 3];
    for &i in members {
        let m = masses[i as usize];
        total += m;
        for a in 0..3 {
            centre[a] += m * rest[i as usize][a];
        }
    }
    let centre = scale(centre, 1.0 / total);
    members.iter().map(|&i| sub(rest[i as usize], centre)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anisotropic_prefers_the_fiber_direction() {
        // Vertex 0 at the origin; 1 along x, 2 along y, 3 along z.
        let rest = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let regions = Regions::from_tets(4, &[[0, 1, 2, 3]]).unwrap();
        let fibers = [[1.0, 0.0, 0.0]; 4];
        let w = region_weights(&regions, &rest, &fibers, &[1.0; 4], WeightModel::Anisotropic);
        let r0 = &w[regions.range(0)];
        assert!(r0[1] > r0[2] && r0[1] > r0[3]);
        assert!(r0.iter().all(|&x| x >= DIRECTION_FLOOR));
    }

    #[test]
    fn isotropic_divides_mass_by_region_size() {
        let regions = Regions::from_tets(5, &[[0, 1, 2, 3], [1, 2, 3, 4]]).unwrap();
        let rest = [[0.0; 3]; 5];
        let w = region_weights(
            &regions,
            &rest,
            &[[1.0, 0.0, 0.0]; 5],
            &[2.0; 5],
            WeightModel::Isotropic,
        );
        // Vertex 4's own region has 4 members, so its weight in every region is 2/4.
        let slot = regions.slot_of(1, 4).unwrap();
        assert_eq!(w[slot], 0.5);
    }
}
