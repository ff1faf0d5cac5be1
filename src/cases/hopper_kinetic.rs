//! The kinetic-theory hopper (issue 11 items 3 and 5): the `[hopper]` geometry
//! with a kinetic-theory closure (GD99 with a frictional stress, as MFIX runs
//! hoppers) on the compressible 2D mode, discharging into a catch bin
//! ([`crate::fv::compressible_surface`]: φ → 0 above the free surface, the
//! outflow the mass that leaves the container through the orifice).
//!
//! The grid is the hopper's half container (the same [`Layout`]) with a catch
//! bin of `kinetic.catch_height` and a one-cell floor below it. Start: the fill
//! at uniform `kinetic.fill_phi` and Θ = [`THETA_MIN`], at rest, the orifice
//! open; the bed settles onto its frictional pressure as it starts to flow.
//!
//! Walls: the axis (mirror plane) is free-slip; the outer side no-slip or
//! free-slip; the floor, the bin and the hopper's mask faces no-slip (the
//! compressible mode's mask faces). A Coulomb wall is the incompressible mode's
//! (it needs the wall's pressure in the projection) and is refused here: the
//! frictional viscosity of the wall cells carries the wall friction. The
//! granular energy is adiabatic at every wall.
//!
//! A closure without a granular-energy equation (Chialvo–Sundaresan's algebraic
//! Θ) is refused by [`problem`] with a message naming why, and a
//! fill φ at or above the closure's φ limit (where g0 or the frictional pressure
//! diverge) by load.

use crate::cases::file::check_key;
use crate::cases::grid_fields::GridFields;
use crate::cases::hopper::{book_step, Accepted, HopperGeometry, HopperSpec, HopperWall, Layout};
use crate::cases::summary::HopperSummary;
use crate::cases::transient::{Ended, Moment, StepSample, Transient, TransientError};
use crate::closures::{Closure, ClosureKind, LocalState};
use crate::fv::compressible::{KineticFields, KineticFlow, OuterParams};
use crate::fv::compressible_surface::{CatchBin, DischargeStepper, StepLimits};
use crate::fv::discretise::Convection;
use crate::fv::energy::{EnergyWalls, SideEnergy};
use crate::fv::fields::{shear_rate, Fields};
use crate::fv::mesh::{Axis, Geometry, Mesh};
use crate::fv::momentum::{SideVelocity, VelocityBcs};
use crate::fv::staggered::Staggered;
use crate::input::{compact, Checker, InputError};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::path::Path;

/// Floor of Θ [m²/s²], and the fill's Θ at rest: the kinetic coefficients ∝ √Θ
/// vanish at Θ = 0. 1e-10 m²/s² is a fluctuation speed of 1e-5 m/s, 3e-5 of the
/// orifice speed √(gD) ≈ 0.3 m/s, so the static bed's kinetic stress is
/// negligible beside its frictional one.
pub const THETA_MIN: f64 = 1e-10;

/// φ of the vacuum above the fill and in the bin at t = 0: the GD99 coefficients
/// are defined on (0, φ_max) (at φ = 0 the linear solve sees non-finite
/// values), so the space the grains have left is a gas this dilute; it holds
/// 1e-6 of the fill's mass per volume, and the φ-correction never empties a cell
/// to exactly 0 (each iteration moves φ at most half way to 0, compressible.rs).
pub const VACUUM_PHI: f64 = 1e-6;

/// Courant number of the discharge: the TVD φ fluxes are explicit
/// (compressible.rs's `TransientParams` default).
const CFL: f64 = 0.5;
/// First step [s]: the bed at rest has no velocity scale; 1e-5 s is 3e-4 of the
/// free-fall time √(D/g) of a centimetre orifice.
const DT_FIRST: f64 = 1e-5;
/// Largest step [s]: 1/20 of that free-fall time, so a step never jumps the
/// orifice's start-up.
const DT_MAX: f64 = 1e-3;
/// A cell this close to the closure's φ limit (relative) counts as at it in an arrest's
/// message: the φ correction keeps cells a margin below the limit
/// (compressible.rs's `PHI_LIMIT_MARGIN`), so this is looser than that margin.
const AT_LIMIT: f64 = 0.999;
/// Smallest step a failing step may be cut to [s].
const DT_MIN: f64 = 1e-9;
/// Outer iterations per step and their tolerance (relative change of φ, Θ and u):
/// 1e-6 keeps the per-step mass change at round-off (continuity is conservative
/// in every iteration) while a step costs a handful of iterations.
const OUTER: OuterParams = OuterParams {
    max_iterations: 40,
    tolerance: 1e-6,
    relaxation: 1.0,
};
/// The bin counts as full where its rows' mean φ exceeds this (a heap, not falling grains).
const HEAP_PHI: f64 = 0.3;

/// `[hopper.kinetic]`: the keys only the kinetic-theory hopper has.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct KineticHopperSpec {
    /// Solids fraction of the fill at rest (uniform at t = 0).
    pub fill_phi: f64,
    /// Depth of the catch bin below the container's floor [m] (a whole number of cells).
    pub catch_height: f64,
}

/// A kinetic-theory hopper ready to run.
pub struct KineticHopper<'a> {
    spec: &'a HopperSpec,
    kinetic: KineticHopperSpec,
    closure: &'a dyn Closure,
    mesh: Mesh,
    layout: Layout,
    bin: CatchBin,
}

/// Build the kinetic hopper of a loaded case (the closure is not a rheology).
pub fn problem<'a>(
    spec: &'a HopperSpec,
    path: &Path,
    closure: &'a dyn Closure,
    layout: Layout,
) -> Result<Box<dyn Transient + 'a>, InputError> {
    let c = Checker::new(path, "hopper");
    if closure.kind() != ClosureKind::KineticTheory {
        return Err(c.error(
            "kinetic",
            closure.name(),
            format!(
                "closure `{}` has no granular-energy equation (kind {:?}: Θ is algebraic): the compressible 2D mode needs p(φ, Θ) with Θ transported; use GD99 with a frictional stress (closures/garzo-dufty-frictional.toml)",
                closure.name(),
                closure.kind()
            ),
        ));
    }
    let Some(kinetic) = spec.kinetic else {
        return Err(c.error(
            "kinetic",
            "(missing)",
            format!(
                "a kinetic-theory closure (`{}`) needs [hopper.kinetic] with fill_phi (the fill's solids fraction at rest) and catch_height (the catch bin's depth below the floor, m)",
                closure.name()
            ),
        ));
    };
    if let Some(p) = spec.rheology_phi {
        return Err(c.error(
            "rheology_phi",
            &compact(p),
            format!("a key of incompressible rheologies only (closure `{}` is kinetic-theory: φ is solved for): remove it", closure.name()),
        ));
    }
    check_key(path, "hopper.kinetic.fill_phi", kinetic.fill_phi)?;
    let limit = closure.phi_limit();
    if kinetic.fill_phi >= limit {
        return Err(c.error(
            "kinetic.fill_phi",
            &compact(kinetic.fill_phi),
            format!(
                "allowed range is (0, {}): closure `{}` has no state at or above φ = {} (g0 or its frictional pressure diverge there)",
                compact(limit),
                closure.name(),
                compact(limit)
            ),
        ));
    }
    check_key(path, "hopper.kinetic.catch_height", kinetic.catch_height)?;
    if let HopperWall::Coulomb { .. } = spec.walls.side {
        return Err(c.error(
            "walls.side.model",
            "coulomb",
            "a kinetic-theory hopper has no-slip or free-slip side walls (a Coulomb wall needs the incompressible mode's wall pressure; the frictional viscosity of the wall cells carries the friction)".to_owned(),
        ));
    }
    // The floor is a mask face above the catch bin, and the compressible mode's mask faces
    // are no-slip (`mask_wall: None` in `flow`): any other base model would be ignored.
    let base = match spec.walls.base {
        HopperWall::NoSlip {} => None,
        HopperWall::FreeSlip {} => Some("free-slip"),
        HopperWall::Coulomb { .. } => Some("coulomb"),
    };
    if let Some(model) = base {
        return Err(c.error(
            "walls.base.model",
            model,
            "a kinetic-theory hopper's floor is no-slip (allowed: no-slip)".to_owned(),
        ));
    }
    let delta = layout.delta;
    let rows = kinetic.catch_height / delta;
    let bin_rows = rows.round() as usize;
    if (rows - rows.round()).abs() > 1e-6 * rows.max(1.0) || bin_rows < 2 {
        return Err(c.error(
            "kinetic.catch_height",
            &compact(kinetic.catch_height),
            format!(
                "must be a whole number of at least 2 cells of Δ = {} m (it is {} cells)",
                compact(delta),
                compact(rows)
            ),
        ));
    }
    let bin = CatchBin {
        nx: layout.nx,
        bin_rows,
        orifice_cells: layout.orifice_cells,
    };
    let nz = bin_rows + 1 + layout.nz;
    let geometry = match spec.geometry {
        HopperGeometry::Planar => Geometry::Planar,
        HopperGeometry::Axisymmetric => Geometry::Axisymmetric,
    };
    let fail =
        |e: crate::fv::mesh::MeshError| c.error("width", &compact(spec.width), e.to_string());
    let mesh = Mesh::new(
        Axis::uniform(0.0, layout.nx as f64 * delta, layout.nx).map_err(fail)?,
        Axis::uniform(
            -((bin_rows + 1) as f64) * delta,
            layout.nz as f64 * delta,
            nz,
        )
        .map_err(fail)?,
        geometry,
    )
    .map_err(fail)?
    .with_mask(bin.mask(&layout.mask))
    .map_err(fail)?;
    Ok(Box::new(KineticHopper {
        spec,
        kinetic,
        closure,
        mesh,
        layout,
        bin,
    }))
}

impl KineticHopper<'_> {
    fn flow(&self) -> KineticFlow<'_> {
        let (nx, nz) = (self.mesh.nx(), self.mesh.nz());
        let bcs = VelocityBcs {
            west: SideVelocity::FreeSlip,
            east: self.spec.walls.side.side(nz),
            south: SideVelocity::wall(nx, 0.0),
            north: SideVelocity::wall(nx, 0.0),
        };
        KineticFlow {
            grid: Staggered::new(&self.mesh, bcs.periodic()),
            bcs,
            slip_walls: [None; 4],
            energy_walls: EnergyWalls {
                west: SideEnergy::Adiabatic,
                east: SideEnergy::Adiabatic,
                south: SideEnergy::Adiabatic,
                north: SideEnergy::Adiabatic,
            },
            closure: self.closure,
            gravity: [0.0, -self.spec.gravity],
            convection: Convection::VanLeer,
            theta_min: THETA_MIN,
            out_of_plane: None,
            mask_wall: None,
        }
    }

    fn stepper<'f>(
        &self,
        flow: &'f KineticFlow<'f>,
    ) -> Result<DischargeStepper<'f, 'f>, TransientError> {
        DischargeStepper::new(
            flow,
            self.bin.clone(),
            StepLimits {
                cfl: CFL,
                dt_first: DT_FIRST,
                dt_max: DT_MAX,
                dt_min: DT_MIN,
            },
            OUTER,
        )
        .map_err(|e| TransientError::State(e.to_string()))
    }

    /// Mass per solids volume: ρ_s, twice for the planar mirror.
    fn mass_per_volume(&self) -> f64 {
        self.closure.material().rho_s * self.spec.symmetry_factor()
    }

    fn velocity_unknowns(&self) -> usize {
        Staggered::new(&self.mesh, [false, false]).unknowns()
    }

    /// State vector [face velocities | p | φ | Θ].
    fn pack(&self, s: &KineticFields, x: &mut Vec<f64>) {
        x.clear();
        x.extend_from_slice(&s.flow.vel);
        x.extend_from_slice(&s.flow.p);
        x.extend_from_slice(&s.flow.phi);
        x.extend_from_slice(&s.theta);
    }

    /// The state of a vector of this problem (the runner checks a checkpoint's
    /// length against [`Transient::unknowns`] before it gets here).
    /// What the kinetic state says of an arrest. A container cell at the closure's φ limit
    /// freezes the φ correction — one factor for the whole grid, so that it conserves mass
    /// (compressible.rs) — once the flow pushes that cell further, which a pressure that stays
    /// finite at the limit allows (the seed stack's linearised g0 without a diverging
    /// frictional pressure: validation/hopper/README.md). Otherwise: the densest φ and the
    /// hottest Θ against the orifice's kinetic scale g D.
    fn arrest_state(&self, state: &KineticFields) -> String {
        let m = &self.mesh;
        let inside = (self.bin.container_start()..m.cells()).filter(|&c| m.mask()[c]);
        let (phi, theta) = inside.fold((0.0f64, 0.0f64), |(p, t), c| {
            (p.max(state.flow.phi[c]), t.max(state.theta[c]))
        });
        let limit = self.closure.phi_limit();
        if phi >= AT_LIMIT * limit {
            return format!(
                ": a cell of the container sits at φ = {phi:.4}, the closure's limit {limit:.4}, where its pressure stays finite (no divergence keeps φ below it), and the φ correction, one factor for the whole grid so that mass is conserved, cannot move while that cell is pushed further"
            );
        }
        format!(
            " (in the container φ ≤ {phi:.4}, the closure's limit {limit:.4}; Θ ≤ {theta:.2e} m²/s², {:.1e} of g D)",
            theta / (self.spec.gravity * self.spec.orifice)
        )
    }

    fn unpack(&self, x: &[f64]) -> KineticFields {
        let (nu, n) = (self.velocity_unknowns(), self.mesh.cells());
        KineticFields {
            flow: Fields {
                vel: x[..nu].to_vec(),
                p: x[nu..nu + n].to_vec(),
                phi: x[nu + n..nu + 2 * n].to_vec(),
                v: vec![0.0; n],
            },
            theta: x[nu + 2 * n..nu + 3 * n].to_vec(),
        }
    }
}

impl Transient for KineticHopper<'_> {
    fn cells(&self) -> usize {
        self.mesh.cells()
    }
    fn unknowns(&self) -> usize {
        self.velocity_unknowns() + 3 * self.mesh.cells()
    }
    fn end_time(&self) -> f64 {
        self.spec.stop.time
    }
    fn mass_unit(&self) -> &'static str {
        self.spec.geometry.mass_unit()
    }

    /// The fill at uniform φ and Θ_min below `fill_height` (whole cells up to the
    /// row holding the surface, that row by its filled fraction), [`VACUUM_PHI`] above
    /// and in the bin.
    fn start(&self) -> Moment {
        let flow = self.flow();
        let mut state = KineticFields::at_rest(&flow, VACUUM_PHI, THETA_MIN);
        let m = &self.mesh;
        let fill = self.kinetic.fill_phi;
        for k in self.bin.floor_row() + 1..m.nz() {
            let (lo, hi) = (
                m.z.centre(k) - 0.5 * m.z.width(k),
                m.z.centre(k) + 0.5 * m.z.width(k),
            );
            let filled = ((self.spec.fill_height - lo) / (hi - lo)).clamp(0.0, 1.0);
            for i in 0..m.nx() {
                if m.is_open(i, k) {
                    state.flow.phi[m.index(i, k)] = (fill * filled).max(VACUUM_PHI);
                }
            }
        }
        for (c, p) in state.flow.p.iter_mut().enumerate() {
            *p = if m.mask()[c] {
                self.closure
                    .response(&local(state.flow.phi[c], THETA_MIN))
                    .pressure
            } else {
                0.0
            };
        }
        let mass = self.mass_per_volume() * self.bin.container_volume(m, &state.flow.phi);
        let mut x = Vec::new();
        self.pack(&state, &mut x);
        Moment {
            time: 0.0,
            steps: 0,
            last_dt: None,
            mass,
            initial_mass: mass,
            discharged: 0.0,
            peak_rate: 0.0,
            state: x,
        }
    }

    fn evolve(
        &self,
        at: &mut Moment,
        observe: &mut dyn FnMut(&Moment, &StepSample) -> ControlFlow<()>,
    ) -> Result<Ended, TransientError> {
        let flow = self.flow();
        let mut state = self.unpack(&at.state);
        let mut run = self.stepper(&flow)?;
        run.time = at.time;
        run.last_dt = at.last_dt;
        let stop = self.spec.stop;
        let per_volume = self.mass_per_volume();
        let mut packed = Vec::with_capacity(at.state.len());
        loop {
            if run.time >= stop.time * (1.0 - 1e-12) {
                return Ok(Ended::Time);
            }
            if run.bin_level(&state, HEAP_PHI) >= 1.0 {
                return Err(TransientError::Step {
                    time: run.time,
                    message: format!(
                        "the heap in the catch bin has reached the floor: the outflow would be throttled (raise hopper.kinetic.catch_height above {} m)",
                        compact(self.kinetic.catch_height)
                    ),
                });
            }
            let step =
                run.step(&mut state, stop.time - run.time)
                    .map_err(|e| TransientError::Step {
                        time: run.time,
                        message: e.to_string(),
                    })?;
            let out = per_volume * step.outflow;
            self.pack(&state, &mut packed);
            std::mem::swap(&mut at.state, &mut packed);
            let sample = StepSample {
                dt: step.dt,
                rate: out / step.dt,
                courant: step.courant,
            };
            let step = Accepted {
                time: run.time,
                mass: per_volume * run.container_volume(&state),
                out,
            };
            let why = || self.arrest_state(&state);
            if let Some(end) = book_step(at, step, &sample, self.spec, observe, why)? {
                return Ok(end);
            }
        }
    }

    fn fields(&self, at: &Moment) -> GridFields {
        let flow = self.flow();
        let state = self.unpack(&at.state);
        let m = &self.mesh;
        let n = m.cells();
        let mut gamma = vec![0.0; n];
        shear_rate(&flow.grid, &flow.bcs, &state.flow.vel, &mut gamma);
        let material = self.closure.material();
        let (mut tau, mut inertial, mut mu_eff) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for c in (0..n).filter(|&c| m.mask()[c]) {
            let r = self.closure.response(&LocalState {
                shear_rate: gamma[c],
                ..local(state.flow.phi[c], state.theta[c])
            });
            tau[c] = r.shear_viscosity * gamma[c];
            let p = state.flow.p[c];
            if p > 0.0 {
                inertial[c] = gamma[c] * material.d / (p / material.rho_s).sqrt();
                mu_eff[c] = tau[c] / p;
            }
        }
        let velocity = state
            .flow
            .cell_velocity(&flow.grid)
            .iter()
            .map(|&[u, w]| [u, 0.0, w])
            .collect();
        let container: Vec<f64> = (0..n)
            .map(|c| f64::from(u8::from(c >= self.bin.container_start() && m.mask()[c])))
            .collect();
        GridFields {
            mesh: m.clone(),
            velocity,
            phi: state.flow.phi.clone(),
            p: state.flow.p.clone(),
            shear_rate: gamma,
            tau,
            inertial,
            mu_eff,
            extra: vec![("theta", state.theta), ("container", container)],
        }
    }

    fn summary(&self) -> HopperSummary {
        let l = &self.layout;
        HopperSummary {
            geometry: self.spec.geometry,
            width_m: self.spec.width,
            orifice_m: 2.0 * l.orifice_cells as f64 * l.delta,
            hopper_angle_deg: self.spec.hopper_angle_deg,
            fill_height_m: self.spec.fill_height,
            cell_size_m: l.delta,
            cells_x: self.mesh.nx(),
            cells_z: self.mesh.nz(),
            open_cells: self.mesh.mask().iter().filter(|&&o| o).count(),
            bulk_density_kg_per_m3: self.kinetic.fill_phi * self.closure.material().rho_s,
            grain_diameter_m: self.closure.material().d,
            half_domain: true,
        }
    }
}

fn local(phi: f64, theta: f64) -> LocalState {
    LocalState {
        phi,
        theta,
        ..LocalState::default()
    }
}
