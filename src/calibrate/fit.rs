//! The fit of the seed-000 modifications to a DEM dataset (closures.md §1, §3, §4, §6), in
//! three weighted least-squares stages, each using only what the previous ones fixed:
//!
//! 1. **g0** from the DEM pressure: g0_p = (p/(ρ_s φ Θ) − 1)/(2(1 + e)φ) against
//!    g0_CS + α(e, μ) φ²/(φ_c(μ) − φ)^n (linearised above φ_c − δφ as the closure is);
//!    parameters φ_c per μ, α per (e, μ), n shared.
//! 2. **e_eff** from the dilute temperature: with J of the fitted g0 and the normal e,
//!    e_eff = √(1 − 2J(γ̇d)²/(15Θ)) per dilute point, then the seed form e − a μ e^(−bμ)
//!    (a, b shared) or a table of the loss f(e, μ) (weighted means; f(e, 0) = 0).
//! 3. **δ** from τ/p against I: η(I) = η_s(μ) + α2/((I0/I)^1.5 + 1), η_s per μ, α2 and I0
//!    shared. δ1 = δ2 keeps stage 2's temperature, so the stages do not feed back.
//!
//! Weights are the DEM error bars; the parameters' standard errors come from the Jacobian
//! ([`super::lm`]).

use super::data::DemMeasurement;
use super::lm::{fit, Domain, Fit, FitError};
use crate::closures::calibrated::{
    CalibratedRadial, CalibratedRestitution, CalibratedSpec, CalibratedStressRatio,
    CalibrationRecord, Grid, ParameterRecord, StageRecord,
};
use crate::closures::kinetic_stack::KineticStack;
use crate::closures::radial::RadialModel;
use crate::closures::restitution::{effective_from_dilute_temperature, RestitutionModel};
use crate::closures::stress_ratio::seed_eta;
use crate::closures::Material;
use crate::input::{check_range, read_toml, InputError};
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
    pub data: DataSelection,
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
    pub eta_s: f64,
    pub alpha2: f64,
    pub i0: f64,
    /// Points with φ below this do not enter the τ/p fit.
    pub phi_min: f64,
}

/// Which points enter the fit.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataSelection {
    /// Drop the points the sweep flagged as not steady.
    #[serde(default)]
    pub steady_only: bool,
    /// (φ, μ, e) of points kept out of the fit (cross-validation: predict them).
    #[serde(default)]
    pub leave_out: Vec<[f64; 3]>,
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
            eta_s: 0.3,
            alpha2: 0.36,
            i0: 0.2,
            phi_min: 0.0,
        }
    }
}

/// Read and validate a form file.
pub fn load_form(path: &Path) -> Result<FitForm, InputError> {
    let f: FitForm = read_toml(path)?;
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
        path, "radial.n", f.radial.n, N_DOMAIN.0, true, N_DOMAIN.1, true,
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
        "stress_ratio.phi_min",
        f.stress_ratio.phi_min,
        0.0,
        false,
        1.0,
        true,
    )?;
    Ok(f)
}

/// Admissible n (the form's g0 must stay integrable-like and smooth; the literature's 1.5
/// and 2 lie well inside).
const N_DOMAIN: (f64, f64) = (0.5, 4.0);
/// Largest φ_c: the densest sphere packing, 0.7405 (FCC).
const PHI_C_MAX: f64 = 0.7405;

/// Why a calibration failed.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error(transparent)]
    Fit(#[from] FitError),
    #[error("{0}")]
    Data(String),
}

/// The fitted closure and the points that were left out.
#[derive(Clone, Debug)]
pub struct Calibration {
    pub spec: CalibratedSpec,
    pub left_out: Vec<DemMeasurement>,
}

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

fn index(axis: &[f64], x: f64) -> usize {
    axis.iter().position(|&a| close(a, x)).unwrap_or(0)
}

/// The closure's g0 model at φ_c, α, n.
fn g0_model(phi_c: f64, alpha: f64, n: f64, width: f64) -> RadialModel {
    RadialModel::ChialvoSundaresan {
        alpha,
        phi_c,
        n,
        linearise_width: width,
    }
}

/// Fit a calibrated closure to `data` (the dataset at `dataset`, of hash `sha256`).
pub fn calibrate(
    data: &[DemMeasurement],
    form: &FitForm,
    dataset: &str,
    sha256: &str,
) -> Result<Calibration, CalibrationError> {
    let left = |m: &DemMeasurement| {
        form.data
            .leave_out
            .iter()
            .any(|p| close(p[0], m.phi.mean) && close(p[1], m.mu) && close(p[2], m.e))
    };
    let (left_out, used): (Vec<DemMeasurement>, Vec<DemMeasurement>) = data
        .iter()
        .filter(|m| m.steady || !form.data.steady_only)
        .cloned()
        .partition(left);
    if used.is_empty() {
        return Err(CalibrationError::Data(format!(
            "{dataset}: no data points to fit"
        )));
    }
    let es = distinct(used.iter().map(|m| m.e));
    let mus = distinct(used.iter().map(|m| m.mu));
    let (ne, nm) = (es.len(), mus.len());
    let width = form.radial.linearise_width;
    let mut stages = Vec::new();

    // Stage 1: g0.
    let g0_pts: Vec<&DemMeasurement> = used
        .iter()
        .filter(|m| m.phi.mean >= form.radial.phi_min && m.g0_pressure.err > 0.0)
        .collect();
    let top: Vec<f64> = mus
        .iter()
        .map(|&mu| {
            g0_pts
                .iter()
                .filter(|m| close(m.mu, mu))
                .map(|m| m.phi.mean)
                .fold(0.0, f64::max)
        })
        .collect();
    let mut names = Vec::new();
    let mut start = Vec::new();
    let mut domains = Vec::new();
    for (j, &mu) in mus.iter().enumerate() {
        names.push(format!("radial.phi_c[mu={mu}]"));
        // φ_c above every point of this μ (a point may sit in the linearised band).
        let lo = top[j] + 0.002;
        start.push((lo + 0.03).min(0.5 * (lo + PHI_C_MAX)));
        domains.push(Domain::Between(lo, PHI_C_MAX));
    }
    for &e in &es {
        for &mu in &mus {
            names.push(format!("radial.alpha[e={e}][mu={mu}]"));
            start.push(form.radial.alpha);
            domains.push(Domain::Positive);
        }
    }
    if form.radial.fit_n {
        names.push("radial.n".into());
        start.push(form.radial.n);
        domains.push(Domain::Between(N_DOMAIN.0, N_DOMAIN.1));
    }
    let unpack_g0 = |p: &[f64]| {
        let n = if form.radial.fit_n {
            p[nm + ne * nm]
        } else {
            form.radial.n
        };
        (p[..nm].to_vec(), p[nm..nm + ne * nm].to_vec(), n)
    };
    let g0_res = |p: &[f64]| -> Vec<f64> {
        let (phi_c, alpha, n) = unpack_g0(p);
        g0_pts
            .iter()
            .map(|m| {
                let (i, j) = (index(&es, m.e), index(&mus, m.mu));
                let g = g0_model(phi_c[j], alpha[i * nm + j], n, width).g0(m.phi.mean);
                (g - m.g0_pressure.mean) / m.g0_pressure.err
            })
            .collect()
    };
    let g0_fit = fit("g0 from the DEM pressure", g0_res, &start, &domains, &names)?;
    stages.push(stage_record("g0", &g0_fit, &names));
    let (phi_c, alpha_flat, n) = unpack_g0(&g0_fit.params);
    let alpha: Vec<Vec<f64>> = alpha_flat.chunks(nm).map(<[f64]>::to_vec).collect();

    // Stage 2: e_eff from the dilute temperature.
    let inversions: Vec<(f64, f64, f64, f64)> = used
        .iter()
        .filter(|m| m.phi.mean <= form.restitution.dilute_phi_max)
        // Against the frictionless runs themselves the inversion is e_eff = e by construction.
        .filter(|m| m.mu > 0.0 || form.restitution.j_from == "theory")
        .filter_map(|m| {
            let (i, j) = (index(&es, m.e), index(&mus, m.mu));
            let stack = KineticStack {
                material: Material::scaled(m.e, m.mu),
                radial: g0_model(phi_c[j], alpha[i][j], n, width),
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
    let restitution = if form.restitution.form == "table" {
        let mut loss = vec![vec![0.0; nm]; ne];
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
                // Weighted mean (the least-squares solution of a constant), clipped at
                // zero loss: friction does not reduce dissipation.
                let w: f64 = pts.iter().map(|p| p.3.powi(-2)).sum();
                let mean = pts.iter().map(|p| (e - p.2) * p.3.powi(-2)).sum::<f64>() / w;
                loss[i][j] = mean.clamp(0.0, 1.0 - 1e-9);
                params.push(ParameterRecord {
                    name: format!("restitution.loss[e={e}][mu={mu}]"),
                    value: loss[i][j],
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
        CalibratedRestitution::Table { loss }
    } else {
        let names = vec!["restitution.a".to_owned(), "restitution.b".to_owned()];
        let res = |p: &[f64]| -> Vec<f64> {
            inversions
                .iter()
                .map(|&(e, mu, e_eff, s)| (e - p[0] * mu * (-p[1] * mu).exp() - e_eff) / s)
                .collect()
        };
        let f = fit(
            "e_eff from the dilute temperature",
            res,
            &[form.restitution.a, form.restitution.b],
            &[Domain::Positive, Domain::Positive],
            &names,
        )?;
        stages.push(stage_record("e_eff", &f, &names));
        CalibratedRestitution::Seed {
            a: f.params[0],
            b: f.params[1],
        }
    };

    // Stage 3: τ/p against I.
    let tp_pts: Vec<&DemMeasurement> = used
        .iter()
        .filter(|m| m.phi.mean >= form.stress_ratio.phi_min && m.stress_ratio.err > 0.0)
        .collect();
    let mut names: Vec<String> = mus
        .iter()
        .map(|mu| format!("stress_ratio.eta_s[mu={mu}]"))
        .collect();
    names.push("stress_ratio.alpha2".into());
    names.push("stress_ratio.i0".into());
    let mut start = vec![form.stress_ratio.eta_s; nm];
    start.push(form.stress_ratio.alpha2);
    start.push(form.stress_ratio.i0);
    let res = |p: &[f64]| -> Vec<f64> {
        tp_pts
            .iter()
            .map(|m| {
                let j = index(&mus, m.mu);
                let eta = seed_eta(m.inertial_number.mean, p[j], p[nm], p[nm + 1]);
                (eta - m.stress_ratio.mean) / m.stress_ratio.err
            })
            .collect()
    };
    let sr = fit(
        "τ/p against I",
        res,
        &start,
        &vec![Domain::Positive; nm + 2],
        &names,
    )?;
    stages.push(stage_record("stress ratio", &sr, &names));

    let spec = CalibratedSpec {
        name: form.name.clone(),
        reference: form.reference.clone(),
        material: Material {
            e: es[0],
            mu: mus[0],
            d: 1.0,
            rho_s: 1.0,
            phi_max: None,
        },
        grid: Grid { e: es, mu: mus },
        radial: CalibratedRadial {
            phi_c,
            alpha,
            n,
            linearise_width: width,
        },
        restitution,
        stress_ratio: CalibratedStressRatio {
            eta_s: sr.params[..nm].to_vec(),
            alpha2: sr.params[nm],
            i0: sr.params[nm + 1],
        },
        calibration: Some(CalibrationRecord {
            program: format!("granflow {}", env!("CARGO_PKG_VERSION")),
            dataset: dataset.to_owned(),
            dataset_sha256: sha256.to_owned(),
            form: form.restitution.form.clone(),
            left_out: left_out.len(),
            stage: stages,
        }),
    };
    Ok(Calibration { spec, left_out })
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
