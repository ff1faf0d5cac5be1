//! Time stepping of the 2D incompressible solver by a rotational incremental
//! pressure-correction (projection) scheme (Timmermans, Minev & van de Vosse,
//! Int. J. Numer. Meth. Fluids 22, 673, 1996; Guermond, Minev & Shen, CMAME
//! 195, 6011, 2006, §3.3), with backward Euler or BDF2 in time:
//!
//! 1. momentum with the old pressure, viscous terms implicit, convection and
//!    viscosity from the advecting velocity (uⁿ, or 2uⁿ − uⁿ⁻¹ in BDF2): u*;
//! 2. Poisson equation for the increment φ ([`PressureSolver`]), u = u* − (Δt/αρ)∇φ;
//! 3. pⁿ⁺¹ = pⁿ + φ − μ ∇·u* (the rotational term keeps the pressure free of the
//!    artificial boundary layer of the standard form, and is the Cahouet–Chabard
//!    preconditioner of the Stokes Schur complement, which makes the pseudo-time
//!    iteration of a steady problem converge in tens of steps at any Δt).
//!
//! The granular pressure of an incompressible μ(I) closure is this Lagrange
//! multiplier of ∇·u = 0, as in Lagrée, Staron & Popinet (J. Fluid Mech. 686,
//! 378, 2011); the viscosity μ(I) p/γ̇ is lagged by one step (Picard).
//!
//! 4. the out-of-plane component v (if any) with the same viscosity and the
//!    corrected mass fluxes ([`out_of_plane`]); γ̇ includes its gradients.
//!
//! Steady problems march in pseudo-time until the scaled steady momentum
//! residual max|b − A u − G p| / max(Σ|A_ij u_j| + |b_i|) over the free nodes
//! falls below the tolerance; the fixed point of the scheme is the discrete
//! steady solution, independent of Δt.

use crate::closures::{Closure, LocalState};
use crate::fv::discretise::{Convection, TimeTerm};
use crate::fv::fields::{shear_rate, Fields};
use crate::fv::linear::{LinearError, LuCache};
use crate::fv::momentum::{assemble, MomentumTerms, VelocityBcs};
use crate::fv::out_of_plane::{self, OutOfPlane};
use crate::fv::pressure::{PressureMethod, PressureSolver};
use crate::fv::staggered::Staggered;

/// What a rheology sees of one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellFlow {
    /// Cell centre (x, z) [m].
    pub position: (f64, f64),
    /// Shear rate γ̇ = √(2 S:S) [1/s].
    pub shear_rate: f64,
    /// Pressure [Pa].
    pub pressure: f64,
    /// Solids fraction.
    pub phi: f64,
}

/// The shear viscosity of the material, per cell.
pub trait Rheology: Sync {
    fn viscosity(&self, cell: &CellFlow) -> f64;
}

/// A Newtonian fluid of constant viscosity [Pa s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Newtonian(pub f64);

impl Rheology for Newtonian {
    fn viscosity(&self, _: &CellFlow) -> f64 {
        self.0
    }
}

/// A viscosity given as a function of position (manufactured solutions).
pub struct ViscosityField<F: Fn(f64, f64) -> f64 + Sync>(pub F);

impl<F: Fn(f64, f64) -> f64 + Sync> Rheology for ViscosityField<F> {
    fn viscosity(&self, cell: &CellFlow) -> f64 {
        (self.0)(cell.position.0, cell.position.1)
    }
}

/// The shear viscosity μ_s of a closure (for μ(I): μ(I) p/γ̇ with its floors).
pub struct ClosureRheology<'a>(pub &'a dyn Closure);

impl Rheology for ClosureRheology<'_> {
    fn viscosity(&self, cell: &CellFlow) -> f64 {
        self.0
            .response(&LocalState {
                phi: cell.phi,
                shear_rate: cell.shear_rate,
                pressure: cell.pressure,
                ..LocalState::default()
            })
            .shear_viscosity
    }
}

/// The problem: grid, conditions, material and forcing.
pub struct Flow<'a> {
    pub grid: Staggered<'a>,
    pub bcs: VelocityBcs,
    /// Bulk density ρ = ρ_s φ per cell [kg/m³].
    pub density: Vec<f64>,
    /// Gravity (g_x, g_z) [m/s²].
    pub gravity: [f64; 2],
    /// Extra body force per unit volume at each velocity node, or none.
    pub source: Option<Vec<f64>>,
    /// Convection scheme, or `None` for Stokes flow.
    pub convection: Option<Convection>,
    pub rheology: &'a dyn Rheology,
    /// (cell, value): the pressure level, which an incompressible flow in a
    /// closed or periodic domain leaves free, is fixed by this cell's pressure
    /// [Pa] (a rheology that depends on p needs it); `None` leaves it floating.
    pub pressure_level: Option<(usize, f64)>,
    /// The out-of-plane velocity component, if the flow carries one.
    pub out_of_plane: Option<OutOfPlane>,
    /// How the pressure equation is solved.
    pub pressure_method: PressureMethod,
}

/// Time discretisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeScheme {
    BackwardEuler,
    /// Second-order backward differences (the first step is backward Euler).
    Bdf2,
}

/// Parameters of a steady solve by pseudo-time stepping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProjectionParams {
    /// Pseudo-time step [s].
    pub dt: f64,
    /// Scaled steady momentum residual at which the state counts as steady.
    pub tolerance: f64,
    /// Largest number of steps.
    pub max_steps: usize,
}

impl Default for ProjectionParams {
    fn default() -> Self {
        Self {
            dt: 1.0,
            tolerance: 1e-9,
            max_steps: 2000,
        }
    }
}

/// What a steady solve did.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionInfo {
    pub steps: usize,
    /// Final scaled residual.
    pub residual: f64,
    /// Scaled residual before each step.
    pub history: Vec<f64>,
    /// Largest |∇·u| over the cells of the final state [1/s].
    pub max_divergence: f64,
}

/// Why a solve stopped.
#[derive(Debug, thiserror::Error)]
pub enum ProjectionError {
    #[error("no steady state after {steps} steps: scaled residual {residual:.3e} (tolerance {tolerance:.1e})")]
    NoConvergence {
        steps: usize,
        residual: f64,
        tolerance: f64,
        history: Vec<f64>,
    },
    #[error("linear solve failed at step {step}: {source}")]
    Linear {
        step: usize,
        #[source]
        source: LinearError,
    },
    #[error("step {step} produced non-finite values; the state is the last good one")]
    NonFinite { step: usize },
    #[error("interrupted at step {step} (scaled residual {residual:.3e}); the state is the last completed step")]
    Interrupted { step: usize, residual: f64 },
}

/// A time integrator of one [`Flow`].
pub struct Projection<'f, 'a> {
    flow: &'f Flow<'a>,
    dt: f64,
    scheme: TimeScheme,
    /// Pressure solvers for Δt/1 (backward Euler, first BDF2 step) and Δt/(3/2).
    euler: Option<PressureSolver>,
    bdf2: Option<PressureSolver>,
    /// uⁿ⁻¹ once a step has been taken.
    older: Option<Vec<f64>>,
    steps: usize,
    /// Symbolic LU of the momentum matrix (its pattern is fixed by the grid).
    momentum_lu: Option<LuCache>,
    viscosity: Vec<f64>,
    gamma: Vec<f64>,
    gamma_oop: Vec<f64>,
    div: Vec<f64>,
}

impl<'f, 'a> Projection<'f, 'a> {
    pub fn new(flow: &'f Flow<'a>, dt: f64, scheme: TimeScheme) -> Self {
        let cells = flow.grid.mesh.cells();
        Self {
            flow,
            dt,
            scheme,
            euler: None,
            bdf2: None,
            older: None,
            steps: 0,
            momentum_lu: None,
            viscosity: vec![0.0; cells],
            gamma: vec![0.0; cells],
            gamma_oop: vec![0.0; cells],
            div: vec![0.0; cells],
        }
    }

    /// Advance `state` by one step; returns the scaled steady residual of the
    /// state before the step. On error `state` is unchanged.
    pub fn step(&mut self, state: &mut Fields) -> Result<f64, ProjectionError> {
        let flow = self.flow;
        let s = &flow.grid;
        let step = self.steps;
        let linear = |source| ProjectionError::Linear { step, source };
        let bdf2 = self.scheme == TimeScheme::Bdf2 && self.older.is_some();
        let advecting: Vec<f64> = match (&self.older, bdf2) {
            (Some(older), true) => state
                .vel
                .iter()
                .zip(older)
                .map(|(a, b)| 2.0 * a - b)
                .collect(),
            _ => state.vel.clone(),
        };
        self.update_viscosity(&advecting, &state.p, state);
        let time = match (&self.older, bdf2) {
            (Some(older), true) => TimeTerm::Bdf2 {
                dt: self.dt,
                old: &state.vel,
                older,
            },
            _ => TimeTerm::BackwardEuler {
                dt: self.dt,
                old: &state.vel,
            },
        };
        let sys = assemble(
            s,
            &MomentumTerms {
                viscosity: &self.viscosity,
                density: &flow.density,
                gravity: flow.gravity,
                pressure: &state.p,
                source: flow.source.as_deref(),
                convection: flow.convection,
                advecting: &advecting,
            },
            &flow.bcs,
            &time,
        );
        let (r, scale) = sys.steady_residual(&state.vel);
        let residual = if scale > 0.0 { r / scale } else { 0.0 };
        let mut vel = sys
            .matrix
            .solve_cached(&sys.rhs, &mut self.momentum_lu)
            .map_err(linear)?;
        s.divergence(&vel, &mut self.div);
        let solver = if bdf2 {
            &mut self.bdf2
        } else {
            &mut self.euler
        };
        if solver.is_none() {
            let alpha = if bdf2 { 1.5 } else { 1.0 };
            *solver = Some(
                PressureSolver::new(s, &flow.density, self.dt / alpha, flow.pressure_method)
                    .map_err(linear)?,
            );
        }
        let phi = solver
            .as_mut()
            .expect("created above")
            .project(s, &mut vel, &self.div)
            .map_err(linear)?;
        let mask = s.mesh.mask();
        let mut p: Vec<f64> = (0..state.p.len())
            .map(|j| {
                if mask[j] {
                    state.p[j] + phi[j] - self.viscosity[j] * self.div[j]
                } else {
                    0.0
                }
            })
            .collect();
        if let Some((cell, value)) = flow.pressure_level {
            let shift = value - p[cell];
            for (pj, open) in p.iter_mut().zip(mask) {
                if *open {
                    *pj += shift;
                }
            }
        }
        if !(vel.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
            return Err(ProjectionError::NonFinite { step });
        }
        let mut residual = residual;
        let v = match &flow.out_of_plane {
            Some(oop) => {
                // v sees the new pressure: a μ(I) viscosity μ p/γ̇ from a state
                // that has no pressure yet (p = 0 at the start) would vanish.
                self.update_viscosity(&vel, &p, state);
                let (v, r) = out_of_plane::step(
                    s,
                    oop,
                    &self.viscosity,
                    &flow.density,
                    &vel,
                    &p,
                    &state.v,
                    self.dt,
                    flow.convection,
                )
                .map_err(linear)?;
                residual = residual.max(r);
                v
            }
            None => state.v.clone(),
        };
        if !v.iter().all(|x| x.is_finite()) {
            return Err(ProjectionError::NonFinite { step });
        }
        self.older = Some(std::mem::replace(&mut state.vel, vel));
        state.p = p;
        state.v = v;
        self.steps += 1;
        Ok(residual)
    }

    /// μ per cell from the rheology at velocity `vel` (and the state's v) and `pressure`.
    fn update_viscosity(&mut self, vel: &[f64], pressure: &[f64], state: &Fields) {
        let s = &self.flow.grid;
        let m = s.mesh;
        shear_rate(s, vel, &mut self.gamma);
        if let Some(oop) = &self.flow.out_of_plane {
            out_of_plane::shear_rate_squared(
                s,
                oop,
                &self.viscosity,
                pressure,
                &state.v,
                &mut self.gamma_oop,
            );
            for (g, o) in self.gamma.iter_mut().zip(&self.gamma_oop) {
                *g = (*g * *g + o).sqrt();
            }
        }
        for k in 0..m.nz() {
            for i in 0..m.nx() {
                let p = m.index(i, k);
                self.viscosity[p] = if m.is_open(i, k) {
                    self.flow.rheology.viscosity(&CellFlow {
                        position: (m.x.centre(i), m.z.centre(k)),
                        shear_rate: self.gamma[p],
                        pressure: pressure[p],
                        phi: state.phi[p],
                    })
                } else {
                    0.0
                };
            }
        }
    }

    /// Largest |∇·u| of a state.
    pub fn max_divergence(&mut self, state: &Fields) -> f64 {
        self.flow.grid.divergence(&state.vel, &mut self.div);
        self.div.iter().fold(0.0, |a, d| a.max(d.abs()))
    }
}

/// March `state` in pseudo-time (backward Euler) to the steady state.
pub fn steady(
    flow: &Flow<'_>,
    state: &mut Fields,
    params: &ProjectionParams,
) -> Result<ProjectionInfo, ProjectionError> {
    let mut integrator = Projection::new(flow, params.dt, TimeScheme::BackwardEuler);
    let mut history = Vec::new();
    for step in 0..params.max_steps {
        if crate::interrupt::requested() {
            return Err(ProjectionError::Interrupted {
                step,
                residual: history.last().copied().unwrap_or(f64::NAN),
            });
        }
        let r = integrator.step(state)?;
        history.push(r);
        if r < params.tolerance {
            let max_divergence = integrator.max_divergence(state);
            return Ok(ProjectionInfo {
                steps: step + 1,
                residual: r,
                history,
                max_divergence,
            });
        }
    }
    Err(ProjectionError::NoConvergence {
        steps: params.max_steps,
        residual: history.last().copied().unwrap_or(f64::NAN),
        tolerance: params.tolerance,
        history,
    })
}
