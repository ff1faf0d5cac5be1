//! `granflow jamming analyse DIR...`: reads the table a jamming sweep left in DIR
//! (`flow.csv` or `moduli.csv`; the rows of several folders of one kind are joined, e.g. a
//! sweep and its slower-rate extension), prints and saves the analysis (`analysis.json`)
//! and draws its figures, into the first DIR or `--out`.

use super::analysis::{analyse_flow, points, FlowAnalysis, QUANTITIES};
use super::collapse::CollapseOptions;
use super::hysteresis::{loops, Loops};
use super::oscillation::{analyse_moduli, lissajous_figure, ModuliAnalysis};
use super::table::{distinct, log_panel, read_csv, FlowRow, ModuliRow};
use crate::io::plot::{write as write_plot, Figure, Series};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct AnalyseArgs {
    /// Output folder(s) of `jamming flow`, `hysteresis` or `oscillate`; the rows of several
    /// folders are analysed together (one system, one kind of sweep).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Folder for analysis.json and the figures (default: the first DIR).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Leave out flow runs with γ̇ below this (the rate window of the collapse).
    #[arg(long)]
    pub min_rate: Option<f64>,
    /// Leave out flow runs with γ̇ above this.
    #[arg(long)]
    pub max_rate: Option<f64>,
    /// Printed format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Bootstrap resamples of the runs for the error bars.
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
    /// Leave out runs with |φ − φ_J| below this.
    #[arg(long, default_value_t = CollapseOptions::default().min_distance)]
    pub min_distance: f64,
    /// Leave out runs with |φ − φ_J| above this.
    #[arg(long, default_value_t = CollapseOptions::default().max_distance)]
    pub max_distance: f64,
    /// φ_J for the oscillatory regimes (Δφ = φ − φ_J); default: O'Hern et al.'s 0.8415 for
    /// 2D bidisperse disks, 0.64 for 3D spheres.
    #[arg(long)]
    pub phi_j: Option<f64>,
    /// Figure format.
    #[arg(long, value_enum, default_value_t = FigureFormat::Svg)]
    pub figures: FigureFormat,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Table,
    Json,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FigureFormat {
    Svg,
    Png,
}

impl FigureFormat {
    fn ext(self) -> &'static str {
        match self {
            Self::Svg => "svg",
            Self::Png => "png",
        }
    }
}

/// Generator seed of the bootstrap (fixed: the same table gives the same errors).
const BOOTSTRAP_SEED: u64 = 15;

impl AnalyseArgs {
    /// Where the results go.
    fn out_dir(&self) -> &Path {
        self.out.as_deref().unwrap_or(&self.dirs[0])
    }
}

/// The rows of `name` in every folder, joined; `None` when the first folder has no such
/// table. A later folder without it is an error (the folders must be one kind of sweep).
fn joined<T: serde::de::DeserializeOwned>(
    dirs: &[PathBuf],
    name: &str,
) -> anyhow::Result<Option<Vec<T>>> {
    if !dirs[0].join(name).exists() {
        return Ok(None);
    }
    let mut rows = Vec::new();
    for d in dirs {
        let p = d.join(name);
        if !p.exists() {
            anyhow::bail!(
                "{}: holds no {name} like {} (analyse one kind of sweep at a time)",
                d.display(),
                dirs[0].display()
            );
        }
        rows.extend(read_csv::<T>(&p)?);
    }
    Ok(Some(rows))
}

/// The flags' ranges: a rate window of positive, finite, ordered bounds, a distance window
/// with 0 ≤ min < max, φ_J in (0, 1). Without these a bad flag filters out every run and
/// reads as an empty table.
fn check_flags(a: &AnalyseArgs) -> anyhow::Result<()> {
    for (flag, v) in [("--min-rate", a.min_rate), ("--max-rate", a.max_rate)] {
        if let Some(v) = v {
            anyhow::ensure!(
                v.is_finite() && v > 0.0,
                "{flag} {v}: allowed range is (0, ∞) (a shear rate γ̇)"
            );
        }
    }
    if let (Some(lo), Some(hi)) = (a.min_rate, a.max_rate) {
        anyhow::ensure!(lo < hi, "--min-rate {lo} must be below --max-rate {hi}");
    }
    anyhow::ensure!(
        a.min_distance.is_finite() && a.min_distance >= 0.0,
        "--min-distance {}: allowed range is [0, 1)",
        a.min_distance
    );
    anyhow::ensure!(
        a.max_distance.is_finite() && a.max_distance > a.min_distance,
        "--max-distance {}: must be finite and above --min-distance {}",
        a.max_distance,
        a.min_distance
    );
    if let Some(p) = a.phi_j {
        anyhow::ensure!(
            p > 0.0 && p < 1.0,
            "--phi-j {p}: allowed range is (0, 1) (a packing fraction)"
        );
    }
    Ok(())
}

pub fn analyse(a: &AnalyseArgs) -> anyhow::Result<()> {
    check_flags(a)?;
    if let Some(rows) = joined::<FlowRow>(&a.dirs, "flow.csv")? {
        let lo = a.min_rate.unwrap_or(0.0);
        let hi = a.max_rate.unwrap_or(f64::INFINITY);
        let rows: Vec<FlowRow> = rows
            .into_iter()
            .filter(|r| r.rate >= lo && r.rate <= hi)
            .collect();
        if rows.iter().any(|r| !r.branch.is_empty()) {
            return hysteresis(a, &rows);
        }
        return steady(a, &rows);
    }
    if let Some(rows) = joined::<ModuliRow>(&a.dirs, "moduli.csv")? {
        anyhow::ensure!(
            a.min_rate.is_none() && a.max_rate.is_none(),
            "--min-rate and --max-rate select flow runs; {} holds an oscillatory table (moduli.csv)",
            a.dirs[0].display()
        );
        return oscillatory(a, &rows);
    }
    anyhow::bail!(
        "{}: holds neither flow.csv nor moduli.csv (run `granflow jamming flow|hysteresis|oscillate` into it first)",
        a.dirs[0].display()
    )
}

fn common_delta(
    rows: impl Iterator<Item = (f64, usize)>,
    path: &Path,
) -> anyhow::Result<(f64, usize)> {
    let all: Vec<(f64, usize)> = rows.collect();
    let Some(&first) = all.first() else {
        anyhow::bail!("{}: no finished runs in the table yet", path.display());
    };
    if all.iter().any(|&d| d != first) {
        anyhow::bail!(
            "{}: the runs mix contact laws or dimensions; analyse one system per folder",
            path.display()
        );
    }
    Ok(first)
}

fn steady(a: &AnalyseArgs, rows: &[FlowRow]) -> anyhow::Result<()> {
    let path = a.dirs[0].join("flow.csv");
    let (delta, dim) = common_delta(rows.iter().map(|r| (r.delta, r.dimension)), &path)?;
    let opts = CollapseOptions {
        min_distance: a.min_distance,
        max_distance: a.max_distance,
    };
    let Some(res) = analyse_flow(rows, delta, &opts, a.bootstrap, BOOTSTRAP_SEED) else {
        anyhow::bail!(
            "{}: the runs do not span a range of φ: a collapse needs several",
            path.display()
        );
    };
    emit(
        a,
        &res,
        &flow_table(&res, dim),
        &[
            ("flow-curves", flow_curves(rows)),
            ("collapse", collapse_figure(rows, &res)),
        ],
    )
}

/// O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003): φ_J of the bidisperse (1:1.4,
/// 50:50) frictionless systems of the jamming cases — disks 0.842 (their N → ∞
/// extrapolation 0.8415), spheres 0.646–0.648 (0.647; monodisperse spheres, not these
/// cases' system, jam at 0.639).
pub fn literature_phi_j(dimension: usize) -> f64 {
    if dimension == 2 {
        0.8415
    } else {
        0.647
    }
}

fn flow_table(r: &FlowAnalysis, dim: usize) -> String {
    let mut s = format!(
        "jamming point and exponents: {} runs, Δ = {}, collapse quality {:.3} (mean r² per pair), errors from {} bootstrap resamples of the runs\n",
        r.runs, r.delta, r.quality, r.bootstrap
    );
    s += &format!(
        "  phi_j = {:.4} ± {:.4}   (O'Hern et al. 2003: {})\n",
        r.phi_j,
        r.phi_j_err,
        literature_phi_j(dim)
    );
    s += "  quantity        exponent_phi          crossover a           theory (y, a)\n";
    for (name, q) in QUANTITIES
        .iter()
        .zip([&r.shear_stress, &r.pressure, &r.temperature])
    {
        s += &format!(
            "  {name:<14}  {:>6.3} ± {:<6.3}        {:>6.3} ± {:<6.3}        ({}, {})\n",
            q.exponent_phi,
            q.exponent_phi_err,
            q.crossover,
            q.crossover_err,
            q.theory_exponent_phi,
            q.theory_crossover
        );
    }
    let show = |v: &Option<super::analysis::Value>| match v {
        Some(v) => format!("{:.4} ± {:.4}", v.value, v.err),
        None => "not enough φ (3 needed)".to_owned(),
    };
    s += &format!(
        "  liquid branch S, P = A γ̇² (φ_L − φ)^−4: φ_L = {} (S), {} (P)\n",
        show(&r.branches.liquid_phi_l[0]),
        show(&r.branches.liquid_phi_l[1])
    );
    s += &format!(
        "  solid branch S, P = A (φ − φ_S)^Δ:       φ_S = {} (S), {} (P)\n",
        show(&r.branches.solid_phi_s[0]),
        show(&r.branches.solid_phi_s[1])
    );
    s
}

/// S, P, T against γ̇, one curve per φ.
fn flow_curves(rows: &[FlowRow]) -> Figure {
    let panel = |q: usize, name: &str| {
        let mut series = Vec::new();
        for phi in distinct(rows.iter().map(|r| r.phi)) {
            let mut pts: Vec<_> = points(rows, q)
                .into_iter()
                .filter(|p| p.phi == phi)
                .collect();
            pts.sort_by(|a, b| a.rate.total_cmp(&b.rate));
            series.push(Series {
                label: format!("φ = {phi}"),
                x: pts.iter().map(|p| p.rate).collect(),
                y: pts.iter().map(|p| p.value).collect(),
            });
        }
        log_panel(name, "shear rate γ̇", name, series)
    };
    Figure {
        title: "Steady flow curves (seed 001): liquid S ∝ γ̇² below φ_J, yield stress above".into(),
        panels: vec![
            panel(0, "shear stress S"),
            panel(1, "pressure P"),
            panel(2, "temperature T"),
        ],
        notes: vec![],
    }
}

/// Q/|Δφ|^y against γ̇|Δφ|^−a at the fitted exponents, one curve per φ (Δφ > 0 solid,
/// < 0 liquid branch).
fn collapse_figure(rows: &[FlowRow], r: &FlowAnalysis) -> Figure {
    let names = ["S / |Δφ|^y", "P / |Δφ|^y′", "T / |Δφ|^x"];
    let mut panels = Vec::new();
    for q in 0..3 {
        let s = r.collapse.quantities[q];
        let mut series = Vec::new();
        for phi in distinct(rows.iter().map(|r| r.phi)) {
            let d: f64 = phi - r.phi_j;
            if d.abs() < r.options.min_distance || d.abs() > r.options.max_distance {
                continue;
            }
            let mut pts: Vec<_> = points(rows, q)
                .into_iter()
                .filter(|p| p.phi == phi)
                .collect();
            pts.sort_by(|a, b| a.rate.total_cmp(&b.rate));
            series.push(Series {
                label: format!("φ = {phi} ({})", if d > 0.0 { "Δφ > 0" } else { "Δφ < 0" }),
                x: pts
                    .iter()
                    .map(|p| p.rate * d.abs().powf(-s.crossover))
                    .collect(),
                y: pts
                    .iter()
                    .map(|p| p.value * d.abs().powf(-s.exponent_phi))
                    .collect(),
            });
        }
        panels.push(log_panel(
            &format!(
                "{} (y = {:.2}, a = {:.2})",
                QUANTITIES[q], s.exponent_phi, s.crossover
            ),
            "γ̇ |Δφ|^−a",
            names[q],
            series,
        ));
    }
    Figure {
        title: format!(
            "Scaling collapse at φ_J = {:.4} ± {:.4}",
            r.phi_j, r.phi_j_err
        ),
        panels,
        notes: vec![format!(
            "runs with |φ − φ_J| < {} or > {} left out",
            r.options.min_distance, r.options.max_distance
        )],
    }
}

/// Save `result` as DIR/analysis.json, print it (JSON) or `table`, and draw `figures`
/// (name without extension, figure) into DIR.
fn emit(
    a: &AnalyseArgs,
    result: &impl serde::Serialize,
    table: &str,
    figures: &[(&str, Figure)],
) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(result)?;
    let out = a.out_dir();
    crate::io::paths::write_file(&out.join("analysis.json"), format!("{json}\n"))?;
    match a.format {
        Format::Json => println!("{json}"),
        Format::Table => print!("{table}"),
    }
    let ext = a.figures.ext();
    let mut names = vec!["analysis.json".to_owned()];
    for (name, fig) in figures {
        write_plot(&out.join(format!("{name}.{ext}")), fig)?;
        names.push(format!("{name}.{ext}"));
    }
    if a.format == Format::Table {
        println!("wrote {}/{}", out.display(), names.join(", "));
    }
    Ok(())
}

fn hysteresis(a: &AnalyseArgs, rows: &[FlowRow]) -> anyhow::Result<()> {
    let path = a.dirs[0].join("flow.csv");
    let (delta, _) = common_delta(rows.iter().map(|r| (r.delta, r.dimension)), &path)?;
    let res: Loops = loops(rows, delta, a.bootstrap, BOOTSTRAP_SEED);
    emit(
        a,
        &res,
        &res.table(),
        &[
            ("hysteresis", res.figure(rows)),
            ("phase-diagram", res.phase_diagram()),
        ],
    )
}

fn oscillatory(a: &AnalyseArgs, rows: &[ModuliRow]) -> anyhow::Result<()> {
    let path = a.dirs[0].join("moduli.csv");
    let (_, dim) = common_delta(rows.iter().map(|r| (r.delta, r.dimension)), &path)?;
    let phi_j = a.phi_j.unwrap_or_else(|| literature_phi_j(dim));
    let res: ModuliAnalysis = analyse_moduli(rows, phi_j, a.bootstrap, BOOTSTRAP_SEED);
    let runs = a.dirs[0].join("runs");
    let mut figures = vec![("moduli", res.figure(rows))];
    match lissajous_figure(&runs)? {
        Some(loops) => figures.push(("lissajous", loops)),
        None => eprintln!(
            "note: lissajous.svg not drawn: no run under {} keeps its timeseries.csv (not \
             committed; the sweep regenerates them)",
            runs.display()
        ),
    }
    emit(a, &res, &res.table(), &figures)
}
