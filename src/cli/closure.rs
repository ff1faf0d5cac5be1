//! `granflow closure shear | coeffs | plot`: evaluate, solve and compare closures
//! in homogeneous steady simple shear.

use crate::closures::kinetic_stack::KineticStack;
use crate::closures::simple_shear::{self, ShearState};
use crate::closures::spec::{ClosureFile, ClosureSpec};
use crate::closures::{Closure, ClosureKind};
use crate::input::{compact, cut, Interval};
use crate::io::paths;
use crate::io::plot::{self, Figure, Panel, Series};
use crate::provenance::Provenance;
use anyhow::bail;
use clap::{Args, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};

#[derive(Debug, Subcommand)]
pub enum ClosureCommand {
    /// Steady homogeneous simple shear: solve Γ = γ̇τ for Θ at each φ (kinetic
    /// closures), or τ/p and φ(I) at each inertial number I (μ(I) rheologies).
    Shear(ShearArgs),
    /// Dimensionless Garzó–Dufty coefficients at one (φ, e).
    Coeffs(CoeffsArgs),
    /// Plot Θ* and p* against φ, τ/p and φ against I, for one or more closures.
    Plot(PlotArgs),
}

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum Format {
    Json,
    Csv,
    Table,
}

#[derive(Debug, Args)]
pub struct ShearArgs {
    /// Closure file (TOML, see closures/).
    #[arg(long)]
    pub closure: PathBuf,
    /// Solids fraction: a value or start:stop:step, inside (0, φ_max) of the closure.
    #[arg(
        long,
        required_unless_present = "inertial_number",
        conflicts_with = "inertial_number"
    )]
    pub phi: Option<String>,
    /// Inertial number I (μ(I) rheologies): a value or start:stop:step, in (0, 100].
    #[arg(long)]
    pub inertial_number: Option<String>,
    /// Override the closure's restitution coefficient.
    #[arg(long)]
    pub e: Option<f64>,
    /// Override the closure's interparticle friction.
    #[arg(long)]
    pub mu: Option<f64>,
    /// Shear rate γ̇ [1/s], in [1e-6, 1e6]; matters only for closures with
    /// dimensional parts.
    #[arg(long, default_value_t = 1.0)]
    pub shear_rate: f64,
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Also write the results with their provenance (program, command, closure
    /// file and parameters) to this JSON file.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CoeffsArgs {
    /// Closure file (a kinetic-theory stack; its g0 model is used).
    #[arg(long)]
    pub closure: PathBuf,
    /// Solids fraction, inside (0, φ_max) of the closure.
    #[arg(long)]
    pub phi: f64,
    /// Restitution coefficient (default: the closure file's).
    #[arg(long)]
    pub e: Option<f64>,
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Closure files to compare (repeat the flag).
    #[arg(long, required = true)]
    pub closure: Vec<PathBuf>,
    /// Output figure, .svg or .png (missing folders are created).
    #[arg(long)]
    pub out: PathBuf,
    /// Solids-fraction range start:stop:step (default: 0.01 up to just below each
    /// closure's packing limit φ_max). μ(I) rheologies are swept in I instead.
    #[arg(long)]
    pub phi: Option<String>,
    /// Override the restitution coefficient of every closure.
    #[arg(long)]
    pub e: Option<f64>,
    /// Override the interparticle friction of every closure.
    #[arg(long)]
    pub mu: Option<f64>,
}

pub fn run(c: ClosureCommand) -> anyhow::Result<()> {
    match c {
        ClosureCommand::Shear(a) => shear(a),
        ClosureCommand::Coeffs(a) => coeffs(a),
        ClosureCommand::Plot(a) => plot(a),
    }
}

/// Shear rates `closure shear` accepts [1/s]: with d and ρ_s in their ranges this
/// keeps (γ̇d)² and every stress scale well inside f64 (1e-200 or ∞ would not).
const SHEAR_RATE_RANGE: Interval = Interval::closed(1e-6, 1e6);
/// Most points a range may expand to.
const MAX_POINTS: usize = 1_000_000;

/// Parse a value or an inclusive `start:stop:step` range given to `--{flag}`;
/// every part must be a finite number.
pub fn parse_range(flag: &str, spec: &str) -> anyhow::Result<Vec<f64>> {
    let shown = cut(spec);
    let parts: Vec<&str> = spec.split(':').collect();
    let num = |s: &str| -> anyhow::Result<f64> {
        let v = s.trim().parse::<f64>().map_err(|_| {
            anyhow::anyhow!(
                "--{flag} `{shown}`: `{}` is not a number (expected V or start:stop:step)",
                cut(s)
            )
        })?;
        if !v.is_finite() {
            bail!("--{flag} `{shown}`: `{}` is not a finite number", cut(s));
        }
        Ok(v)
    };
    match parts.as_slice() {
        [v] => Ok(vec![num(v)?]),
        [a, b, s] => {
            let (a, b, s) = (num(a)?, num(b)?, num(s)?);
            if s <= 0.0 || b < a {
                bail!("--{flag} `{shown}`: need start <= stop and step > 0");
            }
            // Inclusive of stop up to rounding: n = floor((b − a)/s + 1e-9).
            let n = (b - a) / s + 1e-9;
            if n >= MAX_POINTS as f64 {
                bail!("--{flag} `{shown}`: more than a million points");
            }
            Ok((0..=n.floor() as usize).map(|i| a + i as f64 * s).collect())
        }
        _ => bail!("--{flag} `{shown}`: expected a value or start:stop:step"),
    }
}

fn load(path: &Path, e: Option<f64>, mu: Option<f64>) -> anyhow::Result<ClosureFile> {
    let file = ClosureFile::load(path)?.with_material(e, mu)?;
    file.warn_if_interpolated();
    Ok(file)
}

fn solve(
    file: &ClosureFile,
    closure: &dyn Closure,
    phi: f64,
    rate: f64,
) -> anyhow::Result<ShearState> {
    simple_shear::at_phi(closure, phi, rate)
        .map_err(|e| anyhow::anyhow!("{}: --phi: {e}", file.path.display()))
}

fn solve_at_i(
    file: &ClosureFile,
    closure: &dyn Closure,
    i: f64,
    rate: f64,
) -> anyhow::Result<ShearState> {
    simple_shear::at_inertial_number(closure, i, rate)
        .map_err(|e| anyhow::anyhow!("{}: --inertial-number: {e}", file.path.display()))
}

fn shear(a: ShearArgs) -> anyhow::Result<()> {
    if !SHEAR_RATE_RANGE.contains(a.shear_rate) {
        bail!(
            "--shear-rate {}: allowed range is {SHEAR_RATE_RANGE} 1/s",
            compact(a.shear_rate)
        );
    }
    let file = load(&a.closure, a.e, a.mu)?;
    let closure = file.build();
    let states = match (&a.phi, &a.inertial_number) {
        (Some(phi), _) => parse_range("phi", phi)?
            .into_iter()
            .map(|phi| solve(&file, closure.as_ref(), phi, a.shear_rate))
            .collect::<anyhow::Result<Vec<_>>>()?,
        (None, Some(i)) => parse_range("inertial-number", i)?
            .into_iter()
            .map(|i| solve_at_i(&file, closure.as_ref(), i, a.shear_rate))
            .collect::<anyhow::Result<Vec<_>>>()?,
        (None, None) => bail!("give --phi or --inertial-number"),
    };
    print!("{}", format_states(&states, a.format));
    let densest = states
        .iter()
        .map(|s| s.phi)
        .fold(f64::NEG_INFINITY, f64::max);
    if let Some(note) = file.extrapolation_note(densest) {
        eprintln!("warning: {note}");
    }
    if let Some(out) = &a.out {
        let record = serde_json::json!({
            "provenance": Provenance::now(),
            "closure_file": file.path,
            "closure": closure.parameters(),
            "shear_rate": a.shear_rate,
            "states": states,
        });
        paths::write_file(out, serde_json::to_string_pretty(&record)? + "\n")?;
    }
    Ok(())
}

/// Render solved states as JSON, CSV (missing values empty) or an aligned
/// table (missing values "-"). Missing: Θ, g0, e, μ of a μ(I) rheology.
pub fn format_states(states: &[ShearState], format: Format) -> String {
    const HEAD: [&str; 9] = [
        "phi",
        "e",
        "mu",
        "g0",
        "theta_star",
        "p_star",
        "tau_star",
        "stress_ratio",
        "inertial_number",
    ];
    let missing = if format == Format::Csv { "" } else { "-" };
    let opt = |v: Option<f64>| v.map_or_else(|| missing.to_owned(), |x| format!("{x:.6}"));
    let row = |s: &ShearState| {
        [
            format!("{:.6}", s.phi),
            opt(s.e),
            opt(s.mu),
            opt(s.g0),
            opt(s.theta_star),
            format!("{:.6e}", s.p_star),
            format!("{:.6e}", s.tau_star),
            format!("{:.6}", s.stress_ratio),
            format!("{:.6}", s.inertial_number),
        ]
    };
    match format {
        Format::Json => {
            serde_json::to_string_pretty(states).expect("plain numbers serialise") + "\n"
        }
        Format::Csv => {
            let mut out = HEAD.join(",") + "\n";
            for s in states {
                out += &(row(s).join(",") + "\n");
            }
            out
        }
        Format::Table => {
            let mut out = HEAD.iter().map(|h| format!("{h:>16}")).collect::<String>() + "\n";
            for s in states {
                out += &(row(s)
                    .iter()
                    .map(|c| format!("{c:>16}"))
                    .collect::<String>()
                    + "\n");
            }
            out
        }
    }
}

fn coeffs(a: CoeffsArgs) -> anyhow::Result<()> {
    // The kind first: a μ(I) file has no GD99 coefficients, whatever the flags.
    let file = ClosureFile::load(&a.closure)?;
    if !matches!(file.spec, ClosureSpec::KineticTheory(_)) {
        bail!(
            "{}: kind = \"mu-i\": closure coeffs needs a kinetic-theory closure (a μ(I) rheology has no Garzó–Dufty coefficients)",
            a.closure.display()
        );
    }
    let file = file.with_material(a.e, None)?;
    let ClosureSpec::KineticTheory(k) = &file.spec else {
        unreachable!("the kind was checked above and overrides keep it");
    };
    let stack: KineticStack = k.stack();
    let limit = stack.phi_max();
    if !(a.phi > 0.0 && a.phi < limit) {
        bail!(
            "{}: --phi {}: outside (0, φ_max = {}) of the closure (φ_max: its packing limit)",
            a.closure.display(),
            compact(a.phi),
            compact(limit)
        );
    }
    let c = stack.coefficients(a.phi).stress;
    let pairs = [
        ("g0", c.g0),
        ("p_star", c.p_star),
        ("c_star", c.c_star),
        ("eta_star", c.eta_star),
        ("gamma_star", c.gamma_star),
        ("kappa_star", c.kappa_star),
        ("mu_star", c.mu_star),
        ("zeta_star", c.zeta_star),
        ("zeta_u", c.zeta_u),
    ];
    match a.format {
        Format::Json => {
            let map: serde_json::Map<String, serde_json::Value> = pairs
                .iter()
                .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
                .collect();
            println!("{}", serde_json::to_string_pretty(&map)?);
        }
        Format::Csv => {
            println!("{}", pairs.map(|p| p.0).join(","));
            println!("{}", pairs.map(|p| format!("{:.9e}", p.1)).join(","));
        }
        Format::Table => {
            for (k, v) in pairs {
                println!("{k:>12} {v:>16.9}");
            }
        }
    }
    Ok(())
}

/// Number of points per curve when no range is given.
const PLOT_POINTS: usize = 120;
/// Inertial numbers swept for a μ(I) rheology: the range of dense-flow
/// experiments and their fits (GDR MiDi 2004: I ≈ 1e-3 to 0.5).
const PLOT_INERTIAL_NUMBERS: (f64, f64) = (1e-3, 1.0);
/// Gap left below φ_max by the default φ sweep, where g0 is still finite.
const PLOT_PHI_GAP: f64 = 0.005;

/// What one closure contributes to the figure: its states, and why it is missing
/// from a panel (or from all) where it is.
struct Curves {
    label: String,
    states: Vec<ShearState>,
    /// Panels (0: Θ*, 1: p*) this closure cannot be drawn in, with the reason.
    absent: Vec<(usize, &'static str)>,
    /// Points that failed: how many of how many, and the first message.
    failed: Option<(usize, usize, String)>,
}

fn curves(a: &PlotArgs, path: &Path) -> anyhow::Result<Curves> {
    let file = load(path, a.e, a.mu)?;
    let closure = file.build();
    let c = closure.as_ref();
    let rheology = c.kind() == ClosureKind::Rheology;
    let incompressible = rheology && c.dilatancy_phi(0.1).is_none();
    let results: Vec<Result<ShearState, String>> = if rheology
        && (a.phi.is_none() || incompressible)
    {
        let (lo, hi) = PLOT_INERTIAL_NUMBERS;
        (0..PLOT_POINTS)
            .map(|k| lo * (hi / lo).powf(k as f64 / (PLOT_POINTS - 1) as f64))
            .map(|i| simple_shear::at_inertial_number(c, i, 1.0).map_err(|e| e.to_string()))
            .collect()
    } else {
        let limit = c.phi_limit();
        let phis = match &a.phi {
            Some(spec) => parse_range("phi", spec)?,
            None => (0..PLOT_POINTS)
                .map(|k| 0.01 + (limit - PLOT_PHI_GAP - 0.01) * k as f64 / (PLOT_POINTS - 1) as f64)
                .collect(),
        };
        phis.iter()
            .map(|&phi| simple_shear::at_phi(c, phi, 1.0).map_err(|e| e.to_string()))
            .collect()
    };
    let total = results.len();
    let errors: Vec<String> = results.iter().filter_map(|r| r.clone().err()).collect();
    let states: Vec<ShearState> = results.into_iter().filter_map(Result::ok).collect();
    let mut absent = vec![];
    if rheology {
        absent.push((0, "no granular temperature"));
    }
    if incompressible {
        absent.push((1, "incompressible: p is not a function of φ"));
    }
    Ok(Curves {
        label: file.name().to_owned(),
        states,
        absent,
        failed: errors
            .first()
            .map(|first| (errors.len(), total, first.clone())),
    })
}

fn plot(a: PlotArgs) -> anyhow::Result<()> {
    let mut panels = [
        ("granular temperature", "φ", "Θ/(γ̇d)²", false, true),
        ("pressure", "φ", "p/(ρₛγ̇²d²)", false, true),
        ("stress ratio", "inertial number I", "τ/p", true, false),
        ("dilatancy", "inertial number I", "φ", true, false),
    ]
    .map(|(title, x, y, log_x, log_y)| Panel {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        log_x,
        log_y,
        ..Default::default()
    });
    let mut notes = vec![];
    let mut drawn = 0;
    for path in &a.closure {
        // An input error (bad file, bad flag) stops the figure; a closure without
        // steady states is named on it instead.
        let c = curves(&a, path)?;
        if let Some((n, total, first)) = &c.failed {
            notes.push(if *n == *total {
                format!(
                    "{}: not drawn, no steady state at any point ({})",
                    c.label,
                    cut(first)
                )
            } else {
                format!(
                    "{}: no steady state at {n} of {total} points ({})",
                    c.label,
                    cut(first)
                )
            });
        }
        if c.states.is_empty() {
            continue;
        }
        drawn += 1;
        if !c.absent.is_empty() {
            let (which, why): (Vec<&str>, Vec<&str>) = c
                .absent
                .iter()
                .map(|&(k, why)| (panels[k].title.as_str(), why))
                .unzip();
            notes.push(format!(
                "{}: not in the {} panel{} ({})",
                c.label,
                which.join(" and "),
                if which.len() > 1 { "s" } else { "" },
                why.join("; ")
            ));
        }
        let pick = |f: fn(&ShearState) -> f64| c.states.iter().map(f).collect::<Vec<f64>>();
        let phi = pick(|s| s.phi);
        let i = pick(|s| s.inertial_number);
        let ys = [
            (phi.clone(), pick(|s| s.theta_star.unwrap_or(f64::NAN))),
            (phi.clone(), pick(|s| s.p_star)),
            (i.clone(), pick(|s| s.stress_ratio)),
            (i, phi),
        ];
        for (k, (panel, (x, y))) in panels.iter_mut().zip(ys).enumerate() {
            if c.absent.iter().any(|(p, _)| *p == k) {
                continue;
            }
            panel.series.push(Series {
                label: c.label.clone(),
                x,
                y,
            });
        }
    }
    if drawn == 0 {
        bail!(
            "{}: no closure has a steady state in the range plotted: {}",
            a.out.display(),
            notes.join("; ")
        );
    }
    let figure = Figure {
        title: format!(
            "Homogeneous simple shear — granflow {}",
            env!("CARGO_PKG_VERSION")
        ),
        panels: panels.to_vec(),
        notes,
    };
    plot::write(&a.out, &figure)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}
