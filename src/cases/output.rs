//! Output of a column run: the profile table (CSV), VTK snapshots of the
//! degenerate 2D grid (cell and point data), and the residual history.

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

    /// The first non-finite value, as (column, row), if any.
    pub fn first_non_finite(&self) -> Option<(&'static str, usize)> {
        let columns: [(&'static str, &Vec<f64>); 8] = [
            ("z", &self.z),
            ("phi", &self.phi),
            ("u", &self.u),
            ("theta", &self.theta),
            ("p", &self.p),
            ("tau", &self.tau),
            ("I", &self.inertial),
            ("mu_eff", &self.mu_eff),
        ];
        columns
            .iter()
            .find_map(|(name, v)| v.iter().position(|x| !x.is_finite()).map(|i| (*name, i)))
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

/// Width of the drawn column as a fraction of the depth the layer would have
/// at φ = 1 (Σ φ_i Δz_i, fixed by the mass per area): the same in every snapshot
/// of a run, however the layer dilates, so ParaView's Outline and camera stay put.
const COLUMN_WIDTH: f64 = 0.1;

/// Values at the cell faces (`z_face`, N + 1) of a cell field (`z`, N centres):
/// linear between neighbouring centres, the end cells' values on the end faces.
fn at_faces(z: &[f64], z_face: &[f64], v: &[f64]) -> Vec<f64> {
    let n = v.len();
    (0..=n)
        .map(|j| match j {
            0 => v[0],
            j if j == n => v[n - 1],
            j => {
                let w = (z_face[j] - z[j - 1]) / (z[j] - z[j - 1]);
                (1.0 - w) * v[j - 1] + w * v[j]
            }
        })
        .collect()
}

/// Write one VTK snapshot of a column profile: a rectilinear grid one cell wide
/// (fixed width, [`COLUMN_WIDTH`]) with every field as cell data and, for line
/// plots, as point data on the cell faces.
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
    let solid_depth: f64 = prof.phi.iter().zip(&prof.dz).map(|(f, dz)| f * dz).sum();
    let mesh = Mesh::column(z, COLUMN_WIDTH * solid_depth);
    let fields: [(&str, &Vec<f64>); 7] = [
        ("phi", &table.phi),
        ("velocity", &table.u),
        ("theta", &table.theta),
        ("p", &table.p),
        ("tau", &table.tau),
        ("I", &table.inertial),
        ("mu_eff", &table.mu_eff),
    ];
    // u is the x component of the velocity vector.
    let field = |name, v: Vec<f64>| {
        if name == "velocity" {
            CellField {
                name,
                components: 3,
                values: v.iter().flat_map(|&u| [u, 0.0, 0.0]).collect(),
            }
        } else {
            CellField {
                name,
                components: 1,
                values: v,
            }
        }
    };
    let cells: Vec<CellField<'_>> = fields.iter().map(|&(n, v)| field(n, v.clone())).collect();
    // Nodes of the one-cell-wide grid: each face value twice (x = 0 and x = width).
    let points: Vec<CellField<'_>> = fields
        .iter()
        .map(|&(n, v)| {
            let faces = at_faces(&table.z, &prof.z_face, v);
            field(n, faces.iter().flat_map(|&f| [f, f]).collect())
        })
        .collect();
    write_vtr(path, &mesh, &cells, &points, title)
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
