//! Fully developed chute flow: a layer of held-up mass m per area on a base
//! inclined at θ, free surface on top (spec continuum.md "Chute").
//!
//! Free surface: τ = 0 and zero heat flux on the top face, p = 0 there (the
//! mass coordinate puts the top cell's centre at p = g cosθ Δm/2 > 0, so no
//! pressure floor is needed). The KT literature also uses a flux condition
//! balancing the dilute top layer; with a finite top-cell mass the zero-flux
//! condition is the one whose solution converges under refinement here.

use crate::cases::cell_masses;
use crate::cases::column::{rheology_phi, ColumnChecks, ColumnKeys, ColumnProblem};
use crate::cases::file::{ChuteSpec, GridSpec};
use crate::cases::setup::{CaseInput, Problem, Setup};
use crate::cases::summary::{BagnoldCheck, Checks};
use crate::closures::{Closure, ClosureKind};
use crate::fv::boundary::{SlipBc, TopBc};
use crate::fv::column::{Column, Profile};
use crate::input::InputError;

impl Setup for ChuteSpec {
    fn table(&self) -> &'static str {
        "chute"
    }
    fn problem<'a>(&'a self, input: &CaseInput<'a>) -> Result<Box<dyn Problem + 'a>, InputError> {
        let phi = rheology_phi(input, self.rheology_phi, "chute.rheology_phi")?;
        let col = column(self, &input.case.grid, input.closure, phi);
        Ok(Box::new(ColumnProblem::new(
            input,
            col,
            time_scale(self, input.closure),
            self.mass_per_area,
            ColumnKeys {
                mass: "chute.mass_per_area",
                wall: "chute.base.slip",
                phi: "chute.rheology_phi",
            },
            self,
        )?))
    }
}

impl ColumnChecks for ChuteSpec {
    /// The Bagnold profile of a μ(I) chute on a no-slip base.
    fn checks(&self, col: &Column<'_>, prof: &Profile) -> Checks {
        let n = col.cells();
        // The fixed φ of an incompressible rheology, or the (uniform, since I = I_θ) φ(I) of a
        // dilatant one.
        let rheology_phi = col.phi_rheology.or_else(|| {
            (col.closure.kind() == ClosureKind::Rheology)
                .then(|| prof.phi.iter().sum::<f64>() / n as f64)
        });
        let (Some(phi), SlipBc::NoSlip) = (rheology_phi, self.base.slip) else {
            return Checks::default();
        };
        let Some(b) = Bagnold::for_column(col, phi) else {
            return Checks::default();
        };
        let scale = b.velocity(b.depth);
        let err = (0..n)
            .map(|i| (prof.u[i] - b.velocity(prof.z[i])).abs())
            .fold(0.0, f64::max)
            / scale;
        Checks {
            bagnold: Some(BagnoldCheck {
                exact: b,
                surface_velocity_exact: scale,
                max_relative_error: err,
            }),
            ..Checks::default()
        }
    }
}

/// The column of a chute case.
pub fn column<'a>(
    spec: &ChuteSpec,
    grid: &GridSpec,
    closure: &'a dyn Closure,
    phi_rheology: Option<f64>,
) -> Column<'a> {
    let theta = spec.angle_deg.to_radians();
    Column {
        closure,
        dm: cell_masses(spec.mass_per_area, grid.cells, grid.stretching),
        g_normal: spec.gravity * theta.cos(),
        g_tangential: spec.gravity * theta.sin(),
        bottom: spec.base,
        top: TopBc::FreeSurface,
        gap: None,
        phi_rheology,
    }
}

/// Time scale √(d/g) [s] of the pseudo-time steps.
pub fn time_scale(spec: &ChuteSpec, closure: &dyn Closure) -> f64 {
    (closure.material().d / spec.gravity).sqrt()
}

/// The exact steady profile of an incompressible μ(I) layer on a no-slip base
/// (Bagnold profile; GDR MiDi 2004; spec continuum.md):
/// u(z) = (2/3)(I_θ/d)√(φ g cosθ)[h^{3/2} − (h − z)^{3/2}], with μ(I_θ) = tanθ.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Bagnold {
    pub inertial_number: f64,
    pub phi: f64,
    pub depth: f64,
    pub d: f64,
    pub g_normal: f64,
}

impl Bagnold {
    /// The profile for `col`, whose closure's μ(I) is inverted through the
    /// closure trait (τ = tanθ·p at unit pressure); `None` when tanθ is outside
    /// the flowing window.
    pub fn for_column(col: &Column<'_>, phi: f64) -> Option<Self> {
        let m = col.closure.material();
        let p = 1.0;
        let tan = col.g_tangential / col.g_normal;
        let g = col.shear_rate_for_stress(phi, 0.0, p, tan * p);
        let inertial_number = g * m.d / (p / m.rho_s).sqrt();
        // Below μ_s the only solution is the viscosity cap's creep; above μ_2 none.
        let r = col.closure.response(&crate::closures::LocalState {
            phi,
            shear_rate: g,
            pressure: p,
            ..Default::default()
        });
        let achieved = r.shear_viscosity * g / p;
        ((achieved - tan).abs() < 1e-6 * tan && inertial_number > 1e-6).then_some(Self {
            inertial_number,
            phi,
            depth: col.total_mass() / (m.rho_s * phi),
            d: m.d,
            g_normal: col.g_normal,
        })
    }

    pub fn velocity(&self, z: f64) -> f64 {
        let h = self.depth;
        2.0 / 3.0 * self.inertial_number / self.d
            * (self.phi * self.g_normal).sqrt()
            * (h.powf(1.5) - (h - z).max(0.0).powf(1.5))
    }
}
