//! Plane Couette shear cell: walls at z = 0 and z = H moving at −U and +U, a
//! given solids mass between them, optional gravity normal to the walls
//! (spec continuum.md "Shear cell").

use crate::cases::cell_masses;
use crate::cases::file::{CouetteSpec, GridSpec};
use crate::closures::Closure;
use crate::fv::boundary::{TopBc, WallBc};
use crate::fv::column::Column;

/// The column of a Couette case.
pub fn column<'a>(
    spec: &CouetteSpec,
    grid: &GridSpec,
    closure: &'a dyn Closure,
    phi_rheology: Option<f64>,
) -> Column<'a> {
    let wall = |velocity: f64| WallBc {
        velocity,
        slip: spec.slip,
        energy: spec.energy,
    };
    Column {
        closure,
        dm: cell_masses(spec.mass_per_area, grid.cells, grid.stretching),
        g_normal: spec.gravity,
        g_tangential: 0.0,
        bottom: wall(-spec.wall_speed),
        top: TopBc::Wall(wall(spec.wall_speed)),
        gap: Some(spec.gap),
        phi_rheology,
    }
}

/// Nominal shear rate 2U/H [1/s].
pub fn shear_rate(spec: &CouetteSpec) -> f64 {
    2.0 * spec.wall_speed / spec.gap
}

/// Time scale 1/γ̇ [s] of the pseudo-time steps.
pub fn time_scale(spec: &CouetteSpec) -> f64 {
    1.0 / shear_rate(spec)
}

/// Mean solids fraction m/(ρ_s H).
pub fn mean_phi(spec: &CouetteSpec, closure: &dyn Closure) -> f64 {
    spec.mass_per_area / (closure.material().rho_s * spec.gap)
}
