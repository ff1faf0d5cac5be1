//! Field storage on a staggered [`Mesh`]: cell-centred φ, Θ, p; face-normal
//! velocities u (x-faces) and w (z-faces); and the derived cell fields written
//! to output (τ, I, μ_eff).

use crate::fv::mesh::Mesh;

/// Primary fields. x-faces are laid out `k·(nx+1) + i`, z-faces `k·nx + i`;
/// on a periodic-x grid x-face `nx` repeats face 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Fields {
    /// Solids volume fraction φ per cell.
    pub phi: Vec<f64>,
    /// Granular temperature Θ [m²/s²] per cell (zero for μ(I) rheology).
    pub theta: Vec<f64>,
    /// Solids pressure p [Pa] per cell.
    pub p: Vec<f64>,
    /// x (r) velocity on x-faces [m/s].
    pub u: Vec<f64>,
    /// z velocity on z-faces [m/s].
    pub w: Vec<f64>,
}

/// Derived per-cell fields: shear stress τ = τ_xz [Pa], inertial number
/// I = γ̇ d/√(p/ρ_s), effective friction μ_eff = τ/p, shear rate γ̇ [1/s].
#[derive(Clone, Debug, PartialEq)]
pub struct Derived {
    pub tau: Vec<f64>,
    pub inertial: Vec<f64>,
    pub mu_eff: Vec<f64>,
    pub shear_rate: Vec<f64>,
}

impl Fields {
    /// Zero fields sized for `mesh`.
    pub fn zeros(mesh: &Mesh) -> Self {
        let (nx, nz) = (mesh.nx(), mesh.nz());
        Self {
            phi: vec![0.0; nx * nz],
            theta: vec![0.0; nx * nz],
            p: vec![0.0; nx * nz],
            u: vec![0.0; (nx + 1) * nz],
            w: vec![0.0; nx * (nz + 1)],
        }
    }

    /// Cell-centred velocity (u, w), the mean of the two faces of each direction.
    pub fn cell_velocity(&self, mesh: &Mesh) -> Vec<[f64; 2]> {
        let nx = mesh.nx();
        let mut out = Vec::with_capacity(mesh.cells());
        for k in 0..mesh.nz() {
            for i in 0..nx {
                let u = 0.5 * (self.u[k * (nx + 1) + i] + self.u[k * (nx + 1) + i + 1]);
                let w = 0.5 * (self.w[k * nx + i] + self.w[(k + 1) * nx + i]);
                out.push([u, w]);
            }
        }
        out
    }

    /// Solids mass Σ ρ_s φ V over open cells [kg, or kg per unit depth in planar 2D].
    pub fn solids_mass(&self, mesh: &Mesh, rho_s: f64) -> f64 {
        let mut m = 0.0;
        for k in 0..mesh.nz() {
            for i in 0..mesh.nx() {
                if mesh.is_open(i, k) {
                    m += rho_s * self.phi[mesh.index(i, k)] * mesh.volume(i, k);
                }
            }
        }
        m
    }
}
