//! Closure files (`closures/*.toml`): the TOML description of a closure stack,
//! its validation (every error names the file, the key and the allowed range)
//! and the construction of the [`Closure`] it describes.

use super::calibrated::CalibratedSpec;
use super::check_size_density;
use super::dissipation_length::DissipationLength;
use super::frictional::FrictionalModel;
use super::garzo_dufty::GdOptions;
use super::kinetic_stack::KineticStack;
use super::mu_i::{Dilatancy, MuI, MuIParams, Regularisation};
use super::radial::RadialModel;
use super::restitution::RestitutionModel;
use super::stress_ratio::StressRatioModel;
use super::{Closure, Material};
use crate::input::{compact, from_table, read_toml, Checker, InputError};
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
    /// Check every family's parameters, then what the families ask of each other
    /// (`file` names the file; each family names its table).
    pub fn check(&self, file: &Checker) -> Result<(), InputError> {
        self.material.check(&file.table("material"))?;
        self.radial.check(&file.table("radial"))?;
        self.restitution.check(&file.table("restitution"))?;
        self.stress_ratio.check(&file.table("stress_ratio"))?;
        self.dissipation_length
            .check(&file.table("dissipation_length"))?;
        self.frictional.check(&file.table("frictional"))?;
        if let (Some(phi_max), Some(diverges)) = (self.material.phi_max, self.radial.divergence()) {
            if phi_max > diverges {
                return Err(file.table("material").error(
                    "phi_max",
                    &compact(phi_max),
                    format!(
                        "above the φ = {} where the radial g0 diverges; allowed range is (0, {}]",
                        compact(diverges),
                        compact(diverges)
                    ),
                ));
            }
        }
        let e_eff = self
            .restitution
            .effective(self.material.e, self.material.mu);
        self.stress_ratio
            .check_with(file, &self.radial, &self.material, e_eff)
    }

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
    RestitutionModel::Constant {}
}
fn no_stress_ratio() -> StressRatioModel {
    StressRatioModel::None {}
}
fn no_dissipation_length() -> DissipationLength {
    DissipationLength::None {}
}
fn no_friction() -> FrictionalModel {
    FrictionalModel::None {}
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
    Regularisation::None {}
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
        let at = |table| Checker::new(&self.path, table);
        match &self.spec {
            ClosureSpec::Calibrated(c) => c.validate(&self.path),
            ClosureSpec::KineticTheory(k) => k.check(&at("")),
            ClosureSpec::MuI(m) => {
                check_size_density(&at("material"), m.material.d, m.material.rho_s)?;
                m.mu_i.check(&at("mu_i"))?;
                m.dilatancy.check(&at("dilatancy"))?;
                m.regularisation.check(&at("regularisation"))
            }
        }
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
                    phi_max: None,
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
