//! Output of a column run: the profile table (CSV), VTK snapshots of the
//! degenerate 2D grid, and the residual history.

use crate::closures::Material;
use crate::fv::column::Profile;
use crate::fv::mesh::{Axis, Mesh};
use crate::io::vtk_grid::{write_vtr, CellField, VtkError};
use std::io::Write;
use std::path::Path;

/// The per-cell profile written to `profile.csv` and drawn by `compare`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ProfileTable {
    /// Cell-centre height above the base [m].
    pub z: Vec<f64>,
    pub phi: Vec<f64>,
    /// Downslope / wall-parallel velocity [m/s].
    pub u: Vec<f64>,
    /// Granular temperature [m²/s²].
    pub theta: Vec<f64>,
    /// Pressure [Pa].
    pub p: Vec<f64>,
    /// Shear stress [Pa].
    pub tau: Vec<f64>,
    /// Inertial number γ̇ d/√(p/ρ_s).
    pub inertial: Vec<f64>,
    /// Effective friction τ/p.
    pub mu_eff: Vec<f64>,
}

impl ProfileTable {
    pub fn from_profile(prof: &Profile, m: &Material) -> Self {
        let n = prof.z.len();
        let inertial = (0..n)
            .map(|i| {
                if prof.p[i] > 0.0 {
                    prof.shear_rate[i] * m.d / (prof.p[i] / m.rho_s).sqrt()
                } else {
                    0.0
                }
            })
            .collect();
        let mu_eff = (0..n)
            .map(|i| {
                if prof.p[i] > 0.0 {
                    prof.tau[i] / prof.p[i]
                } else {
                    0.0
                }
            })
            .collect();
        Self {
            z: prof.z.clone(),
            phi: prof.phi.clone(),
            u: prof.u.clone(),
            theta: prof.theta.clone(),
            p: prof.p.clone(),
            tau: prof.tau.clone(),
            inertial,
            mu_eff,
        }
    }

    /// Write the CSV with `#` provenance lines first.
    pub fn write_csv(&self, path: &Path, header: &[String]) -> std::io::Result<()> {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        for h in header {
            writeln!(f, "# {h}")?;
        }
        writeln!(f, "z,phi,u,theta,p,tau,I,mu_eff")?;
        for i in 0..self.z.len() {
            writeln!(
                f,
                "{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}",
                self.z[i],
                self.phi[i],
                self.u[i],
                self.theta[i],
                self.p[i],
                self.tau[i],
                self.inertial[i],
                self.mu_eff[i]
            )?;
        }
        f.flush()
    }
}

/// Write one VTK snapshot of a column profile; the column is drawn one tenth
/// of its depth wide.
pub fn write_snapshot(
    path: &Path,
    prof: &Profile,
    table: &ProfileTable,
    title: &str,
) -> Result<(), VtkError> {
    let z = Axis::from_faces(prof.z_face.clone()).map_err(|e| VtkError::Write {
        path: path.display().to_string(),
        message: format!("column faces: {e}"),
    })?;
    let depth = z.length();
    let mesh = Mesh::column(z, 0.1 * depth);
    let velocity = table.u.iter().flat_map(|&u| [u, 0.0, 0.0]).collect();
    let scalar = |name, v: &Vec<f64>| CellField {
        name,
        components: 1,
        values: v.clone(),
    };
    write_vtr(
        path,
        &mesh,
        &[
            scalar("phi", &table.phi),
            CellField {
                name: "velocity",
                components: 3,
                values: velocity,
            },
            scalar("theta", &table.theta),
            scalar("p", &table.p),
            scalar("tau", &table.tau),
            scalar("I", &table.inertial),
            scalar("mu_eff", &table.mu_eff),
        ],
        title,
    )
}

/// Write the residual history as `iteration,residual`.
pub fn write_residuals(path: &Path, history: &[f64]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "iteration,scaled_residual")?;
    for (i, r) in history.iter().enumerate() {
        writeln!(f, "{i},{r:.6e}")?;
    }
    f.flush()
}
