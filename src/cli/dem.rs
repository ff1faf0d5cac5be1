//! `granflow dem ...`: run DEM shear-cell cases, the benchmark, and time-series figures.

use crate::dem::case::load_case;
use crate::dem::run::{per_second, run_case, RunOptions, MIN_CPU_TIME_S};
use crate::dem::timeseries::{binned_means, TimeSeries};
use crate::io::plot::{write_figure, Panel, Series};
use anyhow::bail;
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum DemCommand {
    /// Run a shear-cell case: writes summary.json, timeseries.csv, g_r.csv, checkpoints and
    /// VTK particle files under --out.
    Run(RunArgs),
    /// Benchmark: the reference case for a fixed number of steps, single thread and all
    /// threads; prints particle-steps per second.
    Bench(BenchArgs),
    /// Plot the time series of one or more runs (block means along strain), one panel per
    /// quantity, to an SVG or PNG: transients, steady windows, runs against each other.
    Plot(PlotArgs),
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Run directories (their timeseries.csv) or CSV files with a header row.
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Columns to plot, one panel each (comma-separated or repeated).
    #[arg(long, value_delimiter = ',', default_value = "theta,p,shear_stress")]
    pub quantity: Vec<String>,
    /// Column on the horizontal axis.
    #[arg(long, default_value = "strain")]
    pub x: String,
    /// Width of the blocks averaged, in units of the x column (0: every sample).
    #[arg(long, default_value_t = 1.0)]
    pub block: f64,
    /// Legend labels, one per run in order (default: the run directory's or file's name).
    #[arg(long)]
    pub label: Vec<String>,
    /// Figure title (default: what is averaged and the granflow version).
    #[arg(long)]
    pub title: Option<String>,
    /// Figure file (.svg or .png).
    #[arg(long, default_value = "out/dem/timeseries.svg")]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Case file (TOML).
    pub case: PathBuf,
    /// Override a case key, e.g. --set run.dt=1e-4 --set shear.rate=0.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Output directory.
    #[arg(long, default_value = "out/dem")]
    pub out: PathBuf,
    /// Continue from a checkpoint written by the same case.
    #[arg(long)]
    pub restart: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Case file (default: the bundled reference point).
    #[arg(default_value = "cases/dem/reference-3d.toml")]
    pub case: PathBuf,
    /// Shear steps timed (at least 8, so that the summary has samples to average).
    #[arg(long, default_value_t = 5000, value_parser = clap::value_parser!(u64).range(8..))]
    pub steps: u64,
    /// Shear steps run first and not timed, so that the timing is of the sheared steady state,
    /// as the LAMMPS peer's is (25000 = strain 5 at the reference point); 0 times the steps
    /// straight after packing.
    #[arg(long, default_value_t = 25000)]
    pub warmup: u64,
    /// Override a case key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Output directory for the bench runs.
    #[arg(long, default_value = "out/dem-bench")]
    pub out: PathBuf,
}

pub fn run(c: DemCommand) -> anyhow::Result<()> {
    match c {
        DemCommand::Run(a) => {
            let case = load_case(&a.case, &a.set)?;
            let summary = run_case(
                &case,
                &RunOptions {
                    out: a.out.clone(),
                    restart: a.restart,
                    max_steps: None,
                },
            )?;
            print_headline(&summary);
            println!("wrote {}", a.out.join("summary.json").display());
            Ok(())
        }
        DemCommand::Bench(a) => bench(a),
        DemCommand::Plot(a) => plot(a),
    }
}

/// Axis label of a timeseries.csv column (output.rs names them), the name itself otherwise.
fn axis_label(column: &str) -> String {
    match column {
        "t" => "t".into(),
        "strain" => "strain γ".into(),
        "theta" => "Θ".into(),
        "theta_rot" => "Θ_rot".into(),
        "p" => "p".into(),
        "shear_stress" => "τ = −P_xy".into(),
        "z" => "Z".into(),
        "dissipation" => "Γ".into(),
        other => other.into(),
    }
}

fn plot(a: PlotArgs) -> anyhow::Result<()> {
    if !a.label.is_empty() && a.label.len() != a.runs.len() {
        bail!(
            "--label: {} labels for {} runs (give one per run, or none)",
            a.label.len(),
            a.runs.len()
        );
    }
    if !(a.block.is_finite() && a.block >= 0.0) {
        bail!("--block: {} is not a width ≥ 0", a.block);
    }
    let mut panels: Vec<Panel> = a
        .quantity
        .iter()
        .map(|q| Panel {
            title: axis_label(q),
            x_label: axis_label(&a.x),
            y_label: axis_label(q),
            series: vec![],
            log_y: false,
            ..Default::default()
        })
        .collect();
    for (i, path) in a.runs.iter().enumerate() {
        let ts = TimeSeries::read(path)?;
        let label = a.label.get(i).cloned().unwrap_or_else(|| {
            path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into(),
            )
        });
        let x = ts.column(&a.x)?;
        if x.is_empty() {
            bail!("{}: no samples below the header", ts.path.display());
        }
        for (panel, q) in panels.iter_mut().zip(&a.quantity) {
            let (bx, by) = binned_means(x, ts.column(q)?, a.block);
            panel.series.push(Series {
                label: label.clone(),
                x: bx,
                y: by,
            });
        }
    }
    let title = if let Some(t) = a.title {
        t
    } else if a.block > 0.0 {
        format!(
            "DEM shear cell, means over blocks of {} in {} — granflow {}",
            a.block,
            a.x,
            env!("CARGO_PKG_VERSION")
        )
    } else {
        format!("DEM shear cell — granflow {}", env!("CARGO_PKG_VERSION"))
    };
    write_figure(&a.out, &title, &panels)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}

fn print_headline(s: &serde_json::Value) {
    let g = |k: &str| s.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    if s.get("g_storage").is_some() {
        // Oscillatory shear: the mean stress and τ/p average over a cycle to ~0 and mean
        // nothing; the moduli and the strain amplitude are the result (issue 9).
        let amplitude = s["inputs"]["shear"]["amplitude"]
            .as_f64()
            .unwrap_or(f64::NAN);
        println!(
            "G' = {:.6e} ± {:.2e}   G'' = {:.6e} ± {:.2e}   strain amplitude γ0 = {amplitude}   cycles averaged = {}   p = {:.6e} ± {:.2e}   theta = {:.6e} ± {:.2e}   Z = {:.3}",
            g("g_storage"),
            g("g_storage_err"),
            g("g_loss"),
            g("g_loss_err"),
            s["cycles_averaged"].as_u64().unwrap_or(0),
            g("p"),
            g("p_err"),
            g("theta"),
            g("theta_err"),
            g("z")
        );
    } else {
        println!(
            "p = {:.6e} ± {:.2e}   shear stress = {:.6e} ± {:.2e}   mu = {:.4} ± {:.4}   theta = {:.6e} ± {:.2e}   Z = {:.3}",
            g("p"),
            g("p_err"),
            g("shear_stress"),
            g("shear_stress_err"),
            g("stress_ratio"),
            g("stress_ratio_err"),
            g("theta"),
            g("theta_err"),
            g("z")
        );
    }
    if let Some(r) = s.get("particle_steps_per_second").and_then(|v| v.as_f64()) {
        println!("particle-steps per second: {r:.4e}");
    }
}

fn num(summary: &serde_json::Value, key: &str) -> f64 {
    summary[key].as_f64().unwrap_or(f64::NAN)
}

fn bench(a: BenchArgs) -> anyhow::Result<()> {
    // The run must be long enough for the summary's averaging window: put the whole run in
    // the window and sample rarely so measuring costs < 1 %, but at least 8 times (two blocks
    // of four samples), however short the run.
    let total = a.warmup + a.steps;
    let every = (total / 8).clamp(1, 1000);
    let mut sets = a.set.clone();
    sets.push("run.transient=0.0".into());
    sets.push(format!("run.sample_every={every}"));
    sets.push("output.vtk_every=0".into());
    sets.push("output.checkpoint_every=0".into());
    let base = load_case(&a.case, &sets)?;
    let dt = base.run.dt;
    sets.push(format!("run.duration={}", total as f64 * dt));
    sets.push(format!("run.blocks={}", (total / every / 4).max(2)));
    let case = load_case(&a.case, &sets)?;
    let all = rayon::current_num_threads();
    for threads in [1, all] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        let out = a.out.join(format!("threads-{threads}"));
        let run = |restart: Option<PathBuf>, max_steps: Option<u64>| {
            pool.install(|| {
                run_case(
                    &case,
                    &RunOptions {
                        out: out.clone(),
                        restart,
                        max_steps,
                    },
                )
            })
        };
        // The warm-up run ends with a checkpoint; the timed run continues from it, and its
        // summary's times (accumulated over both) minus the warm-up's are the timed steps'.
        let (warm_wall, warm_cpu, summary) = if a.warmup > 0 {
            let w = run(None, Some(a.warmup))?;
            let s = run(Some(out.join("checkpoint.json")), None)?;
            (num(&w, "wall_time_s"), num(&w, "cpu_time_s"), s)
        } else {
            (0.0, 0.0, run(None, None)?)
        };
        let wall = num(&summary, "wall_time_s") - warm_wall;
        let cpu = num(&summary, "cpu_time_s") - warm_cpu;
        let particle_steps = (a.steps * case.particles.n as u64) as f64;
        // A wall-clock rate is always measurable; a CPU time under one clock tick is not.
        let cpu_rate = match per_second(particle_steps, cpu, MIN_CPU_TIME_S) {
            Some(r) => format!("{r:.4e} per CPU-second"),
            None => format!(
                "no rate per CPU-second (CPU time under {MIN_CPU_TIME_S} s, ten clock ticks: time more steps)"
            ),
        };
        println!(
            "threads = {threads}: {:.4e} particle-steps/s wall, {cpu_rate} ({} particles, {} steps timed after {} warm-up steps, wall {wall:.2} s, cpu {cpu:.2} s)",
            particle_steps / wall,
            case.particles.n,
            a.steps,
            a.warmup,
        );
        if all == 1 {
            break;
        }
    }
    Ok(())
}
