//! Closure files (`closures/*.toml`): the TOML description of a closure stack,
//! its validation (every error names the file, the key and the allowed range)
//! and the construction of the [`Closure`] it describes.

use super::calibrated::CalibratedSpec;
use super::dissipation_length::DissipationLength;
use super::frictional::FrictionalModel;
use super::garzo_dufty::GdOptions;
use super::kinetic_stack::KineticStack;
use super::mu_i::{Dilatancy, MuI, MuIParams, Regularisation};
use super::radial::RadialModel;
use super::restitution::RestitutionModel;
use super::stress_ratio::StressRatioModel;
use super::{Closure, Material};
use crate::input::{check_range, from_table, read_toml, InputError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The closure a file describes, tagged by `kind`. Deserialised by hand
/// ([`ClosureFile::load`]) so that errors keep their key path.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum ClosureSpec {
    /// `kind = "kinetic-theory"`: a Garzó–Dufty stack.
    KineticTheory(KineticSpec),
    /// `kind = "mu-i"`: the μ(I) rheology.
    MuI(MuISpec),
    /// `kind = "calibrated"`: a seed-000 stack with parameters tabulated in (e, μ)
    /// (`granflow calibrate fit`, [`super::calibrated`]).
    Calibrated(CalibratedSpec),
}

/// A kinetic-theory stack. Omitted families default to "none"/"constant";
/// the radial model and the material must be given.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KineticSpec {
    pub name: String,
    /// Where the model and its constants come from.
    #[serde(default)]
    pub reference: String,
    pub material: Material,
    pub radial: RadialModel,
    #[serde(default)]
    pub kinetic: GdOptions,
    #[serde(default = "constant_restitution")]
    pub restitution: RestitutionModel,
    #[serde(default = "no_stress_ratio")]
    pub stress_ratio: StressRatioModel,
    #[serde(default = "no_dissipation_length")]
    pub dissipation_length: DissipationLength,
    #[serde(default = "no_friction")]
    pub frictional: FrictionalModel,
}

impl KineticSpec {
    /// The stack this description builds.
    pub fn stack(&self) -> KineticStack {
        KineticStack {
            name: self.name.clone(),
            material: self.material,
            radial: self.radial.clone(),
            gd: self.kinetic,
            restitution: self.restitution.clone(),
            stress_ratio: self.stress_ratio,
            dissipation_length: self.dissipation_length,
            frictional: self.frictional,
        }
    }
}

fn constant_restitution() -> RestitutionModel {
    RestitutionModel::Constant
}
fn no_stress_ratio() -> StressRatioModel {
    StressRatioModel::None
}
fn no_dissipation_length() -> DissipationLength {
    DissipationLength::None
}
fn no_friction() -> FrictionalModel {
    FrictionalModel::None
}

/// Particle size and density for a rheology (e and μ do not enter μ(I)).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RheologyMaterial {
    pub d: f64,
    pub rho_s: f64,
}

/// A μ(I) rheology.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuISpec {
    pub name: String,
    #[serde(default)]
    pub reference: String,
    pub material: RheologyMaterial,
    pub mu_i: MuIParams,
    pub dilatancy: Dilatancy,
    #[serde(default = "no_regularisation")]
    pub regularisation: Regularisation,
}

fn no_regularisation() -> Regularisation {
    Regularisation::None
}

/// A parsed, validated closure file.
#[derive(Clone, Debug)]
pub struct ClosureFile {
    pub path: PathBuf,
    pub spec: ClosureSpec,
}

impl ClosureFile {
    /// Read and validate a closure file.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let mut table: toml::Table = read_toml(path)?;
        let spec = match table.remove("kind") {
            Some(toml::Value::String(k)) if k == "kinetic-theory" => {
                ClosureSpec::KineticTheory(from_table(path, table)?)
            }
            Some(toml::Value::String(k)) if k == "mu-i" => {
                ClosureSpec::MuI(from_table(path, table)?)
            }
            Some(toml::Value::String(k)) if k == "calibrated" => {
                ClosureSpec::Calibrated(from_table(path, table)?)
            }
            other => {
                return Err(InputError::Range {
                    path: path.to_owned(),
                    key: "kind".into(),
                    value: other.map_or_else(|| "(missing)".to_owned(), |v| v.to_string()),
                    allowed: "expected \"kinetic-theory\", \"mu-i\" or \"calibrated\"".into(),
                })
            }
        };
        let file = Self {
            path: path.to_owned(),
            spec,
        };
        file.validate()?;
        Ok(file)
    }

    /// Replace the material's e and/or μ (command-line overrides) and re-validate.
    /// Overriding e or μ of a μ(I) rheology is an error: they do not enter it.
    pub fn with_material(mut self, e: Option<f64>, mu: Option<f64>) -> Result<Self, InputError> {
        match &mut self.spec {
            ClosureSpec::KineticTheory(k) => {
                if let Some(e) = e {
                    k.material.e = e;
                }
                if let Some(mu) = mu {
                    k.material.mu = mu;
                }
            }
            ClosureSpec::Calibrated(c) => {
                if let Some(e) = e {
                    c.material.e = e;
                }
                if let Some(mu) = mu {
                    c.material.mu = mu;
                }
            }
            ClosureSpec::MuI(_) => {
                if e.is_some() || mu.is_some() {
                    return Err(InputError::Range {
                        path: self.path.clone(),
                        key: "material".into(),
                        value: "--e/--mu".into(),
                        allowed:
                            "a mu-i rheology has no restitution or particle friction to override"
                                .into(),
                    });
                }
            }
        }
        self.validate()?;
        Ok(self)
    }

    /// The closure's display name.
    pub fn name(&self) -> &str {
        match &self.spec {
            ClosureSpec::KineticTheory(k) => &k.name,
            ClosureSpec::MuI(m) => &m.name,
            ClosureSpec::Calibrated(c) => &c.name,
        }
    }

    fn validate(&self) -> Result<(), InputError> {
        let p = self.path.as_path();
        let inf = f64::INFINITY;
        let positive = |key: &str, v: f64| check_range(p, key, v, 0.0, true, inf, true);
        let nonneg = |key: &str, v: f64| check_range(p, key, v, 0.0, false, inf, true);
        match &self.spec {
            ClosureSpec::Calibrated(c) => c.validate(p)?,
            ClosureSpec::KineticTheory(k) => {
                check_range(p, "material.e", k.material.e, 0.0, true, 1.0, false)?;
                nonneg("material.mu", k.material.mu)?;
                positive("material.d", k.material.d)?;
                positive("material.rho_s", k.material.rho_s)?;
                for (key, v, lo, hi) in k.radial.ranges() {
                    check_range(p, &format!("radial.{key}"), v, lo, true, hi, true)?;
                }
                if let RestitutionModel::Friction { a, b, .. } = k.restitution {
                    nonneg("restitution.a", a)?;
                    nonneg("restitution.b", b)?;
                }
                match k.stress_ratio {
                    StressRatioModel::None => {}
                    StressRatioModel::Seed { eta_s, alpha2, i0 } => {
                        nonneg("stress_ratio.eta_s", eta_s)?;
                        nonneg("stress_ratio.alpha2", alpha2)?;
                        positive("stress_ratio.i0", i0)?;
                    }
                    StressRatioModel::ChialvoSundaresan2013 {
                        eta_s,
                        i0,
                        alpha,
                        alpha1,
                        ..
                    } => {
                        nonneg("stress_ratio.eta_s", eta_s)?;
                        positive("stress_ratio.i0", i0)?;
                        nonneg("stress_ratio.alpha", alpha)?;
                        nonneg("stress_ratio.alpha1", alpha1)?;
                        if matches!(k.radial, RadialModel::CarnahanStarling) {
                            return Err(InputError::Range {
                                path: p.to_owned(),
                                key: "radial.model".into(),
                                value: "carnahan-starling".into(),
                                allowed: "stress_ratio chialvo-sundaresan-2013 needs φ_c: use torquato, chialvo-sundaresan or ma-ahmadi".into(),
                            });
                        }
                    }
                }
                if let DissipationLength::JenkinsBerzi { c } = k.dissipation_length {
                    positive("dissipation_length.c", c)?;
                }
                if let FrictionalModel::Schaeffer {
                    friction_angle_deg, ..
                }
                | FrictionalModel::SrivastavaSundaresan {
                    friction_angle_deg, ..
                } = k.frictional
                {
                    let key = "frictional.friction_angle_deg";
                    check_range(p, key, friction_angle_deg, 0.0, true, 90.0, true)?;
                }
                match k.frictional {
                    FrictionalModel::None => {}
                    FrictionalModel::Schaeffer { phi_min, a, .. } => {
                        check_range(p, "frictional.phi_min", phi_min, 0.0, true, 1.0, true)?;
                        nonneg("frictional.a", a)?;
                    }
                    FrictionalModel::SrivastavaSundaresan {
                        fr,
                        r,
                        s,
                        phi_min,
                        phi_max,
                        ..
                    } => {
                        check_range(p, "frictional.phi_max", phi_max, 0.0, true, 1.0, true)?;
                        check_range(p, "frictional.phi_min", phi_min, 0.0, true, phi_max, true)?;
                        nonneg("frictional.fr", fr)?;
                        nonneg("frictional.r", r)?;
                        nonneg("frictional.s", s)?;
                    }
                }
            }
            ClosureSpec::MuI(m) => {
                positive("material.d", m.material.d)?;
                positive("material.rho_s", m.material.rho_s)?;
                nonneg("mu_i.mu_s", m.mu_i.mu_s)?;
                check_range(p, "mu_i.mu_2", m.mu_i.mu_2, m.mu_i.mu_s, true, inf, true)?;
                positive("mu_i.i0", m.mu_i.i0)?;
                positive("mu_i.min_shear_rate", m.mu_i.min_shear_rate)?;
                match m.dilatancy {
                    Dilatancy::Incompressible { phi } => {
                        check_range(p, "dilatancy.phi", phi, 0.0, true, 1.0, true)?
                    }
                    Dilatancy::Linear { phi_max, phi_min } => {
                        check_range(p, "dilatancy.phi_max", phi_max, 0.0, true, 1.0, true)?;
                        check_range(p, "dilatancy.phi_min", phi_min, 0.0, true, phi_max, true)?;
                    }
                    Dilatancy::Rational { phi_c, b } => {
                        check_range(p, "dilatancy.phi_c", phi_c, 0.0, true, 1.0, true)?;
                        positive("dilatancy.b", b)?;
                    }
                }
                if let Regularisation::BarkerGray { alpha } = m.regularisation {
                    positive("regularisation.alpha", alpha)?;
                }
            }
        }
        Ok(())
    }

    /// Build the closure the file describes.
    pub fn build(&self) -> Box<dyn Closure> {
        match &self.spec {
            ClosureSpec::KineticTheory(k) => Box::new(k.stack()),
            ClosureSpec::Calibrated(c) => Box::new(c.resolve().stack()),
            ClosureSpec::MuI(m) => Box::new(MuI::new(
                m.name.clone(),
                // e = 1, μ = 0 are placeholders that μ(I) never reads.
                Material {
                    e: 1.0,
                    mu: 0.0,
                    d: m.material.d,
                    rho_s: m.material.rho_s,
                },
                m.mu_i,
                m.dilatancy,
                m.regularisation,
            )),
        }
    }
}

/// Read, validate and build the closure in `path`.
pub fn load_closure(path: &Path) -> Result<Box<dyn Closure>, InputError> {
    Ok(ClosureFile::load(path)?.build())
}
