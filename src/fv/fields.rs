//! The state of the 2D solver on a [`Staggered`] grid: face velocities (x-nodes
//! then z-nodes, see [`crate::fv::staggered`]), cell pressure and solids
//! fraction, and the derived cell fields written to output (shear rate
//! γ̇ = √(2 S:S), divergence).

use crate::fv::mesh::Geometry;
use crate::fv::staggered::{Dir, Staggered};

/// Primary fields.
#[derive(Clone, Debug, PartialEq)]
pub struct Fields {
    /// Face-normal velocities [m/s]: x (r) components on x-faces, then z on z-faces.
    pub vel: Vec<f64>,
    /// Pressure per cell [Pa].
    pub p: Vec<f64>,
    /// Solids volume fraction φ per cell.
    pub phi: Vec<f64>,
    /// Out-of-plane velocity per cell [m/s] (zero unless the flow carries one).
    pub v: Vec<f64>,
}

impl Fields {
    /// Fluid at rest with zero pressure and uniform φ.
    pub fn at_rest(s: &Staggered<'_>, phi: f64) -> Self {
        Self {
            vel: vec![0.0; s.unknowns()],
            p: vec![0.0; s.mesh.cells()],
            phi: vec![phi; s.mesh.cells()],
            v: vec![0.0; s.mesh.cells()],
        }
    }

    /// Cell-centred velocity (u, w), the mean of the two faces of each direction.
    pub fn cell_velocity(&self, s: &Staggered<'_>) -> Vec<[f64; 2]> {
        let m = s.mesh;
        let mut out = Vec::with_capacity(m.cells());
        for k in 0..m.nz() {
            for i in 0..m.nx() {
                let u = 0.5 * (self.vel[s.node(Dir::X, i, k)] + self.vel[s.node(Dir::X, i + 1, k)]);
                let w = 0.5 * (self.vel[s.node(Dir::Z, k, i)] + self.vel[s.node(Dir::Z, k + 1, i)]);
                out.push([u, w]);
            }
        }
        out
    }
}

/// Shear rate γ̇ = √(2 S:S) per cell of a face velocity field, S = ½(∇u + ∇uᵀ):
/// S_xx, S_zz (and S_θθ = u_r/r in axisymmetric geometry) at the centre from the
/// cell's own faces, S_xz the mean of the four corner values (zero in solid cells).
pub fn shear_rate(s: &Staggered<'_>, vel: &[f64], out: &mut [f64]) {
    let m = s.mesh;
    let (nx, nz) = (m.nx(), m.nz());
    // S_xz at corner (i, k) for i in 0..=nx, k in 0..=nz; zero where a wall or
    // side makes a one-sided estimate (the corner of a free-slip wall has S_xz = 0
    // to first order, and the wall shear is picked up by the neighbouring corners).
    let corner = |i: usize, k: usize| -> f64 {
        let du = match (k.checked_sub(1), (k < nz).then_some(k)) {
            (Some(a), Some(b)) if i <= nx => {
                (vel[s.node(Dir::X, i, b)] - vel[s.node(Dir::X, i, a)]) / s.gap(Dir::Z, k)
            }
            _ => 0.0,
        };
        let dw = match (i.checked_sub(1), (i < nx).then_some(i)) {
            (Some(a), Some(b)) => {
                (vel[s.node(Dir::Z, k, b)] - vel[s.node(Dir::Z, k, a)]) / s.gap(Dir::X, i)
            }
            _ => 0.0,
        };
        0.5 * (du + dw)
    };
    for k in 0..nz {
        for i in 0..nx {
            let p = m.index(i, k);
            if !m.is_open(i, k) {
                out[p] = 0.0;
                continue;
            }
            let (uw, ue) = (vel[s.node(Dir::X, i, k)], vel[s.node(Dir::X, i + 1, k)]);
            let (ws, wn) = (vel[s.node(Dir::Z, k, i)], vel[s.node(Dir::Z, k + 1, i)]);
            let sxx = (ue - uw) / m.x.width(i);
            let szz = (wn - ws) / m.z.width(k);
            let stt = match m.geometry {
                Geometry::Planar => 0.0,
                Geometry::Axisymmetric => 0.5 * (uw + ue) / m.x.centre(i),
            };
            let sxz =
                0.25 * (corner(i, k) + corner(i + 1, k) + corner(i, k + 1) + corner(i + 1, k + 1));
            out[p] = (2.0 * (sxx * sxx + szz * szz + stt * stt + 2.0 * sxz * sxz)).sqrt();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fv::mesh::{Axis, Mesh};

    #[test]
    fn simple_shear_has_shear_rate_equal_to_the_velocity_gradient() {
        // u = γ̇ z: S_xz = γ̇/2, so √(2 S:S) = √(2·2·(γ̇/2)²) = γ̇ in every interior cell.
        let m = Mesh::new(
            Axis::uniform(0.0, 1.0, 4).unwrap(),
            Axis::uniform(0.0, 1.0, 6).unwrap(),
            Geometry::Planar,
        )
        .unwrap();
        let s = Staggered::new(&m, [true, false]);
        let mut vel = vec![0.0; s.unknowns()];
        for k in 0..6 {
            for i in 0..=4 {
                vel[s.node(Dir::X, i, k)] = 3.0 * m.z.centre(k);
            }
        }
        let mut g = vec![0.0; m.cells()];
        shear_rate(&s, &vel, &mut g);
        for k in 1..5 {
            for i in 0..4 {
                approx::assert_relative_eq!(g[m.index(i, k)], 3.0, max_relative = 1e-12);
            }
        }
    }
}
