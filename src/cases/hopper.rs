//! Hopper and silo discharge (issue 11): a container of grains filled to a
//! height H drains under gravity through a centred orifice of width (or
//! diameter) D, on the 2D free-surface stepper ([`crate::fv::transient::FreeSurface`]:
//! geometric VOF between the material and air, variable-density projection).
//!
//! Geometry (the `[hopper]` table): planar (per unit depth) or axisymmetric,
//! flat-bottomed (a silo of width or diameter L) or with a wedge/cone of
//! half-angle θ_h from the vertical rising from the orifice edge until it meets
//! the width L. The grid covers one half of the container, x ∈ [0, L/2] from the
//! centre line: the axis of the axisymmetric case, the mirror plane of the planar
//! one (a free-slip side in both), so planar masses and rates are twice the half
//! domain's. Δ = L/(2 `grid.cells`), square cells; the hopper walls are a
//! staircase of solid (mask) cells.
//!
//! - Walls: the outer side (x = L/2) is `walls.side`, the floor (the south side
//!   beside the orifice) and the hopper's mask faces are `walls.base`; each is
//!   no-slip, free-slip or Coulomb μ_w (regularised at [`COULOMB_REGULARISATION`]).
//! - Outlet: the orifice's own bottom faces are a pressure outlet at the air's
//!   hydrostatic pressure (fv::momentum::Outlet). REPORT-vof.md measured the
//!   alternative, free fall through air to an outlet further down: the
//!   incompressible continuum then pulls the grains through the orifice with a
//!   tension of 5.6 % of ρgH (a siphon, which cohesionless grains cannot do) and
//!   the rate rises by 31 %; at the orifice the material carries no tension, the
//!   physical p = 0 of grains leaving freely, and nothing throttles the flow.
//!   The top side is open to air at p = 0 so air can enter as the grains leave.
//! - Start: at rest, lithostatic (`FreeSurface::hydrostatic`); the orifice opens
//!   at t = 0.
//! - Stop: at `stop.time`, or when the mass left falls to `stop.mass_left` of
//!   the initial mass, or (`stop.empty`) when the rate falls below
//!   [`EMPTY_RATE_FRACTION`] of its peak (a flat-bottomed silo keeps its
//!   stagnant corners, so "empty" is "no more discharge").
//!
//! An incompressible rheology (μ(I)) runs here; a kinetic-theory closure (GD99
//! with a frictional stress) runs the same geometry on the compressible mode with
//! a catch bin below the floor ([`crate::cases::hopper_kinetic`]), and a closure
//! without a granular-energy equation (Chialvo–Sundaresan) is refused there with
//! a message naming why.

use crate::cases::column::rheology_phi;
use crate::cases::file::check_key;
use crate::cases::grid_fields::GridFields;
use crate::cases::hopper_kinetic;
pub use crate::cases::hopper_kinetic::KineticHopperSpec;
use crate::cases::setup::CaseInput;
use crate::cases::summary::HopperSummary;
use crate::cases::transient::{
    Ended, Moment, StepSample, Transient, TransientError, TransientSetup,
};
use crate::closures::Closure;
use crate::fv::discretise::Convection;
use crate::fv::fields::Fields as State;
use crate::fv::interface::Vof;
use crate::fv::mesh::{Axis, Geometry, Mesh};
use crate::fv::momentum::{Outlet, SideVelocity, VelocityBcs, WallModel};
use crate::fv::pressure::PressureMethod;
use crate::fv::staggered::{Dir, Staggered};
use crate::fv::transient::{self, Air, ClosureRheology, FreeSurface, StepControl};
use crate::input::{compact, Checker, InputError};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::path::Path;

/// Air at 20 °C and 1 atm (ρ = 1.204 kg/m³, μ = 1.81e-5 Pa s, CRC Handbook),
/// the light phase above and around the grains (see `fv::transient::Air` for
/// why it is a fluid, not a void).
pub const AIR: Air = Air {
    density: 1.2,
    viscosity: 1.8e-5,
};

/// Regularisation speed of the Coulomb walls [m/s]: below it the wall sticks
/// (τ_w ∝ u_s). 1e-4 m/s is 1e-3 of a discharge's orifice speed √(gD) ≈ 0.3 m/s,
/// and the creep it allows a stuck block is measured in tests/fv2d_interface_outlets.rs.
pub const COULOMB_REGULARISATION: f64 = 1e-4;

/// Fewest cells across the half orifice: with one, the outlet's velocity
/// profile is a single value and the rate an O(1) error.
pub const MIN_ORIFICE_CELLS: usize = 2;

/// `stop.empty`: the discharge has stopped when the rate falls below this
/// fraction of its peak (the residual creep of the stagnant zones is far below it).
pub const EMPTY_RATE_FRACTION: f64 = 1e-3;

/// A discharge has arrested — not a finished run: the closure or the solver holds the fill
/// — when a step's rate falls below this fraction of the peak while more than
/// [`ARREST_MASS_FRACTION`] of the fill is still in the container. Six decades: a flowing
/// silo's rate fluctuates by tens of per cent, and the residual creep of stagnant zones
/// ([`COULOMB_REGULARISATION`]) only matters once the bulk has left.
pub const ARREST_RATE_FRACTION: f64 = 1e-6;
/// Above this fraction of the fill left, a vanishing rate is an arrest (below it, the end of
/// a discharge whose stagnant zones stay behind: `stop.empty`).
pub const ARREST_MASS_FRACTION: f64 = 0.5;

/// How far a length may be from a whole number of cells (relative), for the
/// orifice and the height to be resolved exactly rather than silently rounded.
const WHOLE_CELLS_TOLERANCE: f64 = 1e-6;

/// The `[hopper]` table of a case file.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HopperSpec {
    pub geometry: HopperGeometry,
    /// Container width (planar) or diameter (axisymmetric) L [m].
    pub width: f64,
    /// Orifice width (planar) or diameter (axisymmetric) D [m], centred.
    pub orifice: f64,
    /// Container height above the orifice [m] (the top is open to air).
    pub height: f64,
    /// Fill height above the orifice [m], flat surface, at rest.
    pub fill_height: f64,
    /// Hopper half-angle θ_h from the vertical [degrees]; absent: flat-bottomed silo.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hopper_angle_deg: Option<f64>,
    /// Gravity magnitude g [m/s²], along −z.
    pub gravity: f64,
    pub walls: HopperWalls,
    pub stop: HopperStop,
    /// Solids fraction of an incompressible rheology (default: the closure file's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rheology_phi: Option<f64>,
    /// The kinetic-theory hopper's own keys (required with a kinetic closure,
    /// refused with a rheology): [`crate::cases::hopper_kinetic`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kinetic: Option<KineticHopperSpec>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum HopperGeometry {
    /// Per unit depth: masses in kg/m, rates in kg/(m s).
    Planar,
    /// About the vertical axis: masses in kg, rates in kg/s.
    Axisymmetric,
}

impl HopperGeometry {
    /// Unit of a container's mass.
    pub fn mass_unit(self) -> &'static str {
        match self {
            HopperGeometry::Planar => "kg/m",
            HopperGeometry::Axisymmetric => "kg",
        }
    }
}

/// The walls: the outer vertical side and the base (floor or hopper walls).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HopperWalls {
    pub side: HopperWall,
    pub base: HopperWall,
}

/// A wall's tangential condition. (Johnson–Jackson walls need the kinetic-theory
/// mode's granular temperature; the kinetic hopper has it, but its walls are not
/// wired to `compressible::MaskWall` yet.)
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum HopperWall {
    NoSlip {},
    FreeSlip {},
    /// τ_w = μ_w p_w against the slip (Jop, Forterre & Pouliquen 2005).
    Coulomb {
        friction: f64,
    },
}

impl HopperWall {
    fn model(self) -> WallModel {
        match self {
            HopperWall::NoSlip {} => WallModel::NoSlip,
            HopperWall::FreeSlip {} => WallModel::FreeSlip,
            HopperWall::Coulomb { friction } => WallModel::Coulomb {
                friction,
                regularisation: COULOMB_REGULARISATION,
            },
        }
    }

    /// The side condition the momentum assembly pairs with the model.
    pub(crate) fn side(self, cells: usize) -> SideVelocity {
        match self {
            HopperWall::FreeSlip {} => SideVelocity::FreeSlip,
            _ => SideVelocity::wall(cells, 0.0),
        }
    }
}

/// When the run ends (whichever comes first).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HopperStop {
    /// Simulated time [s] (always given, so every run ends).
    pub time: f64,
    /// Stop when the mass left falls to this fraction of the initial mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_left: Option<f64>,
    /// Stop when the discharge has stopped (rate below EMPTY_RATE_FRACTION of its peak).
    #[serde(default)]
    pub empty: bool,
}

/// The grid of a hopper: the half container on square cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Cell size Δ [m].
    pub delta: f64,
    pub nx: usize,
    pub nz: usize,
    /// Cells across the half orifice (the outlet's cells 0..orifice_cells of the south side).
    pub orifice_cells: usize,
    /// Open cells (false: the solid of the hopper walls).
    pub mask: Vec<bool>,
}

/// Whole number of cells in `length` of cells `delta`, if it is one.
fn whole_cells(length: f64, delta: f64) -> Option<usize> {
    let n = length / delta;
    let r = n.round();
    ((n - r).abs() <= WHOLE_CELLS_TOLERANCE * r.max(1.0)).then_some(r as usize)
}

impl HopperSpec {
    /// Check the geometry against the grid (`cells` across the half width) and
    /// lay the grid out; every error names `hopper.<key>` of `path`.
    pub fn layout(&self, path: &Path, cells: usize) -> Result<Layout, InputError> {
        let c = Checker::new(path, "hopper");
        let check = |key: &str, v: f64| check_key(path, &format!("hopper.{key}"), v);
        check("width", self.width)?;
        check("gravity", self.gravity)?;
        check("stop.time", self.stop.time)?;
        if let Some(f) = self.stop.mass_left {
            check("stop.mass_left", f)?;
        }
        if let Some(phi) = self.rheology_phi {
            check("rheology_phi", phi)?;
        }
        check("orifice", self.orifice)?;
        if self.orifice >= self.width {
            return Err(c.error(
                "orifice",
                &compact(self.orifice),
                format!(
                    "allowed range is (0, {0}): the orifice must be narrower than the container, hopper.width = {0} m",
                    compact(self.width)
                ),
            ));
        }
        if let Some(theta) = self.hopper_angle_deg {
            check("hopper_angle_deg", theta)?;
        }
        for (key, wall) in [("side", self.walls.side), ("base", self.walls.base)] {
            if let HopperWall::Coulomb { friction } = wall {
                check(&format!("walls.{key}.friction"), friction)?;
            }
        }
        check("height", self.height)?;
        check("fill_height", self.fill_height)?;
        let delta = 0.5 * self.width / cells as f64;
        let orifice_cells = whole_cells(0.5 * self.orifice, delta)
            .filter(|&n| n >= MIN_ORIFICE_CELLS)
            .ok_or_else(|| {
                c.error(
                    "orifice",
                    &compact(self.orifice),
                    format!(
                        "must be a whole number of at least {} cells across the half orifice: D/2 = {} cells of Δ = L/(2 grid.cells) = {} m (use a multiple of 2Δ = {} m, or change grid.cells)",
                        MIN_ORIFICE_CELLS,
                        compact(0.5 * self.orifice / delta),
                        compact(delta),
                        compact(2.0 * delta)
                    ),
                )
            })?;
        let nz = whole_cells(self.height, delta)
            .filter(|&n| n >= 4)
            .ok_or_else(|| {
                c.error(
                    "height",
                    &compact(self.height),
                    format!(
                        "must be a whole number of at least 4 cells of Δ = {} m (it is {} cells)",
                        compact(delta),
                        compact(self.height / delta)
                    ),
                )
            })?;
        let nz_max = crate::cases::file::MAX_GRID_CELLS_2D / cells;
        if nz > nz_max {
            return Err(c.error(
                "height",
                &compact(self.height),
                format!(
                    "the grid would have {cells} × {nz} cells, more than {} = 512² (fewer grid.cells or a lower container)",
                    crate::cases::file::MAX_GRID_CELLS_2D
                ),
            ));
        }
        // Two rows of air above the fill, so the material never reaches the open top.
        let top = self.height - 2.0 * delta;
        if !(self.fill_height > 0.0 && self.fill_height <= top) {
            return Err(c.error(
                "fill_height",
                &compact(self.fill_height),
                format!(
                    "allowed range is (0, {}]: the fill must lie inside the container (height {} m) with 2 cells of air above it",
                    compact(top),
                    compact(self.height)
                ),
            ));
        }
        let half_orifice = orifice_cells as f64 * delta;
        let tan = self.hopper_angle_deg.map(|t| t.to_radians().tan());
        let mask = (0..nz * cells)
            .map(|p| {
                let (i, k) = (p % cells, p / cells);
                let x = (i as f64 + 0.5) * delta;
                // The wall line from the orifice edge at the floor, rising at θ_h:
                // a cell is open when its centre lies inside it half a row up.
                tan.is_none_or(|t| x < half_orifice + k as f64 * delta * t)
            })
            .collect();
        Ok(Layout {
            delta,
            nx: cells,
            nz,
            orifice_cells,
            mask,
        })
    }

    /// Mass and rate per half domain → per container.
    pub(crate) fn symmetry_factor(&self) -> f64 {
        match self.geometry {
            HopperGeometry::Planar => 2.0,
            HopperGeometry::Axisymmetric => 1.0,
        }
    }
}

/// A hopper ready to run.
pub struct HopperProblem<'a> {
    spec: &'a HopperSpec,
    closure: &'a dyn Closure,
    mesh: Mesh,
    layout: Layout,
    /// Solids fraction of the incompressible material.
    phi: f64,
}

impl TransientSetup for HopperSpec {
    fn table(&self) -> &'static str {
        "hopper"
    }
    fn problem<'a>(&'a self, input: &CaseInput<'a>) -> Result<Box<dyn Transient + 'a>, InputError> {
        problem(self, input)
    }
}

/// Build the hopper of a loaded case.
fn problem<'a>(
    spec: &'a HopperSpec,
    input: &CaseInput<'a>,
) -> Result<Box<dyn Transient + 'a>, InputError> {
    let closure = input.closure;
    let Some(phi) = rheology_phi(input, spec.rheology_phi, "hopper.rheology_phi")? else {
        // GD99 + friction (or a refusal naming why) on the compressible mode.
        let layout = spec.layout(input.case_path, input.case.grid.cells)?;
        return hopper_kinetic::problem(spec, input.case_path, closure, layout);
    };
    if spec.kinetic.is_some() {
        return Err(Checker::new(input.case_path, "hopper").error(
            "kinetic",
            "(given)",
            format!(
                "[hopper.kinetic] is for kinetic-theory closures; closure `{}` is an incompressible rheology: remove the table",
                closure.name()
            ),
        ));
    }
    let layout = spec.layout(input.case_path, input.case.grid.cells)?;
    let geometry = match spec.geometry {
        HopperGeometry::Planar => Geometry::Planar,
        HopperGeometry::Axisymmetric => Geometry::Axisymmetric,
    };
    let fail = |e: crate::fv::mesh::MeshError| InputError::Range {
        path: input.case_path.to_owned(),
        key: "hopper.width".to_owned(),
        value: compact(spec.width),
        allowed: e.to_string(),
    };
    let (nx, nz, d) = (layout.nx, layout.nz, layout.delta);
    let mesh = Mesh::new(
        Axis::uniform(0.0, nx as f64 * d, nx).map_err(fail)?,
        Axis::uniform(0.0, nz as f64 * d, nz).map_err(fail)?,
        geometry,
    )
    .map_err(fail)?
    .with_mask(layout.mask.clone())
    .map_err(fail)?;
    Ok(Box::new(HopperProblem {
        spec,
        closure,
        mesh,
        layout,
        phi,
    }))
}

impl HopperProblem<'_> {
    /// Bulk density ρ_b = φ ρ_s of the material.
    fn density(&self) -> f64 {
        self.phi * self.closure.material().rho_s
    }

    /// Mass per material volume of the half domain: ρ_b, twice for the planar mirror.
    fn mass_per_volume(&self) -> f64 {
        self.density() * self.spec.symmetry_factor()
    }

    fn flow<'f>(&'f self, rheology: &'f ClosureRheology<'f>) -> transient::Flow<'f> {
        let (nx, nz) = (self.mesh.nx(), self.mesh.nz());
        let walls = self.spec.walls;
        let bcs = VelocityBcs {
            // The axis, or the planar mirror plane.
            west: SideVelocity::FreeSlip,
            east: walls.side.side(nz),
            south: walls.base.side(nx),
            north: SideVelocity::wall(nx, 0.0),
        };
        transient::Flow {
            grid: Staggered::new(&self.mesh, bcs.periodic()),
            bcs,
            density: vec![self.density(); self.mesh.cells()],
            gravity: [0.0, -self.spec.gravity],
            source: None,
            convection: Some(Convection::VanLeer),
            rheology,
            pressure_level: None,
            out_of_plane: None,
            // Multigrid, cost ~linear in the cells (benches/hopper.rs), with
            // the pressure tight enough to keep the mass at round-off.
            pressure_method: PressureMethod::free_surface(),
        }
    }

    /// The bottom outlet under the orifice (at the air's hydrostatic pressure
    /// below the open top) and the open top.
    fn outlets(&self) -> Vec<Outlet> {
        let height = self.mesh.z.length();
        vec![
            Outlet {
                axis: Dir::Z,
                high: false,
                cells: 0..self.layout.orifice_cells,
                pressure: AIR.density * self.spec.gravity * height,
            },
            Outlet {
                axis: Dir::Z,
                high: true,
                cells: 0..self.mesh.nx(),
                pressure: 0.0,
            },
        ]
    }

    fn velocity_unknowns(&self) -> usize {
        Staggered::new(&self.mesh, [false, false]).unknowns()
    }

    /// State vector [face velocities | p | fraction].
    fn pack(&self, s: &State, fraction: &[f64], x: &mut Vec<f64>) {
        x.clear();
        x.extend_from_slice(&s.vel);
        x.extend_from_slice(&s.p);
        x.extend_from_slice(fraction);
    }

    fn unpack(&self, x: &[f64]) -> (State, Vec<f64>) {
        let (nu, n) = (self.velocity_unknowns(), self.mesh.cells());
        let state = State {
            vel: x[..nu].to_vec(),
            p: x[nu..nu + n].to_vec(),
            phi: vec![self.phi; n],
            v: vec![0.0; n],
        };
        (state, x[nu + n..nu + 2 * n].to_vec())
    }

    fn stepper<'f, 'a>(&self, flow: &'f transient::Flow<'a>, vof: Vof) -> FreeSurface<'f, 'a> {
        let mut run = FreeSurface::new(flow, vof, AIR, StepControl::default());
        run.outlets = self.outlets();
        run.mask_wall = self.spec.walls.base.model();
        run.side_walls = [
            WallModel::FreeSlip,
            self.spec.walls.side.model(),
            self.spec.walls.base.model(),
            WallModel::NoSlip,
        ];
        run
    }
}

/// A discharge that stopped with most of its fill in the container ([`ARREST_RATE_FRACTION`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Arrest {
    pub rate: f64,
    pub peak: f64,
    /// Fraction of the initial mass still in the container.
    pub left: f64,
}

impl Arrest {
    /// The one-line message of the run's error; `why` is what the problem can say about
    /// its state (empty when nothing more is known).
    pub fn message(&self, unit: &str, why: &str) -> String {
        format!(
            "the discharge has arrested with {:.1} % of the fill in the container: the rate fell to {:.3e} {unit}/s, below {ARREST_RATE_FRACTION:e} of its peak {:.3e}{why}; the last state is kept",
            100.0 * self.left,
            self.rate,
            self.peak
        )
    }
}

/// An accepted discharge step: its end time, the mass in the container after it and the
/// mass `out` that left during it.
pub(crate) struct Accepted {
    pub time: f64,
    pub mass: f64,
    pub out: f64,
}

/// Book an accepted discharge step into `at` (whose state the caller has packed):
/// the time, the mass in the container, the discharged mass and the peak rate; show
/// it to `observe`; and say whether the run ends here (stopped by the observer,
/// `stop.mass_left` reached, or `stop.empty`'s rate below [`EMPTY_RATE_FRACTION`] of
/// the peak) or has arrested ([`Arrest`]: an error of the run, whose message adds what
/// `why` says of the state). The μ(I) and kinetic hoppers share it.
pub(crate) fn book_step(
    at: &mut Moment,
    step: Accepted,
    sample: &StepSample,
    spec: &HopperSpec,
    observe: &mut dyn FnMut(&Moment, &StepSample) -> ControlFlow<()>,
    why: impl FnOnce() -> String,
) -> Result<Option<Ended>, TransientError> {
    let Accepted { time, mass, out } = step;
    let stop = &spec.stop;
    at.time = time;
    at.steps += 1;
    at.last_dt = Some(sample.dt);
    at.mass = mass;
    at.discharged += out;
    at.peak_rate = at.peak_rate.max(sample.rate);
    if observe(at, sample).is_break() {
        return Ok(Some(Ended::Stopped));
    }
    if stop
        .mass_left
        .is_some_and(|f| at.mass <= f * at.initial_mass)
    {
        return Ok(Some(Ended::MassLeft));
    }
    let left = at.mass / at.initial_mass;
    if sample.rate < ARREST_RATE_FRACTION * at.peak_rate && left > ARREST_MASS_FRACTION {
        let arrest = Arrest {
            rate: sample.rate,
            peak: at.peak_rate,
            left,
        };
        return Err(TransientError::Step {
            time,
            message: arrest.message(spec.geometry.mass_unit(), &why()),
        });
    }
    if stop.empty && sample.rate < EMPTY_RATE_FRACTION * at.peak_rate {
        return Ok(Some(Ended::Empty));
    }
    Ok(None)
}

impl Transient for HopperProblem<'_> {
    fn cells(&self) -> usize {
        self.mesh.cells()
    }
    fn unknowns(&self) -> usize {
        self.velocity_unknowns() + 2 * self.mesh.cells()
    }
    fn end_time(&self) -> f64 {
        self.spec.stop.time
    }
    fn mass_unit(&self) -> &'static str {
        self.spec.geometry.mass_unit()
    }

    /// At rest, filled to `fill_height` (exact layer), lithostatic pressure.
    fn start(&self) -> Moment {
        let rheology = ClosureRheology(self.closure);
        let flow = self.flow(&rheology);
        let vof = Vof::layer(&self.mesh, self.spec.fill_height);
        let mut state = State::at_rest(&flow.grid, self.phi);
        let run = self.stepper(&flow, vof);
        run.hydrostatic(&mut state, 0.0);
        let mass = self.mass_per_volume() * run.material_volume();
        let mut x = Vec::new();
        self.pack(&state, &run.vof.fraction, &mut x);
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
        let rheology = ClosureRheology(self.closure);
        let flow = self.flow(&rheology);
        let (mut state, fraction) = self.unpack(&at.state);
        let vof = Vof::new(&self.mesh, fraction)
            .map_err(|e| TransientError::State(e.to_string()))?
            .with_steps(at.steps);
        let mut run = self.stepper(&flow, vof);
        run.time = at.time;
        run.set_last_dt(at.last_dt);
        let stop = self.spec.stop;
        let per_volume = self.mass_per_volume();
        let mut packed = Vec::with_capacity(at.state.len());
        loop {
            if run.time >= stop.time * (1.0 - 1e-12) {
                return Ok(Ended::Time);
            }
            // The last step lands on the stop time.
            let saved = run.control.dt_max;
            run.control.dt_max = saved.min(stop.time - run.time);
            let result = run.step(&mut state);
            run.control.dt_max = saved;
            let step = result.map_err(|e| TransientError::Step {
                time: run.time,
                message: e.to_string(),
            })?;
            let out = per_volume * step.outflow;
            self.pack(&state, &run.vof.fraction, &mut packed);
            std::mem::swap(&mut at.state, &mut packed);
            let sample = StepSample {
                dt: step.dt,
                rate: out / step.dt,
                courant: step.courant,
            };
            let step = Accepted {
                time: run.time,
                mass: per_volume * run.material_volume(),
                out,
            };
            let booked = book_step(at, step, &sample, self.spec, observe, String::new);
            if let Some(end) = booked? {
                return Ok(end);
            }
        }
    }

    fn fields(&self, at: &Moment) -> GridFields {
        let rheology = ClosureRheology(self.closure);
        let flow = self.flow(&rheology);
        let (state, fraction) = self.unpack(&at.state);
        let mut g = GridFields::new(&flow.grid, &flow.bcs, None, self.closure, &state);
        // The mixture's solids fraction φ f; the closure's stress measures only
        // where the cell is mostly material (in air they would be the air's).
        for (c, &f) in fraction.iter().enumerate() {
            g.phi[c] = self.phi * f;
            if f <= 0.5 {
                g.tau[c] = 0.0;
                g.inertial[c] = 0.0;
                g.mu_eff[c] = 0.0;
            }
        }
        g.extra.push(("fraction", fraction));
        g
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
            cells_x: l.nx,
            cells_z: l.nz,
            open_cells: l.mask.iter().filter(|&&m| m).count(),
            bulk_density_kg_per_m3: self.density(),
            grain_diameter_m: self.closure.material().d,
            half_domain: true,
        }
    }
}
