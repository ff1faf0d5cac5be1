//! The fit of the calibrated closure to a DEM dataset (closures.md §1, §3, §4, §6), in
//! weighted least-squares stages, each using only what the previous ones fixed:
//!
//! 1. **g0** from the DEM pressure: g0_p = (p/(ρ_s φ Θ) − 1)/(2(1 + e)φ) against
//!    g0_CS + α(e, μ) φ²/(φ_c(μ) − φ)^n (linearised above φ_c − δφ as the closure is);
//!    parameters φ_c per μ, α per (e, μ), n shared or per (e, μ) (`radial.n_per_line`).
//! 2. **e_eff** from the dilute temperature: with J of the fitted g0 (or of the frictionless
//!    DEM run) e_eff = √(1 − 2J(γ̇d)²/(15Θ)) per dilute point, then the seed form
//!    e − a μ e^(−bμ) (a, b shared) or a table of the loss f(e, μ) (weighted means; f(e, 0) = 0).
//! 3. **Correlation length** (`[dissipation_length] form = "correlation"`): Θ* of every point
//!    against Θ*_KT(φ) (1 + (G/G_L)^k), G_L per (e, μ), k shared or per line; with
//!    `refit_restitution` the friction loss of stage 2 is refitted here on every φ.
//! 4. **δ** from τ/p against I: the seed's η(I) = η_s(μ) + α2/((I0/I)^1.5 + 1) (α2, I0
//!    shared), or the kinetic blend η_s(μ)(1 − χ) + χ c_k η_KT,SS with I0, a, c_k per (e, μ).
//!    δ1 = δ2 keeps the temperature of stages 1–3, so the stages do not feed back.
//! 5. **Correction tables** (`[correction] form = "density-table"`, data-driven): per (e, μ)
//!    line, smooth tables in φ of the factors f_Γ, f_p, f_τ on what stages 1–4 predict, each
//!    a penalised least-squares fit of its knot values ([`super::smooth`], Gauss–Newton) to the ratio DEM/closure of
//!    that point, in this order: f_Γ from Θ* (Θ ∝ 1/f_Γ), then f_p from p* at the corrected
//!    Θ, then f_τ from τ/p at the corrected I (f_p moves I, f_τ keeps Θ and p).
//!
//! The base theory is GD99 with c* = 0 and, with `[kinetic] viscosity = "grad-usf"`, the
//! Grad kinetic viscosity of steady uniform shear. Weights are the DEM error bars; the
//! parameters' standard errors come from the Jacobian ([`super::lm`]).

use super::data::DemMeasurement;
use super::lm::{fit, Domain, Fit, FitError};
use super::smooth::{fit_table, Datum, SmoothError};
use crate::closures::calibrated::{
    CalibratedCorrection, CalibratedDissipationLength, CalibratedRadial, CalibratedRestitution,
    CalibratedSpec, CalibratedStressRatio, CalibrationRecord, Grid, LineValue, ParameterRecord,
    StageRecord, PHI_C_RANGE,
};
use crate::closures::frictional::FrictionalModel;
use crate::closures::garzo_dufty::ViscosityForm;
use crate::closures::kinetic_stack::KineticStack;
use crate::closures::parameter::Parameter;
use crate::closures::radial::CS_N_RANGE;
use crate::closures::restitution::{effective_from_dilute_temperature, RestitutionModel};
use crate::closures::stress_ratio::StressRatioModel;
use crate::closures::stress_ratio::{kinetic_blend_eta, seed_eta};
use crate::closures::Material;
use crate::input::{check_range, from_table, read_toml, InputError};
use serde::Deserialize;
use std::path::Path;

/// What to fit and from where: the form file (`--form FORM.toml`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitForm {
    pub name: String,
    #[serde(default)]
    pub reference: String,
    #[serde(default)]
    pub restitution: RestitutionForm,
    #[serde(default)]
    pub radial: RadialForm,
    #[serde(default)]
    pub stress_ratio: StressRatioForm,
    #[serde(default)]
    pub kinetic: KineticForm,
    #[serde(default)]
    pub dissipation_length: DissipationLengthForm,
    #[serde(default)]
    pub correction: CorrectionForm,
    #[serde(default)]
    pub data: DataSelection,
}

/// Which correction tables to fit (`[correction] form = "..."`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CorrectionShape {
    /// No correction: the closure is the forms of stages 1–4.
    #[default]
    None,
    /// Factors on Γ, p and τ/p tabulated in φ per (e, μ) (stage 5).
    DensityTable,
}

/// Stage 5 options: the data-driven correction tables.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CorrectionForm {
    pub form: CorrectionShape,
    /// The knots in φ (strictly increasing), shared by every line.
    pub phi: Vec<f64>,
    /// Weight s of the roughness penalty s² Σ (f″)² against χ² ([`super::smooth`]).
    pub smoothness: f64,
}

/// The base theory's options (`[kinetic]`).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KineticForm {
    /// "navier-stokes" (GD99) or "grad-usf" (the Grad solution of steady uniform shear).
    pub viscosity: ViscosityForm,
}

/// Which dissipation length to fit (`[dissipation_length] form = "..."`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DissipationShape {
    /// L = d: the temperature is the base theory's.
    #[default]
    None,
    /// L/d = 1 + (G/G_L(e, μ))^k, fitted to Θ* after e_eff (stage 3).
    Correlation,
}

/// Stage 3 options: the correlation length in the dissipation.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DissipationLengthForm {
    pub form: DissipationShape,
    /// Starting G_L and k.
    pub g_l: f64,
    pub k: f64,
    /// One k per (e, μ) line instead of one shared k.
    pub k_per_line: bool,
    /// Refit the friction loss of e_eff together with L on Θ* of every φ (stage 3), not
    /// on the dilute points alone (stage 2 then gives the starting values): the DEM's
    /// frictional Θ*/Θ*(μ = 0) is not constant in the dilute range (README.md).
    pub refit_restitution: bool,
}

impl Default for DissipationLengthForm {
    fn default() -> Self {
        Self {
            form: DissipationShape::None,
            // Order of the DEM's: L = 2d near G = 20, Θ/Θ_KT − 1 ∝ G^1.5 (README).
            g_l: 20.0,
            k: 1.5,
            k_per_line: false,
            refit_restitution: false,
        }
    }
}

/// Which stress-ratio correction to fit (`[stress_ratio] form = "..."`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StressRatioShape {
    /// The seed's η(I) = η_s(μ) + α2/((I0/I)^1.5 + 1).
    #[default]
    Seed,
    /// η_s(μ)(1 − χ) + χ c_k η_KT,SS, χ = 1/((I0/I)^a + 1), I0, a, c_k per (e, μ).
    KineticBlend,
}

/// Stage 2 options.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RestitutionForm {
    /// "seed" (e − a μ e^(−bμ)) or "table".
    pub form: String,
    /// Points with φ ≤ this are dilute (the e_eff inversion is exact for the closure at any
    /// φ, but e_eff is a property of binary collisions: keep it dilute).
    pub dilute_phi_max: f64,
    /// Where J of e_eff = √(1 − 2J(γ̇d)²/(15Θ)) comes from: "theory" (the fitted g0's
    /// kinetic theory at the normal e, closures.md §4) or "frictionless-dem" (the μ = 0 DEM
    /// run at the same e and φ, J = (15/2)(1 − e²)Θ*(μ = 0), so that e_eff(e, 0) = e exactly:
    /// measured, GD99 is 48 % above the DEM's Θ* at φ = 0.05, e = 0.7, which the theory
    /// reference would read as friction; validation/calibration/README.md).
    pub j_from: String,
    /// Starting values of the seed form (seed 000: 1.5, 3).
    pub a: f64,
    pub b: f64,
}

/// Stage 1 options.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RadialForm {
    /// Starting (or fixed) exponent n (published 3/2).
    pub n: f64,
    pub fit_n: bool,
    /// One n per (e, μ) line instead of one shared n (the DEM's g0 fits give n from 1.4
    /// to 4.8 line by line: validation/calibration/README.md).
    pub n_per_line: bool,
    /// Starting α (0.58 published, μ = 0).
    pub alpha: f64,
    /// δφ of the linearisation (closures.md §1).
    pub linearise_width: f64,
    /// Points with φ below this do not enter the g0 fit (their g0_p carries little
    /// information and a large relative error).
    pub phi_min: f64,
}

/// Stage 3 options.
#[derive(Clone, Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StressRatioForm {
    pub form: StressRatioShape,
    pub eta_s: f64,
    pub alpha2: f64,
    pub i0: f64,
    /// Starting exponent a and kinetic factor c_k of the kinetic blend.
    pub exponent: f64,
    pub kinetic: f64,
    /// Points with φ below this do not enter the τ/p fit.
    pub phi_min: f64,
    /// Parameters of this stage kept at the form's values instead of fitted, by name
    /// (`"alpha2"`, `"i0"` for the seed δ; `"eta_s"`, `"i0"`, `"exponent"`, `"kinetic"` for
    /// the blend): for a sweep too small to determine them all (the seed's shared α2 and I0
    /// against a handful of dilute points run to a bound and make JᵀJ singular).
    pub hold: Vec<String>,
}

/// Which points enter the fit.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataSelection {
    /// Drop the points the sweep flagged as not steady.
    #[serde(default)]
    pub steady_only: bool,
    /// Keep them, with the error bars of Θ* and p* widened by their measured drift:
    /// σ² → σ² + (drift·x)², the bias a linear transient leaves in the window's mean at
    /// most. g0_p and τ/p are ratios of quantities that drift together and keep theirs.
    #[serde(default)]
    pub inflate_unsteady: bool,
    /// (φ, μ, e) of points kept out of the fit (cross-validation: predict them).
    #[serde(default)]
    pub leave_out: Vec<[f64; 3]>,
    /// Every point at these φ kept out (on every line): the tables must carry them from
    /// the neighbouring φ.
    #[serde(default)]
    pub leave_out_phi: Vec<f64>,
    /// Every point at these μ kept out (a whole μ column, every e): the grid then lacks that
    /// μ, and the closure predicts it by its interpolation between the neighbouring μ.
    #[serde(default)]
    pub leave_out_mu: Vec<f64>,
    /// A line (e, μ) enters the fit with at least this many points at φ ≥ `dense_phi`.
    #[serde(default = "default_min_dense_points")]
    pub min_dense_points: usize,
    #[serde(default = "default_dense_phi")]
    pub dense_phi: f64,
}

fn default_min_dense_points() -> usize {
    MIN_DENSE_POINTS
}
fn default_dense_phi() -> f64 {
    DENSE_PHI
}

impl Default for DataSelection {
    fn default() -> Self {
        Self {
            steady_only: false,
            inflate_unsteady: false,
            leave_out: Vec::new(),
            leave_out_phi: Vec::new(),
            leave_out_mu: Vec::new(),
            min_dense_points: MIN_DENSE_POINTS,
            dense_phi: DENSE_PHI,
        }
    }
}
impl Default for RestitutionForm {
    fn default() -> Self {
        Self {
            form: "seed".into(),
            dilute_phi_max: 0.1,
            j_from: "theory".into(),
            // Seed 000's fit f(μ) = 1.5 μ e^(−3μ).
            a: 1.5,
            b: 3.0,
        }
    }
}
impl Default for RadialForm {
    fn default() -> Self {
        Self {
            // Published implementations: n = 3/2, α = 0.58 (closures.md §1).
            n: 1.5,
            fit_n: true,
            n_per_line: false,
            alpha: 0.58,
            linearise_width: crate::closures::radial::DEFAULT_LINEARISE_WIDTH,
            phi_min: 0.0,
        }
    }
}
impl Default for StressRatioForm {
    fn default() -> Self {
        Self {
            // Order of the yield ratio of frictional spheres; CS 2013 Table 2 α = 0.36, I0 = 0.2.
            form: StressRatioShape::Seed,
            eta_s: 0.3,
            alpha2: 0.36,
            i0: 0.2,
            // The seed's exponent; c_k = 1 is the theory's own kinetic τ/p.
            exponent: 1.5,
            kinetic: 1.0,
            phi_min: 0.0,
            hold: Vec::new(),
        }
    }
}

/// A form file may start from another: `extends = "BASE.toml"` (relative to it) takes every
/// key of the base and puts this file's on top, tables merged key by key (the
/// cross-validation forms are the shipped form plus what they leave out, so the two cannot
/// drift apart). Chains are followed up to [`MAX_EXTENDS`] files.
const MAX_EXTENDS: usize = 4;

fn read_form_table(path: &Path, depth: usize) -> Result<toml::Table, InputError> {
    let mut table: toml::Table = read_toml(path)?;
    let Some(base) = table.remove("extends") else {
        return Ok(table);
    };
    let c = crate::input::Checker::new(path, "");
    let Some(name) = base.as_str() else {
        return Err(c.error(
            "extends",
            &base.to_string(),
            "a form file's path (a string)",
        ));
    };
    if depth >= MAX_EXTENDS {
        return Err(c.error(
            "extends",
            name,
            format!("at most {MAX_EXTENDS} form files in a chain"),
        ));
    }
    let base_path = path.parent().unwrap_or(Path::new("")).join(name);
    let mut merged = read_form_table(&base_path, depth + 1)?;
    merge(&mut merged, table);
    Ok(merged)
}

/// `top`'s keys over `base`'s: tables merged recursively, anything else replaced.
fn merge(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => merge(b, t),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// Read and validate a form file.
pub fn load_form(path: &Path) -> Result<FitForm, InputError> {
    let f: FitForm = from_table(path, read_form_table(path, 0)?)?;
    if f.restitution.form != "seed" && f.restitution.form != "table" {
        return Err(InputError::Range {
            path: path.to_owned(),
            key: "restitution.form".into(),
            value: f.restitution.form.clone(),
            allowed: "expected \"seed\" or \"table\"".into(),
        });
    }
    let inf = f64::INFINITY;
    check_range(
        path,
        "restitution.dilute_phi_max",
        f.restitution.dilute_phi_max,
        0.0,
        true,
        1.0,
        true,
    )?;
    check_range(path, "restitution.a", f.restitution.a, 0.0, true, inf, true)?;
    check_range(path, "restitution.b", f.restitution.b, 0.0, true, inf, true)?;
    check_range(
        path,
        "radial.n",
        f.radial.n,
        CS_N_RANGE.lo,
        true,
        CS_N_RANGE.hi,
        true,
    )?;
    check_range(path, "radial.alpha", f.radial.alpha, 0.0, true, inf, true)?;
    check_range(
        path,
        "radial.linearise_width",
        f.radial.linearise_width,
        0.0,
        true,
        0.1,
        true,
    )?;
    check_range(
        path,
        "radial.phi_min",
        f.radial.phi_min,
        0.0,
        false,
        1.0,
        true,
    )?;
    check_range(
        path,
        "stress_ratio.eta_s",
        f.stress_ratio.eta_s,
        0.0,
        true,
        inf,
        true,
    )?;
    check_range(
        path,
        "stress_ratio.alpha2",
        f.stress_ratio.alpha2,
        0.0,
        true,
        inf,
        true,
    )?;
    check_range(
        path,
        "stress_ratio.i0",
        f.stress_ratio.i0,
        0.0,
        true,
        inf,
        true,
    )?;
    check_range(
        path,
        "data.dense_phi",
        f.data.dense_phi,
        0.0,
        true,
        1.0,
        true,
    )?;
    check_range(
        path,
        "stress_ratio.phi_min",
        f.stress_ratio.phi_min,
        0.0,
        false,
        1.0,
        true,
    )?;
    let holdable: &[&str] = match f.stress_ratio.form {
        StressRatioShape::Seed => &["eta_s", "alpha2", "i0"],
        StressRatioShape::KineticBlend => &["eta_s", "i0", "exponent", "kinetic"],
    };
    for (k, name) in f.stress_ratio.hold.iter().enumerate() {
        if !holdable.contains(&name.as_str()) {
            return Err(InputError::Range {
                path: path.to_owned(),
                key: format!("stress_ratio.hold[{k}]"),
                value: format!("{name:?}"),
                allowed: format!("a parameter of this form: {}", holdable.join(", ")),
            });
        }
    }
    if f.correction.form == CorrectionShape::DensityTable {
        let c = crate::input::Checker::new(path, "correction");
        crate::closures::correction::check_knots(&f.correction.phi, &c)?;
        check_range(
            path,
            "correction.smoothness",
            f.correction.smoothness,
            0.0,
            false,
            inf,
            true,
        )?;
    }
    Ok(f)
}

/// Why a calibration failed.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error(transparent)]
    Fit(#[from] FitError),
    #[error("{0}")]
    Data(String),
    #[error("correction table {what}: {source}")]
    Table { what: String, source: SmoothError },
}

/// The fitted closure and the points that were left out.
#[derive(Clone, Debug)]
pub struct Calibration {
    pub spec: CalibratedSpec,
    pub left_out: Vec<DemMeasurement>,
    /// Points outside the (e, μ) grid the dataset determines (lines without
    /// `data.min_dense_points` points at φ ≥ `data.dense_phi`): not fitted, not predicted.
    pub not_covered: Vec<DemMeasurement>,
    /// Why each μ (or e) of the dataset outside the grid is outside it, one line each.
    pub gaps: Vec<String>,
}

/// By default a line of the sweep enters the fit with at least this many points at
/// φ ≥ [`DENSE_PHI`]: three fix φ_c, α and (shared) n of the modified g0 on that line.
pub const MIN_DENSE_POINTS: usize = 3;
/// Where the Chialvo–Sundaresan term of g0 dominates the Carnahan–Starling one (α = 0.58,
/// φ_c = 0.636: half of g0 at φ = 0.5).
pub const DENSE_PHI: f64 = 0.5;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

/// Sorted distinct values.
fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| close(*a, *b));
    v
}

/// Fit a calibrated closure to `data` (the dataset at `dataset`, of hash `sha256`).
pub fn calibrate(
    data: &[DemMeasurement],
    form: &FitForm,
    dataset: &str,
    sha256: &str,
) -> Result<Calibration, CalibrationError> {
    let left = |m: &DemMeasurement| {
        let d = &form.data;
        d.leave_out
            .iter()
            .any(|p| close(p[0], m.phi.mean) && close(p[1], m.mu) && close(p[2], m.e))
            || d.leave_out_phi.iter().any(|&phi| close(phi, m.phi.mean))
            || d.leave_out_mu.iter().any(|&mu| close(mu, m.mu))
    };
    let widen = |m: &DemMeasurement| {
        let mut m = m.clone();
        if !m.steady && form.data.inflate_unsteady {
            let d = m.theta_drift.mean.abs();
            for x in [&mut m.theta_star, &mut m.p_star] {
                x.err = x.err.hypot(d * x.mean);
            }
        }
        m
    };
    let (left_out, candidates): (Vec<DemMeasurement>, Vec<DemMeasurement>) = data
        .iter()
        .filter(|m| m.steady || !form.data.steady_only)
        .map(widen)
        .partition(left);
    // The closure covers the (e, μ) grid whose every line has its dense points: φ_c(μ) and
    // α(e, μ) come from the rise of g0 towards jamming, which a line of dilute points alone
    // (a sweep in progress) leaves undetermined.
    let dense = |e: f64, mu: f64| {
        candidates
            .iter()
            .filter(|m| close(m.e, e) && close(m.mu, mu) && m.phi.mean >= form.data.dense_phi)
            .count()
            >= form.data.min_dense_points
    };
    let all_es = distinct(candidates.iter().map(|m| m.e));
    let all_mus = distinct(candidates.iter().map(|m| m.mu));
    let mus: Vec<f64> = all_mus
        .iter()
        .copied()
        .filter(|&mu| all_es.iter().all(|&e| dense(e, mu)))
        .collect();
    let es: Vec<f64> = all_es
        .iter()
        .copied()
        .filter(|&e| !mus.is_empty() && mus.iter().all(|&mu| dense(e, mu)))
        .collect();
    if es.is_empty() {
        return Err(CalibrationError::Data(format!(
            "{dataset}: no μ has {} points at φ ≥ {} at every e (data.min_dense_points, data.dense_phi): nothing determines φ_c(μ)",
            form.data.min_dense_points, form.data.dense_phi
        )));
    }
    // The tables are a full e × μ rectangle: a μ whose line is short at one e is left out
    // at every e (the e = 0.7, μ = 0.5 line of the calib3 session, complete, waited for
    // e = 0.9). Say so, line by line.
    let dense_count = |e: f64, mu: f64| {
        candidates
            .iter()
            .filter(|m| close(m.e, e) && close(m.mu, mu) && m.phi.mean >= form.data.dense_phi)
            .count()
    };
    let gaps: Vec<String> = all_mus
        .iter()
        .filter(|&&mu| !mus.iter().any(|&m| close(m, mu)))
        .map(|&mu| {
            let short: Vec<String> = all_es
                .iter()
                .filter(|&&e| !dense(e, mu))
                .map(|&e| format!("e = {e} has {}", dense_count(e, mu)))
                .collect();
            format!(
                "μ = {mu} left out at every e: {} point(s) at φ ≥ {}, {} needed on each line of a full e × μ grid",
                short.join(", "),
                form.data.dense_phi,
                form.data.min_dense_points
            )
        })
        .collect();
    let (used, not_covered): (Vec<DemMeasurement>, Vec<DemMeasurement>) = candidates
        .into_iter()
        .partition(|m| es.iter().any(|&e| close(e, m.e)) && mus.iter().any(|&mu| close(mu, m.mu)));
    let (ne, nm) = (es.len(), mus.len());
    let mut stages = Vec::new();
    let g0_pts: Vec<&DemMeasurement> = used
        .iter()
        .filter(|m| m.phi.mean >= form.radial.phi_min && m.g0_pressure.err > 0.0)
        .collect();
    // φ_c of each μ above every point of that μ (a point may sit in the linearised band).
    let phi_c_floor: Vec<f64> = mus
        .iter()
        .map(|&mu| {
            g0_pts
                .iter()
                .filter(|m| close(m.mu, mu))
                .map(|m| m.phi.mean)
                .fold(0.0, f64::max)
                + 0.002
        })
        .collect();
    // The closure with the starting values: the fit reads its free parameters, their names
    // and bounds from it (`CalibratedSpec::parameters`) and writes the fitted values back
    // by name (`CalibratedSpec::set`).
    let mut spec = CalibratedSpec {
        name: form.name.clone(),
        reference: form.reference.clone(),
        material: Material::scaled(es[0], mus[0]),
        grid: Grid {
            e: es.clone(),
            mu: mus.clone(),
        },
        radial: CalibratedRadial {
            phi_c: phi_c_floor
                .iter()
                .map(|&lo| (lo + 0.03).min(0.5 * (lo + PHI_C_RANGE.hi)))
                .collect(),
            alpha: vec![vec![form.radial.alpha; nm]; ne],
            n: per_line(form.radial.n, form.radial.n_per_line, ne, nm),
            linearise_width: form.radial.linearise_width,
        },
        restitution: if form.restitution.form == "table" {
            CalibratedRestitution::Table {
                loss: vec![vec![0.0; nm]; ne],
            }
        } else {
            CalibratedRestitution::Seed {
                a: form.restitution.a,
                b: form.restitution.b,
            }
        },
        stress_ratio: match form.stress_ratio.form {
            StressRatioShape::Seed => CalibratedStressRatio::Seed {
                eta_s: vec![form.stress_ratio.eta_s; nm],
                alpha2: form.stress_ratio.alpha2,
                i0: form.stress_ratio.i0,
            },
            StressRatioShape::KineticBlend => CalibratedStressRatio::KineticBlend {
                eta_s: vec![form.stress_ratio.eta_s; nm],
                i0: vec![vec![form.stress_ratio.i0; nm]; ne],
                exponent: vec![vec![form.stress_ratio.exponent; nm]; ne],
                kinetic: vec![vec![form.stress_ratio.kinetic; nm]; ne],
            },
        },
        viscosity: form.kinetic.viscosity,
        dissipation_length: match form.dissipation_length.form {
            DissipationShape::None => None,
            DissipationShape::Correlation => Some(CalibratedDissipationLength {
                g_l: vec![vec![form.dissipation_length.g_l; nm]; ne],
                k: per_line(
                    form.dissipation_length.k,
                    form.dissipation_length.k_per_line,
                    ne,
                    nm,
                ),
            }),
        },
        // Stage 5 adds the correction tables (stages 1–4 fit the closure without them).
        correction: None,
        frictional: FrictionalModel::None {},
        calibration: None,
    };
    // The closure at a point's (e, μ), with the values `p` of the free parameters `free`.
    let at = |spec: &CalibratedSpec, free: &[Parameter], p: &[f64], e: f64, mu: f64| {
        let mut s = spec.clone();
        s.set_all(free.iter().map(|q| q.name.as_str()).zip(p.iter().copied()))
            .expect("a free parameter is one of the spec's");
        s.material.e = e;
        s.material.mu = mu;
        s.resolve()
    };

    // Stage 1: g0 from the DEM pressure.
    let free = free_parameters(&spec, |n| {
        n.starts_with("radial.phi_c[")
            || n.starts_with("radial.alpha[")
            || (form.radial.fit_n && (n == "radial.n" || n.starts_with("radial.n[")))
    });
    let domains: Vec<Domain> = free
        .iter()
        .map(|q| match q.name.strip_prefix("radial.phi_c[") {
            Some(j) => {
                let j: usize = j.trim_end_matches(']').parse().expect("an index");
                Domain::Between(phi_c_floor[j], q.bounds.hi)
            }
            None => Domain::within(q.bounds),
        })
        .collect();
    let base = spec.clone();
    let g0_res = |p: &[f64]| -> Vec<f64> {
        g0_pts
            .iter()
            .map(|m| {
                let g = at(&base, &free, p, m.e, m.mu).radial.g0(m.phi.mean);
                (g - m.g0_pressure.mean) / m.g0_pressure.err
            })
            .collect()
    };
    let g0_fit = fit_stage(
        &mut spec,
        "g0",
        "g0 from the DEM pressure",
        g0_res,
        &free,
        &domains,
    )?;
    stages.push(g0_fit);

    // Stage 2: e_eff from the dilute temperature.
    let inversions: Vec<(f64, f64, f64, f64)> = used
        .iter()
        .filter(|m| m.phi.mean <= form.restitution.dilute_phi_max)
        // Against the frictionless runs themselves the inversion is e_eff = e by construction.
        .filter(|m| m.mu > 0.0 || form.restitution.j_from == "theory")
        .filter_map(|m| {
            let stack = KineticStack {
                material: Material::scaled(m.e, m.mu),
                radial: at(&spec, &[], &[], m.e, m.mu).radial,
                restitution: RestitutionModel::Constant {},
                ..seed_stack()
            };
            // J from the steady Θ* = 2J/(15(1 − e²)) of the reference (closures.md §3):
            // the base theory, or the frictionless DEM run at this (e, φ).
            let reference = if form.restitution.j_from == "frictionless-dem" {
                let r = used
                    .iter()
                    .find(|r| r.mu == 0.0 && close(r.e, m.e) && close(r.phi.mean, m.phi.mean))?;
                (r.theta_star.mean, r.theta_star.err)
            } else {
                (stack.base_simple_shear(m.phi.mean).0, 0.0)
            };
            let j_jb = 7.5 * (1.0 - m.e * m.e) * reference.0;
            let t = m.theta_star.mean;
            let e_eff = effective_from_dilute_temperature(j_jb, t)?;
            // x = 2J/(15Θ) = 1 − e_eff², σ_e = σ_x/(2 e_eff).
            let x = 1.0 - e_eff * e_eff;
            let sx =
                x * ((reference.1 / reference.0).powi(2) + (m.theta_star.err / t).powi(2)).sqrt();
            let sigma = sx / (2.0 * e_eff.max(1e-3));
            Some((m.e, m.mu, e_eff, sigma))
        })
        .collect();
    if !mus.iter().any(|&mu| mu > 0.0) {
        // Frictionless runs only (a sweep in progress): e_eff(e, 0) = e whatever the loss,
        // so there is nothing to fit, and the closure's μ range is [0, 0]. The loss is
        // written as zero and the record says it was not determined.
        for q in free_parameters(&spec, |n| n.starts_with("restitution.")) {
            spec.set(&q.name, 0.0).expect("a restitution parameter");
        }
        stages.push(StageRecord {
            name: "e_eff: not determined (μ = 0 only, where e_eff = e)".into(),
            points: 0,
            chi2_per_dof: 0.0,
            iterations: 0,
            parameter: Vec::new(),
        });
    } else if form.restitution.form == "table" {
        let mut params = Vec::new();
        for (i, &e) in es.iter().enumerate() {
            for (j, &mu) in mus.iter().enumerate().filter(|(_, &mu)| mu > 0.0) {
                let pts: Vec<_> = inversions
                    .iter()
                    .filter(|p| close(p.0, e) && close(p.1, mu))
                    .collect();
                if pts.is_empty() {
                    return Err(CalibrationError::Data(format!(
                        "{dataset}: e_eff table: no dilute point (φ ≤ {}) at e = {e}, μ = {mu} whose Θ* inverts (Θ* above the e_eff = 0 value)",
                        form.restitution.dilute_phi_max
                    )));
                }
                // Weighted mean (the least-squares solution of a constant), clipped to the
                // admitted losses: friction does not reduce dissipation.
                let w: f64 = pts.iter().map(|p| p.3.powi(-2)).sum();
                let mean = pts.iter().map(|p| (e - p.2) * p.3.powi(-2)).sum::<f64>() / w;
                let name = format!("restitution.loss[{i}][{j}]");
                let value = mean.clamp(0.0, 1.0 - 1e-9);
                spec.set(&name, value).expect("a loss table entry");
                params.push(ParameterRecord {
                    name,
                    value,
                    stderr: w.powf(-0.5),
                });
            }
        }
        stages.push(StageRecord {
            name: "e_eff table from the dilute temperature".into(),
            points: inversions.len(),
            chi2_per_dof: 0.0,
            iterations: 0,
            parameter: params,
        });
    } else {
        // One friction coefficient fixes a μ e^(−bμ) at that μ only: a and b are then not
        // both determined, so b stays at the form's value (seed 000: 3) and a is fitted.
        let frictional_mus = distinct(inversions.iter().map(|p| p.1).filter(|&mu| mu > 0.0)).len();
        let free = free_parameters(&spec, |n| {
            n == "restitution.a" || (n == "restitution.b" && frictional_mus >= 2)
        });
        let domains: Vec<Domain> = free.iter().map(|q| Domain::within(q.bounds)).collect();
        let base = spec.clone();
        let res = |p: &[f64]| -> Vec<f64> {
            inversions
                .iter()
                .map(|&(e, mu, e_eff, s)| {
                    let model = at(&base, &free, p, e, mu).restitution.effective(e, mu);
                    (model - e_eff) / s
                })
                .collect()
        };
        let st = fit_stage(
            &mut spec,
            "e_eff",
            "e_eff from the dilute temperature",
            res,
            &free,
            &domains,
        )?;
        stages.push(st);
    }

    // Stage 3: the correlation length from Θ*. L/d depends on G alone, so the steady
    // temperature is the base theory's times L/d (Γ ∝ 1/L, closures.md §3).
    if form.dissipation_length.form == DissipationShape::Correlation {
        let pts: Vec<&DemMeasurement> = used.iter().filter(|m| m.theta_star.err > 0.0).collect();
        // Loss entries at μ = 0 stay zero (frictionless grains lose nothing to friction).
        let frictionless: Vec<String> = (0..ne)
            .map(|i| format!("restitution.loss[{i}][0]"))
            .collect();
        let refit = form.dissipation_length.refit_restitution;
        let free = free_parameters(&spec, |n| {
            n.starts_with("dissipation_length.")
                || (refit
                    && n.starts_with("restitution.")
                    && !(mus[0] == 0.0 && frictionless.iter().any(|f| f == n)))
        });
        let domains: Vec<Domain> = free.iter().map(|q| Domain::within(q.bounds)).collect();
        let base = spec.clone();
        let res = |p: &[f64]| -> Vec<f64> {
            pts.iter()
                .map(|m| {
                    let k = at(&base, &free, p, m.e, m.mu);
                    let phi = m.phi.mean;
                    let l = k
                        .dissipation_length
                        .ratio(phi * k.radial.g0(phi), 1.0, 1.0, 1.0);
                    let theta = k.stack().base_simple_shear(phi).0 * l;
                    (theta - m.theta_star.mean) / m.theta_star.err
                })
                .collect()
        };
        let st = fit_stage(
            &mut spec,
            "dissipation length",
            "Θ* against the correlation length",
            res,
            &free,
            &domains,
        )?;
        stages.push(st);
    }

    // Stage 4: τ/p against I.
    let tp_pts: Vec<&DemMeasurement> = used
        .iter()
        .filter(|m| m.phi.mean >= form.stress_ratio.phi_min && m.stress_ratio.err > 0.0)
        .collect();
    let held = |n: &str| {
        let base = n.trim_start_matches("stress_ratio.");
        let base = base.split('[').next().unwrap_or(base);
        form.stress_ratio.hold.iter().any(|h| h == base)
    };
    let free = free_parameters(&spec, |n| n.starts_with("stress_ratio.") && !held(n));
    let domains: Vec<Domain> = free.iter().map(|q| Domain::within(q.bounds)).collect();
    let base = spec.clone();
    let res = |p: &[f64]| -> Vec<f64> {
        tp_pts
            .iter()
            .map(|m| {
                let k = at(&base, &free, p, m.e, m.mu);
                let i = m.inertial_number.mean;
                let eta = match k.stress_ratio {
                    StressRatioModel::Seed { eta_s, alpha2, i0 } => seed_eta(i, eta_s, alpha2, i0),
                    StressRatioModel::KineticBlend {
                        eta_s,
                        i0,
                        exponent,
                        kinetic,
                    } => {
                        let eta_kt = k.stack().base_simple_shear(m.phi.mean).1;
                        kinetic_blend_eta(i, eta_kt, eta_s, i0, exponent, kinetic)
                    }
                    _ => unreachable!("a calibrated closure resolves to the seed δ or the blend"),
                };
                (eta - m.stress_ratio.mean) / m.stress_ratio.err
            })
            .collect()
    };
    // Every parameter held (`stress_ratio.hold`): the form's values stand, no stage to fit.
    if !free.is_empty() {
        let st = fit_stage(
            &mut spec,
            "stress ratio",
            "τ/p against I",
            res,
            &free,
            &domains,
        )?;
        stages.push(st);
    }

    if form.correction.form == CorrectionShape::DensityTable {
        let ones = vec![vec![vec![1.0; form.correction.phi.len()]; nm]; ne];
        spec.correction = Some(CalibratedCorrection {
            phi: form.correction.phi.clone(),
            dissipation: ones.clone(),
            pressure: ones.clone(),
            stress_ratio: ones,
        });
        stages.extend(fit_corrections(&mut spec, &used, &form.correction)?);
    }

    spec.calibration = Some(CalibrationRecord {
        program: format!("granflow {}", env!("CARGO_PKG_VERSION")),
        dataset: dataset.to_owned(),
        dataset_sha256: sha256.to_owned(),
        form: form.restitution.form.clone(),
        left_out: left_out.len(),
        stage: stages,
    });
    Ok(Calibration {
        spec,
        left_out,
        not_covered,
        gaps,
    })
}

/// The correction quantities of stage 5, in the order they are fitted.
#[derive(Clone, Copy)]
enum Corrected {
    Dissipation,
    Pressure,
    StressRatio,
}

/// Stage 5: on each (e, μ) line, f_Γ, then f_p, then f_τ, each a smooth table fitted to the
/// ratio that would make the closure (as corrected so far) meet the DEM point.
fn fit_corrections(
    spec: &mut CalibratedSpec,
    used: &[DemMeasurement],
    form: &CorrectionForm,
) -> Result<Vec<StageRecord>, CalibrationError> {
    use crate::closures::simple_shear::at_phi;
    let (es, mus) = (spec.grid.e.clone(), spec.grid.mu.clone());
    let mut records = Vec::new();
    for q in [
        Corrected::Dissipation,
        Corrected::Pressure,
        Corrected::StressRatio,
    ] {
        let (key, what) = match q {
            Corrected::Dissipation => ("dissipation", "f_Γ from Θ*"),
            Corrected::Pressure => ("pressure", "f_p from p*"),
            Corrected::StressRatio => ("stress_ratio", "f_τ from τ/p"),
        };
        let (mut points, mut chi2, mut dof) = (0, 0.0, 0.0);
        let mut parameter = Vec::new();
        for (i, &e) in es.iter().enumerate() {
            for (j, &mu) in mus.iter().enumerate() {
                let mut s = spec.clone();
                s.material.e = e;
                s.material.mu = mu;
                let stack = s.resolve().stack();
                // The factor this point asks for: Θ_closure/Θ_DEM (Θ ∝ 1/f_Γ), p_DEM/p_closure,
                // (τ/p)_DEM/(τ/p)_closure; σ from the DEM's relative error.
                let data: Vec<Datum> = used
                    .iter()
                    .filter(|m| close(m.e, e) && close(m.mu, mu))
                    .filter_map(|m| {
                        let c = at_phi(&stack, m.phi.mean, 1.0).ok()?;
                        let (dem, model) = match q {
                            Corrected::Dissipation => (m.theta_star, c.theta_star?),
                            Corrected::Pressure => (m.p_star, c.p_star),
                            Corrected::StressRatio => (m.stress_ratio, c.stress_ratio),
                        };
                        let y = match q {
                            Corrected::Dissipation => model / dem.mean,
                            _ => dem.mean / model,
                        };
                        Some(Datum {
                            x: m.phi.mean,
                            y,
                            sigma: y * dem.err / dem.mean,
                        })
                    })
                    .collect();
                let f = fit_table(&form.phi, &data, form.smoothness).map_err(|source| {
                    CalibrationError::Table {
                        what: format!("{key} at e = {e}, μ = {mu}"),
                        source,
                    }
                })?;
                points += data.len();
                chi2 += f.chi2;
                dof += f.dof;
                let c = spec
                    .correction
                    .as_mut()
                    .expect("stage 5 runs with a correction");
                let table = match q {
                    Corrected::Dissipation => &mut c.dissipation,
                    Corrected::Pressure => &mut c.pressure,
                    Corrected::StressRatio => &mut c.stress_ratio,
                };
                let bounds = crate::closures::correction::FACTOR_RANGE;
                for (k, (&value, &se)) in f.values.iter().zip(&f.stderr).enumerate() {
                    let name = format!("correction.{key}[{i}][{j}][{k}]");
                    // A factor outside the admitted range means the form it corrects is
                    // wrong there (FACTOR_RANGE's note): refused, not clamped, so that the
                    // recorded χ² and errors are those of the table that is written.
                    if !bounds.contains(value) {
                        return Err(CalibrationError::Data(format!(
                            "{name} = {} at e = {e}, μ = {mu}: outside {bounds}, the factors a correction table may hold; the forms of stages 1–4 miss this line",
                            crate::input::compact(value)
                        )));
                    }
                    table[i][j][k] = value;
                    parameter.push(ParameterRecord {
                        name,
                        value,
                        stderr: se,
                    });
                }
            }
        }
        records.push(StageRecord {
            name: format!("correction {key}: {what}"),
            points,
            chi2_per_dof: chi2 / dof.max(1.0),
            iterations: 0,
            parameter,
        });
    }
    Ok(records)
}

/// A shared value, or the same value on every (e, μ) line of an `ne` × `nm` grid.
fn per_line(x: f64, each: bool, ne: usize, nm: usize) -> LineValue {
    if each {
        LineValue::PerLine(vec![vec![x; nm]; ne])
    } else {
        LineValue::Shared(x)
    }
}

/// The parameters of `spec` whose names pass `pick`, in the spec's order.
fn free_parameters(spec: &CalibratedSpec, pick: impl Fn(&str) -> bool) -> Vec<Parameter> {
    spec.parameters()
        .into_iter()
        .filter(|p| pick(&p.name))
        .collect()
}

/// Fit the `free` parameters of `spec` (starting at their values in it), write the fitted
/// values back and return the stage's record.
fn fit_stage<F: Fn(&[f64]) -> Vec<f64>>(
    spec: &mut CalibratedSpec,
    name: &str,
    what: &str,
    residuals: F,
    free: &[Parameter],
    domains: &[Domain],
) -> Result<StageRecord, CalibrationError> {
    let names: Vec<String> = free.iter().map(|q| q.name.clone()).collect();
    let start: Vec<f64> = free.iter().map(|q| q.value).collect();
    let f = fit(what, residuals, &start, domains, &names)?;
    for (n, &v) in names.iter().zip(&f.params) {
        spec.set(n, v)
            .expect("a free parameter is one of the spec's");
    }
    Ok(stage_record(name, &f, &names))
}

/// The seed stack's fixed parts: GD99 with c* = 0, no dissipation length or friction.
fn seed_stack() -> KineticStack {
    use crate::closures::garzo_dufty::{CStar, GdOptions};
    KineticStack {
        gd: GdOptions {
            c_star: CStar::Zero,
            ..GdOptions::default()
        },
        ..KineticStack::garzo_dufty("calibration", Material::scaled(1.0, 0.0))
    }
}

fn stage_record(name: &str, f: &Fit, names: &[String]) -> StageRecord {
    StageRecord {
        name: name.into(),
        points: f.points,
        chi2_per_dof: f.chi2_per_dof(),
        iterations: f.iterations,
        parameter: names
            .iter()
            .zip(f.params.iter().zip(&f.stderr))
            .map(|(n, (&v, &s))| ParameterRecord {
                name: n.clone(),
                value: v,
                stderr: s,
            })
            .collect(),
    }
}
