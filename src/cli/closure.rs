//! `granflow closure shear | coeffs | plot`: evaluate, solve and compare closures
//! in homogeneous steady simple shear.

use crate::closures::simple_shear::{self, ShearState};
use crate::closures::spec::{ClosureFile, ClosureSpec};
use crate::closures::Closure;
use crate::io::plot::{write_figure, Panel, Series};
use crate::provenance::Provenance;
use anyhow::{bail, Context};
use clap::{Args, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};

#[derive(Debug, Subcommand)]
pub enum ClosureCommand {
    /// Steady homogeneous simple shear: solve Γ = γ̇τ for Θ at each φ.
    Shear(ShearArgs),
    /// Dimensionless Garzó–Dufty coefficients at one (φ, e).
    Coeffs(CoeffsArgs),
    /// Plot Θ*, p* and τ/p against φ for one or more closures.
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
    /// Solids fraction: a value or start:stop:step.
    #[arg(long)]
    pub phi: String,
    /// Override the closure's restitution coefficient.
    #[arg(long)]
    pub e: Option<f64>,
    /// Override the closure's interparticle friction.
    #[arg(long)]
    pub mu: Option<f64>,
    /// Shear rate γ̇ [1/s]; matters only for closures with dimensional parts.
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
    /// Solids fraction.
    #[arg(long)]
    pub phi: f64,
    /// Restitution coefficient.
    #[arg(long)]
    pub e: f64,
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Closure files to compare (repeat the flag).
    #[arg(long, required = true)]
    pub closure: Vec<PathBuf>,
    /// Output figure, .svg or .png.
    #[arg(long)]
    pub out: PathBuf,
    /// Solids-fraction range start:stop:step (default: 0.01 up to each closure's limit).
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

/// Parse a value or an inclusive `start:stop:step` range.
pub fn parse_range(spec: &str) -> anyhow::Result<Vec<f64>> {
    let parts: Vec<&str> = spec.split(':').collect();
    let num = |s: &str| -> anyhow::Result<f64> {
        s.trim().parse::<f64>().with_context(|| {
            format!("--phi `{spec}`: `{s}` is not a number (expected V or start:stop:step)")
        })
    };
    match parts.as_slice() {
        [v] => Ok(vec![num(v)?]),
        [a, b, s] => {
            let (a, b, s) = (num(a)?, num(b)?, num(s)?);
            if s.is_nan() || s <= 0.0 || b < a {
                bail!("--phi `{spec}`: need start <= stop and step > 0");
            }
            // Inclusive of stop up to rounding: n = floor((b − a)/s + 1e-9).
            let n = ((b - a) / s + 1e-9).floor() as usize;
            if n > 1_000_000 {
                bail!("--phi `{spec}`: more than a million points");
            }
            Ok((0..=n).map(|i| a + i as f64 * s).collect())
        }
        _ => bail!("--phi `{spec}`: expected a value or start:stop:step"),
    }
}

fn load(path: &Path, e: Option<f64>, mu: Option<f64>) -> anyhow::Result<ClosureFile> {
    Ok(ClosureFile::load(path)?.with_material(e, mu)?)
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

fn shear(a: ShearArgs) -> anyhow::Result<()> {
    let file = load(&a.closure, a.e, a.mu)?;
    if a.shear_rate.is_nan() || a.shear_rate <= 0.0 {
        bail!("--shear-rate {}: must be > 0", a.shear_rate);
    }
    let closure = file.build();
    let states = parse_range(&a.phi)?
        .into_iter()
        .map(|phi| solve(&file, closure.as_ref(), phi, a.shear_rate))
        .collect::<anyhow::Result<Vec<_>>>()?;
    print!("{}", format_states(&states, a.format));
    if let Some(out) = &a.out {
        let record = serde_json::json!({
            "provenance": Provenance::now(),
            "closure_file": file.path,
            "closure": closure.parameters(),
            "shear_rate": a.shear_rate,
            "states": states,
        });
        std::fs::write(out, serde_json::to_string_pretty(&record)? + "\n")
            .with_context(|| format!("{}: cannot write", out.display()))?;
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
    let file = load(&a.closure, Some(a.e), None)?;
    let ClosureSpec::KineticTheory(k) = &file.spec else {
        bail!(
            "{}: kind: closure coeffs needs a kinetic-theory closure",
            a.closure.display()
        );
    };
    let limit = k.radial.phi_limit();
    if !(a.phi > 0.0 && a.phi < limit) {
        bail!(
            "{}: --phi {}: outside the allowed range (0, {limit}) of radial model",
            a.closure.display(),
            a.phi
        );
    }
    let c = k.stack().coefficients(a.phi).stress;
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

/// Number of φ points per curve when no range is given.
const PLOT_POINTS: usize = 120;

fn plot(a: PlotArgs) -> anyhow::Result<()> {
    let mut panels = [
        ("granular temperature", "Θ/(γ̇d)²", true),
        ("pressure", "p/(ρₛγ̇²d²)", true),
        ("stress ratio", "τ/p", false),
    ]
    .map(|(title, y, log_y)| Panel {
        title: title.into(),
        x_label: "φ".into(),
        y_label: y.into(),
        series: vec![],
        log_y,
    });
    for path in &a.closure {
        let file = load(path, a.e, a.mu)?;
        let closure = file.build();
        let limit = closure.phi_limit().min(0.7);
        let phis = match &a.phi {
            Some(spec) => parse_range(spec)?,
            None => (0..PLOT_POINTS)
                .map(|i| 0.01 + (limit - 0.005 - 0.01) * i as f64 / (PLOT_POINTS - 1) as f64)
                .collect(),
        };
        let states: Vec<ShearState> = phis
            .iter()
            .filter_map(|&phi| simple_shear::at_phi(closure.as_ref(), phi, 1.0).ok())
            .collect();
        if states.is_empty() {
            bail!("{}: no steady state in the φ range plotted", path.display());
        }
        let x: Vec<f64> = states.iter().map(|s| s.phi).collect();
        let ys: [Vec<f64>; 3] = [
            states
                .iter()
                .map(|s| s.theta_star.unwrap_or(f64::NAN))
                .collect(),
            states.iter().map(|s| s.p_star).collect(),
            states.iter().map(|s| s.stress_ratio).collect(),
        ];
        for (panel, y) in panels.iter_mut().zip(ys) {
            panel.series.push(Series {
                label: file.name().to_owned(),
                x: x.clone(),
                y,
            });
        }
    }
    let title = format!(
        "Homogeneous simple shear — granflow {}",
        env!("CARGO_PKG_VERSION")
    );
    write_figure(&a.out, &title, &panels)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}
