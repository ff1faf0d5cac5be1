//! The out-of-plane velocity component v(x, z) of the 2D solver: the downslope
//! velocity of a chute cross-section (x across the width, z in depth, flow
//! along y), driven by the out-of-plane gravity ρ g_y and carried by the
//! in-plane mass fluxes:
//!
//! ρ ∂v/∂t + ∇·(ρ u v) = ∇·(μ ∇v) + ρ g_y,
//!
//! the y-momentum of a flow uniform in y (τ_xy = μ ∂v/∂x, τ_zy = μ ∂v/∂z). It is
//! a cell-centred scalar solved by [`crate::fv::discretise`] with the same
//! viscosity μ as the in-plane momentum. Planar only: the swirl of an
//! axisymmetric flow needs the extra −μ v/r² and r-weighted stress terms, not
//! assembled yet. Solid cells of the mask are zero-flux walls for v, not
//! no-slip ones (discretise's wall rule); domain sides take any [`SideBcs`].

use crate::fv::boundary::{SideBc, SideBcs};
use crate::fv::discretise::{assemble, Convection, TimeTerm, Transport};
use crate::fv::linear::{Assembly, LinearError};
use crate::fv::momentum::mass_flux;
use crate::fv::staggered::{Dir, Staggered};

/// The out-of-plane component's conditions and driving force.
#[derive(Clone, Debug, PartialEq)]
pub struct OutOfPlane {
    /// Conditions on v per side (Value: no-slip wall speed, Flux(0): stress-free).
    pub bcs: SideBcs,
    /// Out-of-plane gravity g_y [m/s²] (g sin θ on a chute inclined at θ).
    pub gravity: f64,
}

/// In-plane mass fluxes ρ u A of every x-face and z-face, in discretise's layout.
fn fluxes(s: &Staggered<'_>, rho: &[f64], vel: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let m = s.mesh;
    let (nx, nz) = (m.nx(), m.nz());
    let mut fx = vec![0.0; (nx + 1) * nz];
    let mut fz = vec![0.0; nx * (nz + 1)];
    for k in 0..nz {
        for i in 0..=nx {
            fx[k * (nx + 1) + i] = mass_flux(s, rho, vel, Dir::X, i, k);
        }
    }
    for k in 0..=nz {
        for i in 0..nx {
            fz[k * nx + i] = mass_flux(s, rho, vel, Dir::Z, k, i);
        }
    }
    (fx, fz)
}

/// One implicit step of v (backward Euler, Δt): returns the new v and the
/// scaled steady residual of the old one, max|b − A v| / max(Σ|A_ij v_j| + |b_i|).
#[allow(clippy::too_many_arguments)]
pub fn step(
    s: &Staggered<'_>,
    oop: &OutOfPlane,
    viscosity: &[f64],
    rho: &[f64],
    vel: &[f64],
    v: &[f64],
    dt: f64,
    convection: Option<Convection>,
) -> Result<(Vec<f64>, f64), LinearError> {
    let (fx, fz) = match convection {
        Some(_) => fluxes(s, rho, vel),
        None => (
            vec![0.0; (s.mesh.nx() + 1) * s.mesh.nz()],
            vec![0.0; s.mesh.nx() * (s.mesh.nz() + 1)],
        ),
    };
    let source: Vec<f64> = rho.iter().map(|r| r * oop.gravity).collect();
    let t = Transport {
        diffusivity: viscosity,
        capacity: rho,
        x_flux: &fx,
        z_flux: &fz,
        source: &source,
        bcs: &oop.bcs,
        convection: convection.unwrap_or(Convection::Upwind),
    };
    let (a_s, b_s): (Assembly, Vec<f64>) = assemble(s.mesh, &t, &TimeTerm::Steady, v);
    let av = a_s.apply(v);
    let scale_terms = a_s.apply_abs(v);
    let (mut r, mut scale) = (0.0f64, 0.0f64);
    for p in 0..v.len() {
        if s.mesh.mask()[p] {
            r = r.max((b_s[p] - av[p]).abs());
            scale = scale.max(scale_terms[p] + b_s[p].abs());
        }
    }
    let (a, b) = assemble(s.mesh, &t, &TimeTerm::BackwardEuler { dt, old: v }, v);
    let next = a.solve(&b)?;
    Ok((next, if scale > 0.0 { r / scale } else { 0.0 }))
}

/// Mean of the squared face gradients of v in each direction per cell, the
/// out-of-plane part of 2 S:S = (∂v/∂x)² + (∂v/∂z)² (side faces from the side
/// condition: a wall value over the half cell, zero for a flux condition).
pub fn shear_rate_squared(s: &Staggered<'_>, bcs: &SideBcs, v: &[f64], out: &mut [f64]) {
    let m = s.mesh;
    for k in 0..m.nz() {
        for i in 0..m.nx() {
            let p = m.index(i, k);
            out[p] = 0.0;
            if !m.is_open(i, k) {
                continue;
            }
            for (d, along, across) in [(Dir::X, i, k), (Dir::Z, k, i)] {
                let mut sum = 0.0;
                for (step, high) in [(-1isize, false), (1, true)] {
                    let g = match s.neighbour(d, along, step) {
                        Some(q) => {
                            let nb = s.cell(d, q, across);
                            if m.mask()[nb] {
                                let f = if high { along + 1 } else { along };
                                (v[nb] - v[p]) / s.gap(d, f)
                            } else {
                                0.0
                            }
                        }
                        None => {
                            let side = match (d, high) {
                                (Dir::X, false) => &bcs.west,
                                (Dir::X, true) => &bcs.east,
                                (Dir::Z, false) => &bcs.south,
                                (Dir::Z, true) => &bcs.north,
                            };
                            match side {
                                SideBc::Value(values) => {
                                    (values[across] - v[p]) / (0.5 * s.axis(d).width(along))
                                }
                                SideBc::Flux(_) | SideBc::Periodic => 0.0,
                            }
                        }
                    };
                    sum += g * g;
                }
                out[p] += 0.5 * sum;
            }
        }
    }
}
