//! Calibrated closures (`kind = "calibrated"`, issue 12): the seed-000 stack — Garzó–Dufty
//! with c* = 0 (the seed's F, J notation), the Chialvo–Sundaresan modified g0, an effective
//! restitution in the dissipation and the seed stress-ratio factor δ = η(I)/η_KT,SS — whose
//! parameters are functions of the normal restitution e and the friction μ fitted to
//! granflow's own DEM shear cell (`granflow calibrate fit`).
//!
//! The μ- and e-dependent parameters are tables on the sweep's grid, interpolated linearly
//! (in μ, and in e for α(e, μ)): the grid points are where the DEM measured them, and no
//! published functional form spans φ_c(μ) or η_s(μ) from μ = 0 to 1 (Chialvo, Sun &
//! Sundaresan, PRE 85, 021305 (2012), tabulate them). A closure at the material's (e, μ) is a
//! plain [`KineticSpec`] ([`CalibratedSpec::resolve`]), so `--e` and `--mu` move along the
//! fitted dependence, and an (e, μ) outside the calibrated range is an input error, not an
//! extrapolation.

use super::garzo_dufty::{CStar, GdOptions};
use super::radial::RadialModel;
use super::restitution::{RestitutionModel, Scope};
use super::spec::KineticSpec;
use super::stress_ratio::StressRatioModel;
use super::{dissipation_length::DissipationLength, frictional::FrictionalModel, Material};
use crate::input::{check_range, Checker, InputError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A calibrated closure file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibratedSpec {
    pub name: String,
    #[serde(default)]
    pub reference: String,
    /// The material the closure is evaluated at (e and μ inside the grid's range).
    pub material: Material,
    /// The (e, μ) points the tables are given on.
    pub grid: Grid,
    pub radial: CalibratedRadial,
    pub restitution: CalibratedRestitution,
    pub stress_ratio: CalibratedStressRatio,
    /// Where the parameters came from (dataset, fit statistics); not read by the closure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationRecord>,
}

/// Table axes: strictly increasing restitutions and friction coefficients.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    pub e: Vec<f64>,
    pub mu: Vec<f64>,
}

/// g0 = g0_CS + α(e, μ) φ²/(φ_c(μ) − φ)^n (closures.md §1), linearised above φ_c − δφ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibratedRadial {
    /// φ_c at each `grid.mu`.
    pub phi_c: Vec<f64>,
    /// α at each (`grid.e[i]`, `grid.mu[j]`): `alpha[i][j]`.
    pub alpha: Vec<Vec<f64>>,
    /// Exponent n (one value: the seed's form has no e or μ in it).
    pub n: f64,
    /// Linearisation width δφ below φ_c (closures.md §1).
    pub linearise_width: f64,
}

/// e_eff(e, μ), used in the dissipation only (seed 000; CS 2013 eq. 26).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CalibratedRestitution {
    /// e_eff = e − a μ exp(−b μ) (the seed's form, fitted a and b).
    Seed { a: f64, b: f64 },
    /// e_eff = e − f(e, μ), the friction loss f tabulated: `loss[i][j]` at
    /// (`grid.e[i]`, `grid.mu[j]`).
    Table { loss: Vec<Vec<f64>> },
}

/// η(I) = η_s(μ) + α2/((I0/I)^1.5 + 1), δ = η(I)/η_KT,SS (closures.md §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibratedStressRatio {
    /// η_s at each `grid.mu`.
    pub eta_s: Vec<f64>,
    pub alpha2: f64,
    pub i0: f64,
}

/// Provenance of a calibrated closure: the dataset and each fit stage's statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationRecord {
    pub program: String,
    pub dataset: String,
    pub dataset_sha256: String,
    pub form: String,
    #[serde(default)]
    pub left_out: usize,
    #[serde(default)]
    pub stage: Vec<StageRecord>,
}

/// One least-squares stage: its points, χ² per degree of freedom and parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageRecord {
    pub name: String,
    pub points: usize,
    pub chi2_per_dof: f64,
    pub iterations: usize,
    pub parameter: Vec<ParameterRecord>,
}

/// A fitted parameter with its standard error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterRecord {
    pub name: String,
    pub value: f64,
    pub stderr: f64,
}

/// Piecewise-linear interpolation of `ys` over increasing `xs` at `x` ∈ [xs₀, xs_last]
/// (a single point is a constant).
pub fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let k = xs
        .partition_point(|&v| v <= x)
        .clamp(1, xs.len().max(2) - 1);
    if xs.len() < 2 {
        return ys[0];
    }
    let t = (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
    ys[k - 1] + t * (ys[k] - ys[k - 1])
}

/// Bilinear interpolation of `table[i][j]` over (`es[i]`, `mus[j]`).
fn interp2(es: &[f64], mus: &[f64], table: &[Vec<f64>], e: f64, mu: f64) -> f64 {
    let along_mu: Vec<f64> = table.iter().map(|row| interp(mus, row, mu)).collect();
    interp(es, &along_mu, e)
}

impl CalibratedSpec {
    /// The ordinary kinetic-theory stack at the material's (e, μ).
    pub fn resolve(&self) -> KineticSpec {
        let Material { e, mu, .. } = self.material;
        let g = &self.grid;
        let r = &self.radial;
        let loss = match &self.restitution {
            CalibratedRestitution::Seed { a, b } => (*a, *b),
            // e − f = e − (f/μ) μ e^0: the table's loss at this (e, μ) as the friction
            // model with b = 0 (f(0) = 0 by construction, see `validate`).
            CalibratedRestitution::Table { loss } => {
                let f = interp2(&g.e, &g.mu, loss, e, mu);
                (if mu > 0.0 { f / mu } else { 0.0 }, 0.0)
            }
        };
        KineticSpec {
            name: self.name.clone(),
            reference: self.reference.clone(),
            material: self.material,
            radial: RadialModel::ChialvoSundaresan {
                alpha: interp2(&g.e, &g.mu, &r.alpha, e, mu),
                phi_c: interp(&g.mu, &r.phi_c, mu),
                n: r.n,
                linearise_width: r.linearise_width,
            },
            kinetic: GdOptions {
                c_star: CStar::Zero,
                ..GdOptions::default()
            },
            restitution: RestitutionModel::Friction {
                a: loss.0,
                b: loss.1,
                scope: Scope::Dissipation,
            },
            stress_ratio: StressRatioModel::Seed {
                eta_s: interp(&g.mu, &self.stress_ratio.eta_s, mu),
                alpha2: self.stress_ratio.alpha2,
                i0: self.stress_ratio.i0,
            },
            dissipation_length: DissipationLength::None {},
            frictional: FrictionalModel::None {},
        }
    }

    /// The file as TOML (the writer of `granflow calibrate fit`; read back by
    /// [`super::ClosureFile::load`]).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        #[derive(Serialize)]
        struct Tagged<'a> {
            kind: &'static str,
            #[serde(flatten)]
            spec: &'a CalibratedSpec,
        }
        toml::to_string(&Tagged {
            kind: "calibrated",
            spec: self,
        })
    }

    /// Check every table and value; errors name the file, the key and the allowed range.
    pub fn validate(&self, path: &Path) -> Result<(), InputError> {
        let inf = f64::INFINITY;
        let g = &self.grid;
        let err = |key: &str, value: String, allowed: &str| InputError::Range {
            path: path.to_owned(),
            key: key.to_owned(),
            value,
            allowed: allowed.to_owned(),
        };
        for (key, axis, lo, lo_open, hi) in [
            ("grid.e", &g.e, 0.0, true, 1.0),
            ("grid.mu", &g.mu, 0.0, false, inf),
        ] {
            if axis.is_empty() {
                return Err(err(key, "[]".into(), "give at least one value"));
            }
            for (k, &v) in axis.iter().enumerate() {
                check_range(path, &format!("{key}[{k}]"), v, lo, lo_open, hi, false)?;
                if k > 0 && v <= axis[k - 1] {
                    return Err(err(key, format!("{axis:?}"), "must be strictly increasing"));
                }
            }
        }
        let (ne, nm) = (g.e.len(), g.mu.len());
        let len_err = |key: &str, found: usize, want: usize, what: &str| {
            err(
                key,
                format!("{found} values"),
                &format!("expected {want} (one per {what})"),
            )
        };
        let check_mu_list = |key: &str, v: &[f64], lo: f64, lo_open: bool, hi: f64| {
            if v.len() != nm {
                return Err(len_err(key, v.len(), nm, "grid.mu"));
            }
            for (j, &x) in v.iter().enumerate() {
                check_range(path, &format!("{key}[{j}]"), x, lo, lo_open, hi, true)?;
            }
            Ok(())
        };
        let check_table = |key: &str, t: &[Vec<f64>], lo: f64, hi: f64| {
            if t.len() != ne {
                return Err(len_err(key, t.len(), ne, "grid.e"));
            }
            for (i, row) in t.iter().enumerate() {
                if row.len() != nm {
                    return Err(len_err(&format!("{key}[{i}]"), row.len(), nm, "grid.mu"));
                }
                for (j, &x) in row.iter().enumerate() {
                    check_range(path, &format!("{key}[{i}][{j}]"), x, lo, false, hi, true)?;
                }
            }
            Ok(())
        };
        let r = &self.radial;
        check_mu_list("radial.phi_c", &r.phi_c, 0.0, true, 1.0)?;
        check_table("radial.alpha", &r.alpha, 0.0, inf)?;
        check_range(path, "radial.n", r.n, 0.0, true, 10.0, true)?;
        let min_phi_c = r.phi_c.iter().copied().fold(1.0, f64::min);
        check_range(
            path,
            "radial.linearise_width",
            r.linearise_width,
            0.0,
            true,
            min_phi_c,
            true,
        )?;
        match &self.restitution {
            CalibratedRestitution::Seed { a, b } => {
                check_range(path, "restitution.a", *a, 0.0, false, inf, true)?;
                check_range(path, "restitution.b", *b, 0.0, false, inf, true)?;
            }
            CalibratedRestitution::Table { loss } => {
                check_table("restitution.loss", loss, 0.0, 1.0)?;
                if g.mu[0] == 0.0 && loss.iter().any(|row| row[0] != 0.0) {
                    return Err(err(
                        "restitution.loss",
                        "non-zero at grid.mu = 0".into(),
                        "frictionless particles have no friction loss: f(e, 0) = 0",
                    ));
                }
            }
        }
        let s = &self.stress_ratio;
        check_mu_list("stress_ratio.eta_s", &s.eta_s, 0.0, false, inf)?;
        check_range(path, "stress_ratio.alpha2", s.alpha2, 0.0, false, inf, true)?;
        check_range(path, "stress_ratio.i0", s.i0, 0.0, true, inf, true)?;
        let m = &self.material;
        let within = |key: &str, v: f64, axis: &[f64]| {
            let (lo, hi) = (axis[0], axis[axis.len() - 1]);
            if v.is_finite() && v >= lo - 1e-12 && v <= hi + 1e-12 {
                Ok(())
            } else {
                Err(err(
                    key,
                    v.to_string(),
                    &format!("the calibrated range is [{lo}, {hi}]"),
                ))
            }
        };
        within("material.e", m.e, &g.e)?;
        within("material.mu", m.mu, &g.mu)?;
        check_range(path, "material.d", m.d, 0.0, true, inf, true)?;
        check_range(path, "material.rho_s", m.rho_s, 0.0, true, inf, true)?;
        // The stack at this (e, μ) must pass its families' own checks too.
        self.resolve().check(&Checker::new(path, ""))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_exact_at_nodes_and_linear_between() {
        let (xs, ys) = ([0.0, 0.1, 0.5], [0.64, 0.62, 0.58]);
        assert_eq!(interp(&xs, &ys, 0.1), 0.62);
        assert_eq!(interp(&xs, &ys, 0.5), 0.58);
        assert!((interp(&xs, &ys, 0.3) - 0.60).abs() < 1e-15);
        assert_eq!(interp(&[0.7], &[2.0], 0.7), 2.0);
        let t = vec![vec![1.0, 2.0], vec![3.0, 4.0]];
        assert!((interp2(&[0.7, 0.9], &[0.0, 1.0], &t, 0.8, 0.5) - 2.5).abs() < 1e-14);
    }
}
