//! Calibration sweep files: the grid φ × μ × e (× N × k*) of homogeneous-shear runs from one
//! base DEM case, TOML → validated [`SweepPoint`]s. Every error names the sweep file, the key
//! and what is allowed.
//!
//! ```toml
//! base = "../../cases/dem/calibration-3d.toml"  # relative to this file
//! e = [0.7, 0.9]                    # contact.restitution
//! n = [2000]                        # particles.n (optional: the base case's)
//! k_star = [1e5]                    # k* = k_n/(ρ_s d³ γ̇²) (optional; run.dt scaled with t_c)
//! [set]                             # overrides of the base case for every run (optional)
//! "run.duration" = 200.0
//! [[block]]                         # φ values for a set of μ (φ_c depends on μ)
//! mu = [0.0]
//! phi = [0.05, 0.1, 0.2]
//! set = { "run.initial_theta" = 8.0 }  # overrides for this block only (optional)
//! ```

use crate::dem::case::DemCase;
use crate::input::{from_table, read_toml, InputError};
use crate::sweep::SweepPoint;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Base DEM case, relative to the sweep file.
    pub base: PathBuf,
    /// Runs at once (0: one per core).
    #[serde(default)]
    pub threads: usize,
    pub e: Vec<f64>,
    #[serde(default)]
    pub n: Vec<usize>,
    #[serde(default)]
    pub k_star: Vec<f64>,
    #[serde(default)]
    pub set: toml::Table,
    pub block: Vec<Block>,
}

/// φ values shared by some μ values.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Block {
    pub mu: Vec<f64>,
    pub phi: Vec<f64>,
    /// Overrides for this block's runs only, after the file's `[set]` (e.g. a hotter start
    /// and a longer transient for a dilute block).
    #[serde(default)]
    pub set: toml::Table,
}

/// A loaded sweep: the file, its base case and the grid's points.
#[derive(Clone, Debug)]
pub struct Sweep {
    pub path: PathBuf,
    pub base_path: PathBuf,
    pub file: SweepFile,
    pub points: Vec<SweepPoint>,
}

/// The hard-particle limit k* ≥ 10⁴ (closures.md §6; seed 000): softer contacts add an
/// elastic time scale, and the rheology then depends on k* as well as φ, e, μ.
pub const HARD_PARTICLE_K_STAR: f64 = 1e4;

fn range(path: &Path, key: String, value: impl ToString, allowed: &str) -> InputError {
    InputError::Range {
        path: path.to_owned(),
        key,
        value: value.to_string(),
        allowed: allowed.to_owned(),
    }
}

/// Read and validate a sweep file and build its points.
pub fn load_sweep(path: &Path) -> Result<Sweep, InputError> {
    let file: SweepFile = read_toml(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let base_path = dir.join(&file.base);
    let mut base: toml::Table = read_toml(&base_path)?;
    let empty = "empty list: give at least one value";
    if file.e.is_empty() {
        return Err(range(path, "e".into(), "[]", empty));
    }
    if file.block.is_empty() {
        return Err(range(
            path,
            "block".into(),
            "[]",
            "give at least one [[block]] of mu and phi values",
        ));
    }
    for (b, blk) in file.block.iter().enumerate() {
        if blk.mu.is_empty() {
            return Err(range(path, format!("block[{b}].mu"), "[]", empty));
        }
        if blk.phi.is_empty() {
            return Err(range(path, format!("block[{b}].phi"), "[]", empty));
        }
    }
    let mut sets: Vec<String> = Vec::new();
    for (k, v) in &file.set {
        flatten(k, v, &mut sets);
    }
    crate::input::apply_overrides(path, &mut base, &sets)?;
    let base_case: DemCase = from_table(&base_path, base.clone())?;
    base_case.validate(&base_path)?;
    if base_case.contact.restitution.is_none() {
        return Err(range(
            path,
            "e".into(),
            format!("{:?}", file.e),
            &format!(
                "the base case {} gives contact.gamma_n; a sweep over e needs contact.restitution",
                base_path.display()
            ),
        ));
    }
    let ns: Vec<Option<usize>> = if file.n.is_empty() {
        vec![None]
    } else {
        file.n.iter().copied().map(Some).collect()
    };
    let ks: Vec<Option<f64>> = if file.k_star.is_empty() {
        vec![None]
    } else {
        file.k_star.iter().copied().map(Some).collect()
    };
    for (j, &k) in file.k_star.iter().enumerate() {
        crate::input::check_range(
            path,
            &format!("k_star[{j}]"),
            k,
            0.0,
            true,
            f64::INFINITY,
            true,
        )?;
    }
    let mut points = Vec::new();
    for (b, blk) in file.block.iter().enumerate() {
        let mut block_sets = sets.clone();
        for (k, v) in &blk.set {
            flatten(k, v, &mut block_sets);
        }
        for &e in &file.e {
            for &mu in &blk.mu {
                for &phi in &blk.phi {
                    for &n in &ns {
                        for &k in &ks {
                            let mut label = format!("e={e} mu={mu} phi={phi}");
                            let mut over = block_sets.clone();
                            over.push(format!("particles.phi={phi}"));
                            over.push(format!("contact.mu={mu}"));
                            over.push(format!("contact.restitution={e}"));
                            if let Some(n) = n {
                                over.push(format!("particles.n={n}"));
                                label += &format!(" n={n}");
                            }
                            if let Some(k) = k {
                                let (k_n, dt) = stiffness_for(&base_case, k);
                                over.push(format!("contact.k_n={k_n:e}"));
                                over.push(format!("run.dt={dt:e}"));
                                label += &format!(" k*={k:e}");
                            }
                            let point = SweepPoint::new(&base, path, label, over)
                                .map_err(|err| rename_key(err, b))?;
                            points.push(point);
                        }
                    }
                }
            }
        }
    }
    Ok(Sweep {
        path: path.to_owned(),
        base_path,
        file,
        points,
    })
}

/// `[set]` tables as dotted `KEY=VALUE` overrides.
fn flatten(prefix: &str, v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten(&format!("{prefix}.{k}"), v, out);
            }
        }
        other => out.push(format!("{prefix}={other}")),
    }
}

/// The sweep key that set a case key, so that an out-of-range φ names `block[b].phi`.
fn rename_key(err: InputError, block: usize) -> InputError {
    match err {
        InputError::Range {
            path,
            key,
            value,
            allowed,
        } => {
            let key = match key.as_str() {
                "particles.phi" => format!("block[{block}].phi"),
                "contact.mu" => format!("block[{block}].mu"),
                "contact.restitution" => "e".to_owned(),
                "particles.n" => "n".to_owned(),
                "contact.k_n" | "run.dt" => "k_star".to_owned(),
                _ => key,
            };
            InputError::Range {
                path,
                key,
                value,
                allowed,
            }
        }
        other => other,
    }
}

/// k_n for a target k* = k_n d^(Δ−1)/(ρ_s d^D γ̇²) (the summary's definition), and run.dt
/// scaled with the collision time t_c ∝ k_n^(−1/(Δ+1)) so that t_c/dt stays the base case's.
fn stiffness_for(base: &DemCase, k_star: f64) -> (f64, f64) {
    let d = base.mean_diameter();
    let rho = base.particles.density;
    let g = base.rate_scale();
    let ex = base.contact_law().normal.exponent();
    let k_n = k_star * rho * d.powi(base.dimension as i32) * g * g / d.powf(ex - 1.0);
    let dt = base.run.dt * (base.contact.k_n / k_n).powf(1.0 / (ex + 1.0));
    (k_n, dt)
}
