//! Run a case file: load and check it, build the closure and the column, solve
//! for the steady state, write profile.csv, summary.json, residuals.csv and
//! the VTK series (spec continuum.md "Output").

use crate::cases::checkpoint::{Checkpoint, FORMAT};
use crate::cases::file::{CaseFile, Start};
use crate::cases::output::{write_residuals, write_snapshot, ProfileTable};
use crate::cases::{chute, shear_cell};
use crate::closures::spec::ClosureSpec;
use crate::closures::{load_closure, simple_shear, Closure, ClosureFile, ClosureKind};
use crate::fv::boundary::{SlipBc, TopBc};
use crate::fv::column::{Column, Profile};
use crate::fv::solver::{solve_sequenced, SteadyParams};
use crate::input::InputError;
use crate::io::pvd::write_pvd;
use crate::provenance::Provenance;
use anyhow::Context;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How to run a case.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Output folder (created).
    pub out: PathBuf,
    /// `KEY=VALUE` overrides of the case file.
    pub sets: Vec<String>,
    /// Use this closure file instead of the case's.
    pub closure: Option<PathBuf>,
    /// Show a progress bar (it hides itself when stderr is not a terminal).
    pub progress: bool,
    /// Resume from this checkpoint (written by an earlier run of the same case).
    pub restart: Option<PathBuf>,
}

/// Where the iteration stands (for checkpoints).
#[derive(Clone, Copy, Debug)]
struct Tracker {
    iteration: usize,
    pseudo_time: f64,
    dt: f64,
    stage: usize,
    residual: f64,
}

/// The μ(I) closure of `path` with its shear-rate floor γ̇_min at `start`, `start`/10, …,
/// above the file's own value (the last stage, the case's closure, is not included).
fn floor_continuation(path: &Path, start: f64) -> Result<Vec<Box<dyn Closure>>, InputError> {
    let file = ClosureFile::load(path)?;
    let ClosureSpec::MuI(spec) = &file.spec else {
        return Ok(Vec::new());
    };
    let target = spec.mu_i.min_shear_rate;
    let mut out = Vec::new();
    let mut floor = start;
    while floor > 10.0 * target {
        let mut f = file.clone();
        if let ClosureSpec::MuI(m) = &mut f.spec {
            m.mu_i.min_shear_rate = floor;
        }
        out.push(f.build());
        floor *= 0.1;
    }
    Ok(out)
}

/// What a run produced.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub case: String,
    pub closure: String,
    pub table: ProfileTable,
    /// `None` when steady; the reason otherwise (the outputs hold the last state).
    pub failure: Option<String>,
    pub summary: serde_json::Value,
}

/// Merge `over` into `base` (tables recursively, other values replaced).
fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Load the closure, applying the case's `closure_overrides` through a copy
/// written to `out/closure.toml` (so the run records exactly what it used).
fn load_case_closure(
    case: &CaseFile,
    case_path: &Path,
    path: &Path,
    out: &Path,
) -> Result<(Box<dyn Closure>, PathBuf), InputError> {
    if case.closure_overrides.is_empty() {
        return Ok((load_closure(path)?, path.to_owned()));
    }
    let text = std::fs::read_to_string(path).map_err(|reason| InputError::Io {
        path: path.to_owned(),
        reason,
    })?;
    let mut table: toml::Table = crate::input::parse_toml(path, &text)?;
    merge(&mut table, &case.closure_overrides);
    let effective = out.join("closure.toml");
    let body = toml::to_string(&table).map_err(|e| InputError::Parse {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    let header = format!(
        "# {} with closure_overrides from {}\n",
        path.display(),
        case_path.display()
    );
    std::fs::write(&effective, header + &body).map_err(|reason| InputError::Write {
        path: effective.clone(),
        reason,
    })?;
    Ok((load_closure(&effective)?, effective))
}

/// The fixed φ of an incompressible rheology: the case's key, else the closure
/// file's `dilatancy.phi`; `None` for other closures and dilatant rheologies.
fn rheology_phi(
    closure: &dyn Closure,
    explicit: Option<f64>,
    case_path: &Path,
    key: &str,
) -> Result<Option<f64>, InputError> {
    if closure.kind() != ClosureKind::Rheology || closure.dilatancy_phi(0.1).is_some() {
        return Ok(None);
    }
    explicit
        .or_else(|| {
            closure
                .parameters()
                .pointer("/dilatancy/phi")
                .and_then(|v| v.as_f64())
        })
        .map(Some)
        .ok_or_else(|| InputError::Range {
            path: case_path.to_owned(),
            key: key.to_owned(),
            value: "missing".to_owned(),
            allowed: format!(
                "required for the incompressible rheology `{}`: a solids fraction in (0, 1)",
                closure.name()
            ),
        })
}

/// Johnson–Jackson slip needs g0 and Θ, which a μ(I) rheology does not have.
fn check_walls(col: &Column<'_>, case_path: &Path, key: &str) -> Result<(), InputError> {
    let mut walls = vec![col.bottom];
    if let TopBc::Wall(w) = col.top {
        walls.push(w);
    }
    let jj = walls
        .iter()
        .any(|w| matches!(w.slip, SlipBc::JohnsonJackson { .. }));
    if jj && col.closure.kind() == ClosureKind::Rheology {
        return Err(InputError::Range {
            path: case_path.to_owned(),
            key: key.to_owned(),
            value: "johnson-jackson".to_owned(),
            allowed: format!(
                "closure `{}` is a rheology without Θ: use no-slip or free-slip",
                col.closure.name()
            ),
        });
    }
    Ok(())
}

/// Run one case; see [`RunOptions`]. Input errors are `Err`; a run without a
/// steady state is `Ok` with `failure` set, after writing its outputs.
pub fn run_case(case_path: &Path, opts: &RunOptions) -> anyhow::Result<RunOutcome> {
    let start = Instant::now();
    let case = CaseFile::load(case_path, &opts.sets)?;
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("{}: cannot create the output folder", opts.out.display()))?;
    let closure_path = opts
        .closure
        .clone()
        .unwrap_or_else(|| case.closure_path(case_path));
    let (closure, closure_file) = load_case_closure(&case, case_path, &closure_path, &opts.out)?;
    let closure: &dyn Closure = closure.as_ref();

    let (col, dt_scale, wall_key) = match (&case.chute, &case.couette) {
        (Some(c), _) => {
            let phi = rheology_phi(closure, c.rheology_phi, case_path, "chute.rheology_phi")?;
            (
                chute::column(c, &case.grid, closure, phi),
                chute::time_scale(c, closure),
                "chute.base.slip",
            )
        }
        (_, Some(c)) => {
            let phi = rheology_phi(closure, c.rheology_phi, case_path, "couette.rheology_phi")?;
            (
                shear_cell::column(c, &case.grid, closure, phi),
                shear_cell::time_scale(c),
                "couette.slip",
            )
        }
        _ => unreachable!("CaseFile::load checks that one set-up is given"),
    };
    check_walls(&col, case_path, wall_key)?;
    if col.confined() && col.phi_rheology.is_some() {
        // Σ Δm/(ρ_s φ) = H holds or fails whatever the top pressure is.
        return Err(InputError::Range {
            path: case_path.to_owned(),
            key: "couette.rheology_phi".to_owned(),
            value: format!("{}", col.phi_rheology.unwrap_or(0.0)),
            allowed: format!(
                "closure `{}` is an incompressible rheology: between fixed walls its pressure is undetermined; use a dilatancy law φ(I)",
                closure.name()
            ),
        }
        .into());
    }
    let params = SteadyParams {
        tolerance: case.solver.tolerance,
        max_iterations: case.solver.max_iterations,
        dt_initial: case.solver.dt_fraction * dt_scale,
        ..SteadyParams::default()
    };

    let provenance = Provenance::now();
    let title = format!(
        "granflow case {} closure {} ({})",
        case.name,
        closure.name(),
        provenance.program
    );
    let material = *closure.material();
    let mut x = match case.solver.start {
        Start::Guess => col.initial_guess(),
        Start::Rest => col.rest_state(),
    };
    let theta_ref = x
        .iter()
        .skip(1)
        .step_by(3)
        .fold(0.0f64, |a, &b| a.max(b))
        .max(1e-300);
    let mut prof = Profile::default();
    let mut series: Vec<(f64, String)> = Vec::new();
    let snapshot = |prof: &mut Profile,
                    state: &[f64],
                    time: f64,
                    series: &mut Vec<(f64, String)>|
     -> anyhow::Result<()> {
        col.profile(state, prof);
        let name = format!("fields_{:04}.vtr", series.len());
        write_snapshot(
            &opts.out.join(&name),
            prof,
            &ProfileTable::from_profile(prof, &material),
            &title,
        )?;
        series.push((time, name));
        // The series file is rewritten with each snapshot, so a run that is killed
        // still leaves a readable series of what it wrote.
        write_pvd(&opts.out.join("fields.pvd"), series, &title)?;
        Ok(())
    };
    snapshot(&mut prof, &x, 0.0, &mut series)?;

    // Continuation stages: a μ(I) layer started at rest sits inside the viscous cap
    // τ = μ p γ̇/γ̇_min of its regularised law, far steeper than the flowing branch, and
    // Newton from there does not converge (validation/fv/README.md); lowering γ̇_min by
    // decades from the flow's own rate scale 1/t_ref to the file's value does.
    let stage_closures =
        if case.solver.start == Start::Rest && closure.kind() == ClosureKind::Rheology {
            floor_continuation(&closure_file, 1.0 / dt_scale)?
        } else {
            Vec::new()
        };
    let mut stages: Vec<Column<'_>> = stage_closures
        .iter()
        .map(|c| col.with_closure(c.as_ref()))
        .collect();
    stages.push(col.with_closure(closure));

    let mut at = Tracker {
        iteration: 0,
        pseudo_time: 0.0,
        dt: params.dt_initial,
        stage: 0,
        residual: f64::NAN,
    };
    if let Some(path) = &opts.restart {
        let c = Checkpoint::read(
            path,
            &case.name,
            closure.name(),
            col.cells(),
            col.unknowns(),
        )?;
        if c.stage >= stages.len() {
            return Err(InputError::Range {
                path: path.clone(),
                key: "stage".to_owned(),
                value: c.stage.to_string(),
                allowed: format!("0..{} (this run's continuation stages)", stages.len()),
            }
            .into());
        }
        x.copy_from_slice(&c.state);
        at = Tracker {
            iteration: c.iteration,
            pseudo_time: c.pseudo_time,
            dt: c.dt,
            stage: c.stage,
            residual: c.residual,
        };
    }
    let provenance_json = serde_json::to_value(&provenance)?;
    let checkpoint = |at: &Tracker, state: &[f64]| {
        Checkpoint {
            format: FORMAT.to_owned(),
            case: case.name.clone(),
            closure: closure.name().to_owned(),
            cells: col.cells(),
            stage: at.stage,
            iteration: at.iteration,
            pseudo_time: at.pseudo_time,
            dt: at.dt,
            residual: at.residual,
            state: state.to_vec(),
            provenance: provenance_json.clone(),
        }
        .write(&opts.out.join("checkpoint.json"))
    };

    let bar = if opts.progress {
        indicatif::ProgressBar::new((params.max_iterations * (stages.len() - at.stage)) as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} it, {msg}")
    {
        bar.set_style(style);
    }
    bar.set_prefix(format!("{} / {}", case.name, closure.name()));
    let every = case.output.snapshot_every;
    let checkpoint_every = case.output.checkpoint_every;
    let first_stage = at.stage;
    let mut history = Vec::new();
    let mut result = Ok(());
    let mut sequencing_levels = 0;
    let mut write_error: Option<anyhow::Error> = None;
    for (stage, stage_col) in stages.iter().enumerate().skip(first_stage) {
        let stage_params = SteadyParams {
            // A restart resumes its stage with the step it had reached.
            dt_initial: if stage == first_stage {
                at.dt
            } else {
                params.dt_initial
            },
            ..params
        };
        let (it0, t0) = (at.iteration, at.pseudo_time);
        at.stage = stage;
        let r = solve_sequenced(stage_col, &mut x, theta_ref, &stage_params, &mut |p| {
            // Counted here, not from p.iteration: a grid-sequenced retry starts its count again.
            at = Tracker {
                iteration: at.iteration + 1,
                pseudo_time: t0 + p.pseudo_time,
                dt: p.dt,
                stage,
                residual: p.residual,
            };
            bar.set_position(
                (at.iteration - it0 + (stage - first_stage) * params.max_iterations) as u64,
            );
            bar.set_message(format!("residual {:.2e}", p.residual));
            if write_error.is_some() {
                return;
            }
            if every > 0 && at.iteration % every == 0 {
                let mut pr = Profile::default();
                if let Err(e) = snapshot(&mut pr, p.state, at.pseudo_time, &mut series) {
                    write_error = Some(e);
                }
            }
            if checkpoint_every > 0 && at.iteration % checkpoint_every == 0 {
                if let Err(e) = checkpoint(&at, p.state) {
                    write_error = Some(e);
                }
            }
        });
        match r {
            Ok((info, levels)) => {
                history.extend(info.history);
                sequencing_levels = sequencing_levels.max(levels);
                at.pseudo_time = t0 + info.pseudo_time;
                at.residual = info.residual;
            }
            Err(e) => {
                history.extend_from_slice(e.history());
                result = Err(e);
                break;
            }
        }
    }
    bar.finish_and_clear();
    if let Some(e) = write_error {
        return Err(e);
    }
    // Always keep the last state, steady or not, so a run can be resumed or inspected.
    checkpoint(&at, &x)?;
    let wall_time = start.elapsed().as_secs_f64();
    let (iterations, pseudo_time) = (at.iteration, at.pseudo_time);
    let residual = history.last().copied().unwrap_or(at.residual);
    let failure = result.err().map(|e| {
        format!(
            "case `{}` with closure `{}`: {e}",
            case.name,
            closure.name()
        )
    });
    snapshot(&mut prof, &x, pseudo_time, &mut series)?;
    let table = ProfileTable::from_profile(&prof, &material);

    // Mass balance: Σ ρ_s φ_i Δz_i against the prescribed mass per area.
    let computed: f64 = (0..col.cells())
        .map(|i| material.rho_s * prof.phi[i] * prof.dz[i])
        .sum();
    let prescribed = case
        .chute
        .as_ref()
        .map(|c| c.mass_per_area)
        .or(case.couette.as_ref().map(|c| c.mass_per_area))
        .unwrap_or(0.0);
    let checks = checks(&case, &col, &prof);

    let header = vec![
        format!("{} {}", provenance.program, provenance.command.join(" ")),
        format!(
            "case {} ({}), closure {} ({})",
            case.name,
            case_path.display(),
            closure.name(),
            closure_file.display()
        ),
        match &failure {
            None => format!("steady: {iterations} iterations, scaled residual {residual:.3e}"),
            Some(f) => format!("NOT STEADY (last state): {f}"),
        },
    ];
    table.write_csv(&opts.out.join("profile.csv"), &header)?;
    write_residuals(&opts.out.join("residuals.csv"), &history)?;
    let summary = json!({
        "case": case.name,
        "case_file": case_path,
        "description": case.description,
        "closure": {
            "name": closure.name(),
            "file": closure_file,
            "kind": closure.kind(),
            "parameters": closure.parameters(),
        },
        "setup": case,
        "status": if failure.is_none() { "steady" } else { "no steady state" },
        "message": failure,
        "iterations": iterations,
        "grid_sequencing_levels": sequencing_levels,
        "final_residual": residual,
        "tolerance": params.tolerance,
        "residual_history": history,
        "pseudo_time_s": pseudo_time,
        "wall_time_s": wall_time,
        "mass_balance": {
            "prescribed_kg_per_m2": prescribed,
            "computed_kg_per_m2": computed,
            "relative_error": (computed - prescribed) / prescribed,
        },
        "layer_depth_m": prof.z_face.last().copied().unwrap_or(0.0),
        "top_pressure_pa": prof.p_top,
        "wall_slip_m_per_s": prof.slip,
        "checks": checks,
        "outputs": ["profile.csv", "residuals.csv", "fields.pvd", "summary.json"],
        "provenance": provenance,
    });
    std::fs::write(
        opts.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    Ok(RunOutcome {
        case: case.name.clone(),
        closure: closure.name().to_owned(),
        table,
        failure,
        summary,
    })
}

/// Reference solutions the case has: the Bagnold profile (μ(I) chute on a
/// no-slip base) and homogeneous simple shear (Couette cell without gravity).
fn checks(case: &CaseFile, col: &Column<'_>, prof: &Profile) -> serde_json::Value {
    let n = col.cells();
    if let Some(c) = &case.chute {
        // The fixed φ of an incompressible rheology, or the (uniform, since I = I_θ) φ(I) of a
        // dilatant one.
        let rheology_phi = col.phi_rheology.or_else(|| {
            (col.closure.kind() == ClosureKind::Rheology)
                .then(|| prof.phi.iter().sum::<f64>() / n as f64)
        });
        if let (Some(phi), SlipBc::NoSlip) = (rheology_phi, c.base.slip) {
            if let Some(b) = chute::Bagnold::for_column(col, phi) {
                let scale = b.velocity(b.depth);
                let err = (0..n)
                    .map(|i| (prof.u[i] - b.velocity(prof.z[i])).abs())
                    .fold(0.0, f64::max)
                    / scale;
                return json!({ "bagnold": { "exact": b, "surface_velocity_exact": scale, "max_relative_error": err } });
            }
        }
        return json!({});
    }
    if let Some(c) = &case.couette {
        if c.gravity == 0.0 {
            let phi = shear_cell::mean_phi(c, col.closure);
            let gamma = shear_cell::shear_rate(c);
            return match simple_shear::at_phi(col.closure, phi, gamma) {
                Ok(s) => {
                    let m = col.closure.material();
                    let stress = m.rho_s * (gamma * m.d).powi(2);
                    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
                    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(f64::MIN_POSITIVE);
                    let theta = s.theta_star.map(|t| t * (gamma * m.d).powi(2));
                    json!({ "homogeneous_shear": {
                        "reference": s,
                        "theta_relative_error": theta.map(|t| rel(mean(&prof.theta), t)),
                        "pressure_relative_error": rel(mean(&prof.p), s.p_star * stress),
                        "shear_stress_relative_error": rel(mean(&prof.tau), s.tau_star * stress),
                        "phi_max_deviation": prof.phi.iter().map(|p| (p - phi).abs()).fold(0.0, f64::max),
                    }})
                }
                Err(e) => json!({ "homogeneous_shear": { "error": e.to_string() } }),
            };
        }
    }
    json!({})
}
