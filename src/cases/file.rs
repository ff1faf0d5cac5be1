//! Case files (TOML): the set-up of a continuum run, with `--set key=value`
//! overrides and range checks that name the file, the key and the range.

use crate::fv::boundary::{EnergyBc, SlipBc, WallBc};
use crate::input::{apply_overrides, check_range, from_table, read_toml, InputError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A case file. Exactly one of `chute` / `couette` is given.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Case name (used in outputs).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Closure file, relative to this case file (or to the working directory).
    pub closure: PathBuf,
    /// Keys of the closure file to replace (same layout as the closure file).
    #[serde(default)]
    pub closure_overrides: toml::Table,
    pub chute: Option<ChuteSpec>,
    pub couette: Option<CouetteSpec>,
    pub grid: GridSpec,
    #[serde(default)]
    pub solver: SolverSpec,
    #[serde(default)]
    pub output: OutputSpec,
}

/// A fully developed layer on an inclined bumpy base with a free surface.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ChuteSpec {
    /// Inclination θ [degrees].
    pub angle_deg: f64,
    /// Gravity magnitude g [m/s²].
    pub gravity: f64,
    /// Held-up solids mass per unit base area, ρ_s ∫φ dz [kg/m²].
    pub mass_per_area: f64,
    /// Base condition (its velocity is the base speed, normally 0).
    pub base: WallBc,
    /// Solids fraction of an incompressible rheology (default: the closure file's).
    pub rheology_phi: Option<f64>,
}

/// Plane Couette cell: walls at z = 0 and z = gap moving at −U and +U.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CouetteSpec {
    /// Wall gap H [m].
    pub gap: f64,
    /// Wall speed U [m/s] (bottom −U, top +U: shear rate 2U/H).
    pub wall_speed: f64,
    /// Solids mass per unit wall area [kg/m²] (mean φ = m/(ρ_s H)).
    pub mass_per_area: f64,
    /// Gravity normal to the walls, towards the bottom wall [m/s²] (0: none).
    pub gravity: f64,
    /// Tangential-momentum condition of both walls.
    pub slip: SlipBc,
    /// Energy condition of both walls.
    pub energy: EnergyBc,
    /// Solids fraction of an incompressible rheology (default: the closure file's).
    pub rheology_phi: Option<f64>,
}

/// Most cells a column may have: memory is linear in cells, about 2.4 kB per cell
/// (measured: 243 MB peak RSS at 10⁵ cells, issue 8 item 10), so 10⁵ cells stay
/// within a quarter of a gigabyte; finer columns resolve nothing the continuum
/// model holds (10⁵ cells across a layer of a few hundred grains).
pub const MAX_CELLS: usize = 100_000;

/// Largest ratio of the biggest to the smallest cell mass of a stretched grid:
/// beyond it the thinnest cells are below the round-off of the layer's mass
/// coordinate relative to the thickest (the face positions stop increasing
/// for ratios near 1e16), and the residual's round-off floor, which grows with
/// the ratio, passes the solver tolerance long before that.
pub const MAX_CELL_MASS_RATIO: f64 = 1e6;

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Number of cells across the layer.
    pub cells: usize,
    /// Ratio of successive cell masses, bottom to top (1 = uniform).
    #[serde(default = "one")]
    pub stretching: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// Scaled steady residual tolerance (see fv::solver).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// First pseudo-time step as a fraction of the case's time scale
    /// (√(d/g) on a chute, 1/γ̇ in a Couette cell).
    #[serde(default = "default_dt_fraction")]
    pub dt_fraction: f64,
    /// Starting state: the case's local-equilibrium guess, or the layer at rest
    /// (u = base velocity; for a μ(I) rheology solved by continuation in its
    /// shear-rate floor, see cases::runner).
    #[serde(default)]
    pub start: Start,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Start {
    #[default]
    Guess,
    Rest,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Write a VTK snapshot every this many accepted iterations (0: first and last only).
    #[serde(default)]
    pub snapshot_every: usize,
    /// Write `checkpoint.json` every this many accepted iterations (0: at the end only;
    /// it is always written at the end, steady or not).
    #[serde(default = "default_checkpoint_every")]
    pub checkpoint_every: usize,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            snapshot_every: 0,
            checkpoint_every: default_checkpoint_every(),
        }
    }
}

fn default_checkpoint_every() -> usize {
    50
}

fn one() -> f64 {
    1.0
}
fn default_tolerance() -> f64 {
    1e-9
}
fn default_max_iterations() -> usize {
    400
}
fn default_dt_fraction() -> f64 {
    0.1
}

impl GridSpec {
    /// Allowed stretching ratios for this many cells: r^(N−1) within
    /// [1/MAX_CELL_MASS_RATIO, MAX_CELL_MASS_RATIO].
    pub fn stretching_range(&self) -> (f64, f64) {
        let hi = MAX_CELL_MASS_RATIO.powf(1.0 / (self.cells.max(2) - 1) as f64);
        (1.0 / hi, hi)
    }

    fn check_stretching(&self, path: &Path) -> Result<(), InputError> {
        let (lo, hi) = self.stretching_range();
        let r = self.stretching;
        if r.is_finite() && (lo..=hi).contains(&r) {
            return Ok(());
        }
        Err(InputError::Range {
            path: path.to_owned(),
            key: "grid.stretching".to_owned(),
            value: short(r),
            allowed: format!(
                "allowed range is [{lo:.6}, {hi:.6}] for grid.cells = {} (largest/smallest cell mass at most {MAX_CELL_MASS_RATIO:e})",
                self.cells
            ),
        })
    }
}

/// A number as a person writes it: plain between 1e-4 and 1e6, else in exponent form
/// (Display would print 1e308 with 309 digits).
pub fn short(v: f64) -> String {
    if v == 0.0 || (1e-4..1e6).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

impl Default for SolverSpec {
    fn default() -> Self {
        Self {
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
            dt_fraction: default_dt_fraction(),
            start: Start::Guess,
        }
    }
}

impl CaseFile {
    /// Read a case file, apply `--set` overrides, validate.
    pub fn load(path: &Path, sets: &[String]) -> Result<Self, InputError> {
        let mut table: toml::Table = read_toml(path)?;
        // A DEM case has none of the continuum tables and DEM ones instead: say so rather
        // than "unknown field `contact`".
        let continuum = ["chute", "couette"].iter().any(|k| table.contains_key(*k));
        let dem = ["particles", "contact"]
            .iter()
            .filter(|k| table.contains_key(**k))
            .map(|k| format!("[{k}]"))
            .collect::<Vec<_>>();
        if !continuum && !dem.is_empty() {
            return Err(InputError::Parse {
                path: path.to_owned(),
                message: format!(
                    "this is a DEM case file (it has {}): use `granflow dem run`",
                    dem.join(" and ")
                ),
            });
        }
        apply_overrides(path, &mut table, sets)?;
        let case: CaseFile = from_table(path, table)?;
        case.validate(path)?;
        Ok(case)
    }

    fn validate(&self, path: &Path) -> Result<(), InputError> {
        let inf = f64::INFINITY;
        match (&self.chute, &self.couette) {
            (Some(c), None) => {
                check_range(path, "chute.angle_deg", c.angle_deg, 0.0, true, 90.0, true)?;
                check_range(path, "chute.gravity", c.gravity, 0.0, true, inf, true)?;
                check_range(
                    path,
                    "chute.mass_per_area",
                    c.mass_per_area,
                    0.0,
                    true,
                    inf,
                    true,
                )?;
                check_wall(path, "chute.base", &c.base)?;
                if let Some(p) = c.rheology_phi {
                    check_range(path, "chute.rheology_phi", p, 0.0, true, 1.0, true)?;
                }
            }
            (None, Some(c)) => {
                check_range(path, "couette.gap", c.gap, 0.0, true, inf, true)?;
                check_range(
                    path,
                    "couette.wall_speed",
                    c.wall_speed,
                    0.0,
                    true,
                    inf,
                    true,
                )?;
                check_range(
                    path,
                    "couette.mass_per_area",
                    c.mass_per_area,
                    0.0,
                    true,
                    inf,
                    true,
                )?;
                check_range(path, "couette.gravity", c.gravity, 0.0, false, inf, true)?;
                check_wall(
                    path,
                    "couette",
                    &WallBc {
                        velocity: 0.0,
                        slip: c.slip,
                        energy: c.energy,
                    },
                )?;
                if let Some(p) = c.rheology_phi {
                    check_range(path, "couette.rheology_phi", p, 0.0, true, 1.0, true)?;
                }
            }
            _ => {
                return Err(InputError::Parse {
                    path: path.to_owned(),
                    message: "give exactly one of the tables [chute] and [couette]".to_owned(),
                })
            }
        }
        check_range(
            path,
            "grid.cells",
            self.grid.cells as f64,
            2.0,
            false,
            MAX_CELLS as f64,
            false,
        )?;
        self.grid.check_stretching(path)?;
        if self.closure.as_os_str().is_empty() || self.closure.to_string_lossy().ends_with('/') {
            return Err(InputError::Range {
                path: path.to_owned(),
                key: "closure".to_owned(),
                value: format!("{:?}", self.closure.display().to_string()),
                allowed: "the path of a closure file (.toml), relative to the case file".to_owned(),
            });
        }
        check_range(
            path,
            "solver.tolerance",
            self.solver.tolerance,
            0.0,
            true,
            1.0,
            true,
        )?;
        check_range(
            path,
            "solver.max_iterations",
            self.solver.max_iterations as f64,
            1.0,
            false,
            1e7,
            false,
        )?;
        check_range(
            path,
            "solver.dt_fraction",
            self.solver.dt_fraction,
            0.0,
            true,
            inf,
            true,
        )?;
        Ok(())
    }

    /// The closure file: relative to the case file's folder if it exists there,
    /// else as given (relative to the working directory, e.g. the repository root).
    pub fn closure_path(&self, case_path: &Path) -> PathBuf {
        let beside = case_path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&self.closure);
        if beside.exists() {
            beside
        } else {
            self.closure.clone()
        }
    }
}

fn check_wall(path: &Path, key: &str, w: &WallBc) -> Result<(), InputError> {
    check_range(
        path,
        &format!("{key}.velocity"),
        w.velocity,
        f64::NEG_INFINITY,
        true,
        f64::INFINITY,
        true,
    )?;
    if let SlipBc::JohnsonJackson { specularity } = w.slip {
        check_range(
            path,
            &format!("{key}.slip.specularity"),
            specularity,
            0.0,
            false,
            1.0,
            false,
        )?;
    }
    if let EnergyBc::JohnsonJackson { wall_restitution } = w.energy {
        check_range(
            path,
            &format!("{key}.energy.wall_restitution"),
            wall_restitution,
            0.0,
            false,
            1.0,
            false,
        )?;
    }
    Ok(())
}
