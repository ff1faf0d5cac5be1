//! Closure files (`closures/*.toml`): the TOML description of a closure stack,
//! its validation (every error names the file, the key and the allowed range)
//! and the construction of the [`Closure`] it describes.

use super::calibrated::CalibratedSpec;
use super::check_size_density;
use super::correction::Correction;
use super::dissipation_length::DissipationLength;
use super::frictional::FrictionalModel;
use super::garzo_dufty::GdOptions;
use super::kinetic_stack::KineticStack;
use super::mu_i::{Dilatancy, MuI, MuIParams, Regularisation};
use super::parameter::{in_table, Parameter};
use super::radial::RadialModel;
use super::restitution::RestitutionModel;
use super::stress_ratio::StressRatioModel;
use super::{Closure, Material, DENSITY_RANGE, DIAMETER_RANGE};
use crate::input::{compact, from_table, read_toml, Checker, InputError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The closure a file describes, tagged by `kind`. Deserialised by hand
/// ([`ClosureFile::load`]) so that errors keep their key path.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum ClosureSpec {
    /// `kind = "kinetic-theory"`: a Garzó–Dufty stack.
    KineticTheory(KineticSpec),
    /// `kind = "mu-i"`: the μ(I) rheology.
    MuI(MuISpec),
    /// `kind = "calibrated"`: a seed-000 stack with parameters tabulated in (e, μ)
    /// (`granflow calibrate fit`, [`super::calibrated`]).
    Calibrated(Box<CalibratedSpec>),
}

/// A kinetic-theory stack. Omitted families default to "none"/"constant";
/// the radial model and the material must be given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// Calibrated factors on Γ, p and τ/p in φ (`granflow calibrate fit`; absent: none).
    /// Boxed: its tables would make every [`ClosureSpec`] large (clippy large_enum_variant).
    #[serde(default, skip_serializing_if = "is_no_correction")]
    pub correction: Box<Correction>,
}

fn is_no_correction(c: &Correction) -> bool {
    *c == Correction::None {}
}

impl KineticSpec {
    /// Every family's real parameters by their dotted names in the file, with bounds.
    pub fn parameters(&self) -> Vec<Parameter> {
        in_table("material", self.material.parameters())
            .chain(in_table("radial", self.radial.parameters()))
            .chain(in_table("restitution", self.restitution.parameters()))
            .chain(in_table("stress_ratio", self.stress_ratio.parameters()))
            .chain(in_table(
                "dissipation_length",
                self.dissipation_length.parameters(),
            ))
            .chain(in_table("frictional", self.frictional.parameters()))
            .chain(in_table("correction", self.correction.parameters()))
            .collect()
    }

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
        self.correction.check(&file.table("correction"))?;
        // The blend's δ divides η by the stack's steady kinetic τ/p in closed form, which
        // holds for a dissipation length set by the structure (L(φ)); Jenkins–Berzi's
        // L ∝ γ̇ d/√Θ depends on the shear itself, and τ/p would no longer be η.
        if matches!(self.stress_ratio, StressRatioModel::KineticBlend { .. })
            && matches!(
                self.dissipation_length,
                DissipationLength::JenkinsBerzi { .. }
            )
        {
            return Err(file.table("stress_ratio").error(
                "model",
                "kinetic-blend",
                "not with [dissipation_length] model = \"jenkins-berzi\" (L depends on γ̇, the blend's closed form needs L(φ)): use \"correlation\" or none",
            ));
        }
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
            correction: (*self.correction).clone(),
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RheologyMaterial {
    pub d: f64,
    pub rho_s: f64,
}

/// A μ(I) rheology.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

impl MuISpec {
    /// The rheology's real parameters by their dotted names in the file, with bounds.
    pub fn parameters(&self) -> Vec<Parameter> {
        let m = [
            Parameter::new("d", self.material.d, DIAMETER_RANGE),
            Parameter::new("rho_s", self.material.rho_s, DENSITY_RANGE),
        ];
        in_table("material", m.to_vec())
            .chain(in_table("mu_i", self.mu_i.parameters()))
            .chain(in_table("dilatancy", self.dilatancy.parameters()))
            .chain(in_table("regularisation", self.regularisation.parameters()))
            .collect()
    }
}

impl ClosureSpec {
    /// Every real parameter of the closure (issue 12, item 5): dotted name as in its
    /// file (`radial.phi_c`; a calibrated table entry `radial.phi_c[0]`), value and the
    /// interval the family admits.
    pub fn parameters(&self) -> Vec<Parameter> {
        match self {
            ClosureSpec::KineticTheory(k) => k.parameters(),
            ClosureSpec::MuI(m) => m.parameters(),
            ClosureSpec::Calibrated(c) => c.parameters(),
        }
    }

    /// The parameter called `name`, if the closure has one.
    pub fn parameter(&self, name: &str) -> Option<Parameter> {
        self.parameters().into_iter().find(|p| p.name == name)
    }

    /// The closure as the TOML of a closure file ([`ClosureFile::load`] reads it back).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        toml::to_string(self)
    }

    /// Parse the TOML table of a closure file (its `kind` selects the spec); `path` names
    /// the file in errors.
    pub fn from_table(path: &Path, mut table: toml::Table) -> Result<Self, InputError> {
        match table.remove("kind") {
            Some(toml::Value::String(k)) if k == "kinetic-theory" => {
                Ok(ClosureSpec::KineticTheory(from_table(path, table)?))
            }
            Some(toml::Value::String(k)) if k == "mu-i" => {
                Ok(ClosureSpec::MuI(from_table(path, table)?))
            }
            Some(toml::Value::String(k)) if k == "calibrated" => {
                Ok(ClosureSpec::Calibrated(Box::new(from_table(path, table)?)))
            }
            other => Err(InputError::Range {
                path: path.to_owned(),
                key: "kind".into(),
                value: other.map_or_else(|| "(missing)".to_owned(), |v| v.to_string()),
                allowed: "expected \"kinetic-theory\", \"mu-i\" or \"calibrated\"".into(),
            }),
        }
    }

    /// The same closure with the parameter `name` (one of [`Self::parameters`]) set to
    /// `value`, validated as a file would be: a value outside the parameter's bounds, or
    /// one that breaks what the families ask of each other, is an error naming the key.
    pub fn with_parameter(&self, name: &str, value: f64) -> Result<ClosureFile, InputError> {
        let here = Path::new(IN_MEMORY);
        let unknown = || InputError::Range {
            path: here.to_owned(),
            key: name.to_owned(),
            value: compact(value),
            allowed: format!(
                "not a parameter of this closure; its parameters are {}",
                self.parameters()
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        if self.parameter(name).is_none() {
            return Err(unknown());
        }
        let mut table = toml::Table::try_from(self).map_err(|e| InputError::Parse {
            path: here.to_owned(),
            message: e.to_string(),
        })?;
        *value_at(&mut table, name).ok_or_else(unknown)? = toml::Value::Float(value);
        ClosureFile::new(here, Self::from_table(here, table)?)
    }
}

/// The name errors give a closure built in memory rather than read from a file.
pub const IN_MEMORY: &str = "(closure in memory)";

/// The TOML value at a dotted parameter name (`radial.phi_c`, `radial.alpha[0][1]`).
fn value_at<'a>(table: &'a mut toml::Table, name: &str) -> Option<&'a mut toml::Value> {
    let mut parts = name.split('.');
    let mut at = table.get_mut(parts.next()?)?;
    for part in parts {
        let (key, indices) = part
            .split_once('[')
            .map_or((part, ""), |(k, rest)| (k, rest));
        at = at.as_table_mut()?.get_mut(key)?;
        for ix in indices.split('[').filter(|s| !s.is_empty()) {
            let i: usize = ix.trim_end_matches(']').parse().ok()?;
            at = at.as_array_mut()?.get_mut(i)?;
        }
    }
    Some(at)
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
        let table: toml::Table = read_toml(path)?;
        Self::new(path, ClosureSpec::from_table(path, table)?)
    }

    /// A validated closure from a spec built in memory (`path` names it in errors, e.g.
    /// [`IN_MEMORY`]): the same checks as a file gets.
    pub fn new(path: &Path, spec: ClosureSpec) -> Result<Self, InputError> {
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

    /// A calibrated closure evaluated above its densest calibrated φ says so
    /// ([`CalibratedSpec::extrapolation_note`]); `None` for every other closure.
    pub fn extrapolation_note(&self, phi: f64) -> Option<String> {
        match &self.spec {
            ClosureSpec::Calibrated(c) => c
                .extrapolation_note(phi)
                .map(|n| format!("{}: {n}", self.path.display())),
            _ => None,
        }
    }

    /// A calibrated closure evaluated off its (e, μ) lines says so
    /// ([`CalibratedSpec::interpolation_note`]); `None` for every other closure.
    pub fn interpolation_note(&self) -> Option<String> {
        match &self.spec {
            ClosureSpec::Calibrated(c) => c
                .interpolation_note()
                .map(|n| format!("{}: {n}", self.path.display())),
            _ => None,
        }
    }

    /// Print [`Self::interpolation_note`] on stderr as a warning, if there is one (every
    /// command that loads a closure at a material does).
    pub fn warn_if_interpolated(&self) {
        if let Some(note) = self.interpolation_note() {
            eprintln!("warning: {note}");
        }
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

/// Read, validate and build the closure in `path`; a calibrated closure evaluated between
/// its (e, μ) lines says so on stderr ([`ClosureFile::interpolation_note`]).
pub fn load_closure(path: &Path) -> Result<Box<dyn Closure>, InputError> {
    let file = ClosureFile::load(path)?;
    file.warn_if_interpolated();
    Ok(file.build())
}
