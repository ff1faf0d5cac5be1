//! Calibrated closures (`kind = "calibrated"`, issue 12): the seed-000 stack — Garzó–Dufty
//! with c* = 0 (the seed's F, J notation), the Chialvo–Sundaresan modified g0, an effective
//! restitution in the dissipation and the seed stress-ratio factor δ = η(I)/η_KT,SS — whose
//! parameters are functions of the normal restitution e and the friction μ fitted to
//! granflow's own DEM shear cell (`granflow calibrate fit`).
//!
//! The μ- and e-dependent parameters are tables on the sweep's grid, interpolated by a
//! monotone cubic in μ and linearly in e (two values; [`interp`]): the grid points are where
//! the DEM measured them, and no
//! published functional form spans φ_c(μ) or η_s(μ) from μ = 0 to 1 (Chialvo, Sun &
//! Sundaresan, PRE 85, 021305 (2012), tabulate them). A closure at the material's (e, μ) is a
//! plain [`KineticSpec`] ([`CalibratedSpec::resolve`]), so `--e` and `--mu` move along the
//! fitted dependence, and an (e, μ) outside the calibrated range is an input error, not an
//! extrapolation.

use super::correction::{Correction, FACTOR_RANGE};
use super::dissipation_length::{G_L_RANGE, K_RANGE};
use super::garzo_dufty::{CStar, GdOptions, ViscosityForm};
use super::parameter::{check_all, in_table, Parameter};
use super::radial::RadialModel;
use super::radial::{CS_ALPHA_RANGE, CS_N_RANGE};
use super::restitution::{RestitutionModel, Scope};
use super::restitution::{FIT_A_RANGE, FIT_B_RANGE};
use super::spec::KineticSpec;
use super::stress_ratio::StressRatioModel;
use super::stress_ratio::{BLEND_EXPONENT_RANGE, I0_RANGE, KINETIC_FACTOR_RANGE, RATIO_RANGE};
use super::{dissipation_length::DissipationLength, frictional::FrictionalModel, Material};
use super::{DENSITY_RANGE, DIAMETER_RANGE};
use crate::input::{check_range, compact, Checker, InputError, Interval};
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
    /// The kinetic viscosity of the base theory (GD99 with c* = 0): Navier–Stokes, or the
    /// Grad solution of steady uniform shear flow (the dilute Θ of the DEM).
    #[serde(default, skip_serializing_if = "is_navier_stokes")]
    pub viscosity: ViscosityForm,
    /// Correlation length in the dissipation, L/d = 1 + (G/G_L(e, μ))^k (absent: L = d).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dissipation_length: Option<CalibratedDissipationLength>,
    /// Data-driven factors on Γ, p and τ/p, tables in φ per (e, μ) ([`Correction`]; absent:
    /// none). Calibration, not theory: what the forms above leave, fitted with a smoothness
    /// penalty and checked on left-out points (validation/calibration/README.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correction: Option<CalibratedCorrection>,
    /// Enduring-contact stress added in dense regions, as in any kinetic stack (not fitted:
    /// a case's `closure_overrides.frictional` applies to a calibrated closure as to GD99,
    /// so `granflow compare` runs both on the same case).
    #[serde(default = "no_friction", skip_serializing_if = "is_no_friction")]
    pub frictional: FrictionalModel,
    /// Where the parameters came from (dataset, fit statistics); not read by the closure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationRecord>,
}

fn is_navier_stokes(v: &ViscosityForm) -> bool {
    *v == ViscosityForm::NavierStokes
}
fn no_friction() -> FrictionalModel {
    FrictionalModel::None {}
}
fn is_no_friction(f: &FrictionalModel) -> bool {
    *f == FrictionalModel::None {}
}

/// φ_c admitted: above zero, at most the densest sphere packing 0.7405 (FCC).
pub const PHI_C_RANGE: Interval = Interval::open_closed(0.0, 0.7405);
/// Friction losses f = e − e_eff admitted.
const LOSS_RANGE: Interval = Interval::closed(0.0, 1.0);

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
    /// Exponent n: one value (the seed's form has no e or μ in it), or one per (e, μ).
    pub n: LineValue,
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

/// The stress-ratio correction δ, applied to τ and Γ alike, `[stress_ratio] form = "..."`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CalibratedStressRatio {
    /// The seed's η(I) = η_s(μ) + α2/((I0/I)^1.5 + 1), δ = η(I)/η_KT,SS (closures.md §4).
    Seed {
        /// η_s at each `grid.mu`.
        eta_s: Vec<f64>,
        alpha2: f64,
        i0: f64,
    },
    /// η = η_s(μ)(1 − χ) + χ c_k η_KT,SS, χ = 1/((I0/I)^a + 1)
    /// ([`StressRatioModel::KineticBlend`]); I0, a and c_k at each (`grid.e[i]`, `grid.mu[j]`).
    KineticBlend {
        /// η_s at each `grid.mu` (the yield ratio does not depend on e).
        eta_s: Vec<f64>,
        i0: Vec<Vec<f64>>,
        exponent: Vec<Vec<f64>>,
        kinetic: Vec<Vec<f64>>,
    },
}

impl CalibratedStressRatio {
    /// η_s at each `grid.mu`.
    pub fn eta_s(&self) -> &[f64] {
        match self {
            Self::Seed { eta_s, .. } | Self::KineticBlend { eta_s, .. } => eta_s,
        }
    }
}

/// L/d = 1 + (G/G_L)^k ([`DissipationLength::Correlation`]), G_L at each (e, μ) of the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibratedDissipationLength {
    /// G_L at (`grid.e[i]`, `grid.mu[j]`): `g_l[i][j]`.
    pub g_l: Vec<Vec<f64>>,
    /// Exponent k: shared, or one per (e, μ).
    pub k: LineValue,
}

/// [`Correction::DensityTable`] per (e, μ) line: `dissipation[i][j][k]` is f_Γ at
/// (`grid.e[i]`, `grid.mu[j]`, `phi[k]`), likewise `pressure` (f_p) and `stress_ratio` (f_τ).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibratedCorrection {
    /// The knots in φ, shared by every line (strictly increasing).
    pub phi: Vec<f64>,
    pub dissipation: Vec<Vec<Vec<f64>>>,
    pub pressure: Vec<Vec<Vec<f64>>>,
    pub stress_ratio: Vec<Vec<Vec<f64>>>,
}

impl CalibratedCorrection {
    /// The three tables with their keys.
    fn tables(&self) -> [(&'static str, &Vec<Vec<Vec<f64>>>); 3] {
        [
            ("correction.dissipation", &self.dissipation),
            ("correction.pressure", &self.pressure),
            ("correction.stress_ratio", &self.stress_ratio),
        ]
    }

    /// The correction at (e, μ): each knot's factor bilinear in (e, μ).
    fn at(&self, g: &Grid, e: f64, mu: f64) -> Correction {
        let knots = |t: &[Vec<Vec<f64>>]| -> Vec<f64> {
            (0..self.phi.len())
                .map(|k| {
                    let slice: Vec<Vec<f64>> = t
                        .iter()
                        .map(|row| row.iter().map(|line| line[k]).collect())
                        .collect();
                    interp2(&g.e, &g.mu, &slice, e, mu)
                })
                .collect()
        };
        Correction::DensityTable {
            phi: self.phi.clone(),
            dissipation: knots(&self.dissipation),
            pressure: knots(&self.pressure),
            stress_ratio: knots(&self.stress_ratio),
        }
    }
}

/// A parameter given once for the whole grid, or at each (`grid.e[i]`, `grid.mu[j]`)
/// (`x = 1.5` or `x = [[…], […]]` in the file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum LineValue {
    Shared(f64),
    PerLine(Vec<Vec<f64>>),
}

impl LineValue {
    /// The value at (e, μ) (bilinear between the grid's lines).
    pub fn at(&self, g: &Grid, e: f64, mu: f64) -> f64 {
        match self {
            LineValue::Shared(x) => *x,
            LineValue::PerLine(t) => interp2(&g.e, &g.mu, t, e, mu),
        }
    }

    /// Named slots: `key` for a shared value, `key[i][j]` per line.
    fn push_slots<'a>(
        &'a mut self,
        key: &str,
        bounds: Interval,
        v: &mut Vec<(String, &'a mut f64, Interval)>,
    ) {
        match self {
            LineValue::Shared(x) => v.push((key.into(), x, bounds)),
            LineValue::PerLine(t) => {
                for (i, row) in t.iter_mut().enumerate() {
                    for (j, x) in row.iter_mut().enumerate() {
                        v.push((format!("{key}[{i}][{j}]"), x, bounds));
                    }
                }
            }
        }
    }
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

/// Interpolation of `ys` over increasing `xs` at `x` ∈ [xs₀, xs_last]: the monotone cubic of
/// [`super::pchip::eval_between`] (a single point is a constant, two a straight line). Not
/// linear: between the μ lines the tables curve — φ_c(μ) falls by 0.08 from μ = 0 to 0.1 and
/// by 0.03 from 0.1 to 1, the friction loss peaks near μ = 0.3 — and a μ line left out of the
/// fit is predicted better by the C¹ shape-preserving cubic through its neighbours
/// (validation/calibration/README.md, "Between μ lines"). Exact at the lines either way.
pub fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    super::pchip::eval_between(xs, ys, x)
}

/// Interpolation of `table[i][j]` over (`es[i]`, `mus[j]`): along μ per e, then along e.
fn interp2(es: &[f64], mus: &[f64], table: &[Vec<f64>], e: f64, mu: f64) -> f64 {
    let along_mu: Vec<f64> = table.iter().map(|row| interp(mus, row, mu)).collect();
    interp(es, &along_mu, e)
}

/// Closer to a grid line than this (in e or μ) counts as on it: the material's e and μ are
/// typed by users, the lines are the sweep's decimal values.
const ON_LINE: f64 = 1e-9;

impl CalibratedSpec {
    /// `None` when the material's (e, μ) lies on the grid's lines, where the DEM measured the
    /// parameters; else a one-line note naming the lines it is interpolated between. Between
    /// lines the closure is an interpolation, not a fit: a whole left-out μ line predicted
    /// from its neighbours misses the criterion (validation/calibration/README.md, "Between
    /// μ lines").
    pub fn interpolation_note(&self) -> Option<String> {
        let Material { e, mu, .. } = self.material;
        let off = |axis: &[f64], x: f64, name: &str| {
            if axis.iter().any(|&v| (v - x).abs() <= ON_LINE) {
                return None;
            }
            let k = axis.partition_point(|&v| v < x).clamp(1, axis.len() - 1);
            Some(format!(
                "{name} = {} lies between the calibrated lines {name} = {} and {}",
                compact(x),
                compact(axis[k - 1]),
                compact(axis[k])
            ))
        };
        let parts: Vec<String> = [off(&self.grid.e, e, "e"), off(&self.grid.mu, mu, "μ")]
            .into_iter()
            .flatten()
            .collect();
        (!parts.is_empty()).then(|| {
            format!(
                "{}: the closure there is interpolated between DEM lines, not fitted to DEM data (validation/calibration/README.md, \"Between μ lines\")",
                parts.join(", ")
            )
        })
    }

    /// The closure at `phi` above the densest knot of its correction tables (the densest
    /// DEM state of the calibration, where the factors are held constant) is extrapolated
    /// in φ, towards the g0 pole φ_c(μ), which need not be a jamming point (0.705 at μ = 0:
    /// validation/calibration/README.md, "φ_c(μ) and f(μ)"); `None` inside the tables or
    /// without them.
    pub fn extrapolation_note(&self, phi: f64) -> Option<String> {
        let last = *self.correction.as_ref()?.phi.last()?;
        (phi > last).then(|| {
            format!(
                "φ = {} lies above the densest calibrated state φ = {}: the closure there is extrapolated, not fitted to DEM data",
                compact(phi),
                compact(last)
            )
        })
    }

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
                n: r.n.at(g, e, mu),
                linearise_width: r.linearise_width,
            },
            kinetic: GdOptions {
                c_star: CStar::Zero,
                viscosity: self.viscosity,
                ..GdOptions::default()
            },
            restitution: RestitutionModel::Friction {
                a: loss.0,
                b: loss.1,
                scope: Scope::Dissipation,
            },
            stress_ratio: match &self.stress_ratio {
                CalibratedStressRatio::Seed { eta_s, alpha2, i0 } => StressRatioModel::Seed {
                    eta_s: interp(&g.mu, eta_s, mu),
                    alpha2: *alpha2,
                    i0: *i0,
                },
                CalibratedStressRatio::KineticBlend {
                    eta_s,
                    i0,
                    exponent,
                    kinetic,
                } => StressRatioModel::KineticBlend {
                    eta_s: interp(&g.mu, eta_s, mu),
                    i0: interp2(&g.e, &g.mu, i0, e, mu),
                    exponent: interp2(&g.e, &g.mu, exponent, e, mu),
                    kinetic: interp2(&g.e, &g.mu, kinetic, e, mu),
                },
            },
            dissipation_length: match &self.dissipation_length {
                None => DissipationLength::None {},
                Some(l) => DissipationLength::Correlation {
                    g_l: interp2(&g.e, &g.mu, &l.g_l, e, mu),
                    k: l.k.at(g, e, mu),
                },
            },
            frictional: self.frictional,
            correction: Box::new(
                self.correction
                    .as_ref()
                    .map_or(Correction::None {}, |c| c.at(g, e, mu)),
            ),
        }
    }

    /// The file as TOML (the writer of `granflow calibrate fit`; read back by
    /// [`super::ClosureFile::load`]).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        super::spec::ClosureSpec::Calibrated(Box::new(self.clone())).to_toml()
    }

    /// Every fitted value (and the material's e, μ, d, ρ_s) with a handle to set it and
    /// the interval it admits: the one list behind [`Self::parameters`], [`Self::set`] and
    /// the range checks of [`Self::validate`]. Table entries are named by index,
    /// `radial.alpha[i][j]` at (`grid.e[i]`, `grid.mu[j]`).
    fn slots<'a>(&'a mut self) -> Vec<(String, &'a mut f64, Interval)> {
        let Self {
            material,
            grid,
            radial,
            restitution,
            stress_ratio,
            dissipation_length,
            correction,
            ..
        } = self;
        let span = |axis: &[f64]| match (axis.first(), axis.last()) {
            (Some(&lo), Some(&hi)) => Interval::closed(lo, hi),
            _ => Interval::closed(f64::NAN, f64::NAN),
        };
        let min_phi_c = radial.phi_c.iter().copied().fold(1.0, f64::min);
        let mut v: Vec<(String, &mut f64, Interval)> = vec![
            ("material.e".into(), &mut material.e, span(&grid.e)),
            ("material.mu".into(), &mut material.mu, span(&grid.mu)),
            ("material.d".into(), &mut material.d, DIAMETER_RANGE),
            ("material.rho_s".into(), &mut material.rho_s, DENSITY_RANGE),
        ];
        for (j, x) in radial.phi_c.iter_mut().enumerate() {
            v.push((format!("radial.phi_c[{j}]"), x, PHI_C_RANGE));
        }
        for (i, row) in radial.alpha.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                v.push((format!("radial.alpha[{i}][{j}]"), x, CS_ALPHA_RANGE));
            }
        }
        radial.n.push_slots("radial.n", CS_N_RANGE, &mut v);
        v.push((
            "radial.linearise_width".into(),
            &mut radial.linearise_width,
            Interval::open(0.0, min_phi_c),
        ));
        match restitution {
            CalibratedRestitution::Seed { a, b } => {
                v.push(("restitution.a".into(), a, FIT_A_RANGE));
                v.push(("restitution.b".into(), b, FIT_B_RANGE));
            }
            CalibratedRestitution::Table { loss } => {
                for (i, row) in loss.iter_mut().enumerate() {
                    for (j, x) in row.iter_mut().enumerate() {
                        v.push((format!("restitution.loss[{i}][{j}]"), x, LOSS_RANGE));
                    }
                }
            }
        }
        let table = |v: &mut Vec<(String, &'a mut f64, Interval)>,
                     key: &str,
                     t: &'a mut Vec<Vec<f64>>,
                     bounds: Interval| {
            for (i, row) in t.iter_mut().enumerate() {
                for (j, x) in row.iter_mut().enumerate() {
                    v.push((format!("{key}[{i}][{j}]"), x, bounds));
                }
            }
        };
        match stress_ratio {
            CalibratedStressRatio::Seed { eta_s, alpha2, i0 } => {
                for (j, x) in eta_s.iter_mut().enumerate() {
                    v.push((format!("stress_ratio.eta_s[{j}]"), x, RATIO_RANGE));
                }
                v.push(("stress_ratio.alpha2".into(), alpha2, RATIO_RANGE));
                v.push(("stress_ratio.i0".into(), i0, I0_RANGE));
            }
            CalibratedStressRatio::KineticBlend {
                eta_s,
                i0,
                exponent,
                kinetic,
            } => {
                for (j, x) in eta_s.iter_mut().enumerate() {
                    v.push((format!("stress_ratio.eta_s[{j}]"), x, RATIO_RANGE));
                }
                table(&mut v, "stress_ratio.i0", i0, I0_RANGE);
                table(
                    &mut v,
                    "stress_ratio.exponent",
                    exponent,
                    BLEND_EXPONENT_RANGE,
                );
                table(
                    &mut v,
                    "stress_ratio.kinetic",
                    kinetic,
                    KINETIC_FACTOR_RANGE,
                );
            }
        }
        if let Some(l) = dissipation_length {
            table(&mut v, "dissipation_length.g_l", &mut l.g_l, G_L_RANGE);
            l.k.push_slots("dissipation_length.k", K_RANGE, &mut v);
        }
        if let Some(c) = correction {
            for (key, t) in [
                ("correction.dissipation", &mut c.dissipation),
                ("correction.pressure", &mut c.pressure),
                ("correction.stress_ratio", &mut c.stress_ratio),
            ] {
                for (i, row) in t.iter_mut().enumerate() {
                    for (j, line) in row.iter_mut().enumerate() {
                        for (k, x) in line.iter_mut().enumerate() {
                            v.push((format!("{key}[{i}][{j}][{k}]"), x, FACTOR_RANGE));
                        }
                    }
                }
            }
        }
        v
    }

    /// Every real parameter by name with its value and admissible interval (the fitted
    /// tables entry by entry, then the frictional family's).
    pub fn parameters(&self) -> Vec<Parameter> {
        let mut copy = self.clone();
        let mut p: Vec<Parameter> = copy
            .slots()
            .into_iter()
            .map(|(name, x, bounds)| Parameter::new(name, *x, bounds))
            .collect();
        p.extend(in_table("frictional", self.frictional.parameters()));
        p
    }

    /// Set the parameter `name` (one of [`Self::parameters`] but the frictional family's,
    /// which [`super::spec::ClosureSpec::with_parameter`] reaches) without validating.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), String> {
        self.set_all([(name, value)])
    }

    /// Set several parameters by name, listing the slots once and finding each name by a
    /// hash (the fit sets every free parameter at every evaluation of its residuals).
    pub fn set_all<'n>(
        &mut self,
        values: impl IntoIterator<Item = (&'n str, f64)>,
    ) -> Result<(), String> {
        let (names, mut slots): (Vec<String>, Vec<&mut f64>) =
            self.slots().into_iter().map(|(n, x, _)| (n, x)).unzip();
        let index: std::collections::HashMap<&str, usize> = names
            .iter()
            .enumerate()
            .map(|(k, n)| (n.as_str(), k))
            .collect();
        for (name, value) in values {
            match index.get(name) {
                Some(&k) => *slots[k] = value,
                None => return Err(format!("no calibrated parameter named {name}")),
            }
        }
        Ok(())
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
        let check_mu_list = |key: &str, v: &[f64]| {
            if v.len() != nm {
                return Err(len_err(key, v.len(), nm, "grid.mu"));
            }
            Ok(())
        };
        let check_table = |key: &str, t: &[Vec<f64>]| {
            if t.len() != ne {
                return Err(len_err(key, t.len(), ne, "grid.e"));
            }
            for (i, row) in t.iter().enumerate() {
                if row.len() != nm {
                    return Err(len_err(&format!("{key}[{i}]"), row.len(), nm, "grid.mu"));
                }
            }
            Ok(())
        };
        let r = &self.radial;
        check_mu_list("radial.phi_c", &r.phi_c)?;
        check_table("radial.alpha", &r.alpha)?;
        if let LineValue::PerLine(t) = &r.n {
            check_table("radial.n", t)?;
        }
        if let CalibratedRestitution::Table { loss } = &self.restitution {
            check_table("restitution.loss", loss)?;
            if let Some(i) = loss.iter().position(|row| g.mu[0] == 0.0 && row[0] != 0.0) {
                return Err(err(
                    &format!("restitution.loss[{i}][0]"),
                    compact(loss[i][0]),
                    "0 at grid.mu = 0: frictionless particles have no friction loss, f(e, 0) = 0",
                ));
            }
        }
        check_mu_list("stress_ratio.eta_s", self.stress_ratio.eta_s())?;
        if let CalibratedStressRatio::KineticBlend {
            i0,
            exponent,
            kinetic,
            ..
        } = &self.stress_ratio
        {
            check_table("stress_ratio.i0", i0)?;
            check_table("stress_ratio.exponent", exponent)?;
            check_table("stress_ratio.kinetic", kinetic)?;
        }
        if let Some(l) = &self.dissipation_length {
            check_table("dissipation_length.g_l", &l.g_l)?;
            if let LineValue::PerLine(t) = &l.k {
                check_table("dissipation_length.k", t)?;
            }
        }
        if let Some(c) = &self.correction {
            let nk = c.phi.len();
            for (key, t) in c.tables() {
                if t.len() != ne {
                    return Err(len_err(key, t.len(), ne, "grid.e"));
                }
                for (i, row) in t.iter().enumerate() {
                    if row.len() != nm {
                        return Err(len_err(&format!("{key}[{i}]"), row.len(), nm, "grid.mu"));
                    }
                    if let Some(j) = row.iter().position(|line| line.len() != nk) {
                        let key = format!("{key}[{i}][{j}]");
                        return Err(len_err(&key, row[j].len(), nk, "correction.phi knot"));
                    }
                }
            }
        }
        let m = &self.material;
        for (key, v, axis) in [("material.e", m.e, &g.e), ("material.mu", m.mu, &g.mu)] {
            let (lo, hi) = (axis[0], axis[axis.len() - 1]);
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(err(
                    key,
                    compact(v),
                    &format!("the calibrated range is [{}, {}]", compact(lo), compact(hi)),
                ));
            }
        }
        // Shapes right: every value inside its interval, from the one list.
        check_all(&Checker::new(path, ""), &self.parameters())?;
        // The stack at this (e, μ) must pass its families' own checks too.
        self.resolve().check(&Checker::new(path, ""))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_exact_at_nodes_monotone_between_and_bilinear_on_two_by_two() {
        let (xs, ys) = ([0.0, 0.1, 0.5], [0.64, 0.62, 0.58]);
        assert_eq!(interp(&xs, &ys, 0.1), 0.62);
        assert_eq!(interp(&xs, &ys, 0.5), 0.58);
        // Monotone data stay monotone and inside each interval's values (shape preserving).
        let v: Vec<f64> = (0..=50)
            .map(|k| interp(&xs, &ys, 0.01 * k as f64))
            .collect();
        assert!(v.windows(2).all(|w| w[1] <= w[0]));
        assert!((0.58..=0.62).contains(&interp(&xs, &ys, 0.3)));
        assert_eq!(interp(&[0.7], &[2.0], 0.7), 2.0);
        // Two values per axis (the e axis of the shipped grid): the bilinear interpolant.
        let t = vec![vec![1.0, 2.0], vec![3.0, 4.0]];
        assert!((interp2(&[0.7, 0.9], &[0.0, 1.0], &t, 0.8, 0.5) - 2.5).abs() < 1e-14);
    }
}
