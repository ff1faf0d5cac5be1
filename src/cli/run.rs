//! `granflow run CASE.toml [--set key=value ...] [--out DIR] [--restart FILE]` and
//! `granflow compare CASE.toml --closure A --closure B ... --out DIR` and `granflow case keys`.

use crate::cases::output::ProfileTable;
use crate::cases::runner::{run_case, RunOptions, RunOutcome};
use crate::io::paths;
use crate::io::plot::{self, Figure, Panel, Series};
use crate::provenance::Provenance;
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Case file (TOML).
    pub case: PathBuf,
    /// Override a case-file key (dotted, value parsed as TOML), e.g. `--set chute.angle_deg=24`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Output folder (default: out/<case file name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Resume from a checkpoint (`checkpoint.json` of an earlier run of this case); into the
    /// checkpoint's own folder, residuals.csv and the snapshot series are continued.
    #[arg(long, value_name = "FILE")]
    pub restart: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Case file (TOML).
    pub case: PathBuf,
    /// Closure files to run the case with (give at least one).
    #[arg(long = "closure", value_name = "FILE", required = true)]
    pub closures: Vec<PathBuf>,
    /// Override a case-file key for every run.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Output folder: one sub-folder per closure, plus compare.csv, compare.json and
    /// compare.svg/.png. The command fails when no closure reaches a steady state.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, clap::Subcommand)]
pub enum CaseCommand {
    /// Print every case key with its default and allowed range (Markdown; docs/case-keys.md).
    Keys,
}

pub fn case(c: CaseCommand) -> anyhow::Result<()> {
    match c {
        CaseCommand::Keys => print!("{}", crate::cases::keys::markdown()),
    }
    Ok(())
}

fn default_out(case: &Path) -> PathBuf {
    let stem = case
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "case".into());
    Path::new("out").join(stem)
}

pub fn run(a: RunArgs) -> anyhow::Result<()> {
    let out = a.out.clone().unwrap_or_else(|| default_out(&a.case));
    let outcome = run_case(
        &a.case,
        &RunOptions {
            out: out.clone(),
            sets: a.sets,
            closure: None,
            progress: true,
            restart: a.restart,
        },
    )?;
    report(&outcome, &out);
    match outcome.failure {
        None => Ok(()),
        Some(f) => anyhow::bail!("{f} (last state written to {})", out.display()),
    }
}

fn report(o: &RunOutcome, out: &Path) {
    let s = &o.summary;
    eprintln!(
        "{} / {}: {} after {} iterations, scaled residual {:.2e}, {:.3} s; mass balance error {:.1e}; wrote {}",
        o.case,
        o.closure,
        s.status.as_str(),
        s.iterations,
        s.final_residual,
        s.wall_time_s,
        s.mass_balance.relative_error,
        out.display()
    );
}

/// One closure's line of compare.json.
#[derive(Debug, Serialize)]
struct CompareRun {
    closure_file: PathBuf,
    /// The closure's name (`None` when its files could not be loaded).
    closure: Option<String>,
    /// "steady", "no steady state" or "input error".
    status: &'static str,
    message: Option<String>,
    iterations: Option<usize>,
    final_residual: Option<f64>,
    wall_time_s: Option<f64>,
}

#[derive(Debug, Serialize)]
struct CompareRecord<'a> {
    case: &'a Path,
    runs: &'a [CompareRun],
    provenance: Provenance,
}

pub fn compare(a: CompareArgs) -> anyhow::Result<()> {
    paths::create_dir(&a.out)?;
    let mut done: Vec<(String, ProfileTable)> = Vec::new();
    let mut runs = Vec::new();
    for (k, closure) in a.closures.iter().enumerate() {
        let stem = closure
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| format!("closure-{k}"));
        let out = a.out.join(&stem);
        let outcome = match run_case(
            &a.case,
            &RunOptions {
                out: out.clone(),
                sets: a.sets.clone(),
                closure: Some(closure.clone()),
                progress: true,
                restart: None,
            },
        ) {
            Ok(o) => o,
            Err(e) if e.is::<crate::interrupt::Interrupted>() => return Err(e),
            Err(e) => {
                // A closure that cannot run this case (e.g. a rheology on a Johnson–Jackson
                // wall) is reported and skipped; the others still run.
                eprintln!(
                    "{}: cannot run with {}: {e:#}",
                    a.case.display(),
                    closure.display()
                );
                runs.push(CompareRun {
                    closure_file: closure.clone(),
                    closure: None,
                    status: "input error",
                    message: Some(format!("{e:#}")),
                    iterations: None,
                    final_residual: None,
                    wall_time_s: None,
                });
                continue;
            }
        };
        report(&outcome, &out);
        let s = &outcome.summary;
        runs.push(CompareRun {
            closure_file: closure.clone(),
            closure: Some(outcome.closure.clone()),
            status: s.status.as_str(),
            message: outcome.failure.clone(),
            iterations: Some(s.iterations),
            final_residual: Some(s.final_residual),
            wall_time_s: Some(s.wall_time_s),
        });
        if outcome.failure.is_none() {
            done.push((outcome.closure, outcome.table));
        }
    }
    let provenance = Provenance::now();
    let mut csv = format!(
        "# {} {}\nclosure,z,phi,u,theta,p,tau,I,mu_eff\n",
        provenance.program,
        provenance.command.join(" ")
    );
    for (name, t) in &done {
        for i in 0..t.z.len() {
            csv += &format!(
                "\"{name}\",{:.8e},{:.8e},{:.8e},{:.8e},{:.8e},{:.8e},{:.8e},{:.8e}\n",
                t.z[i], t.phi[i], t.u[i], t.theta[i], t.p[i], t.tau[i], t.inertial[i], t.mu_eff[i]
            );
        }
    }
    paths::write_file(&a.out.join("compare.csv"), csv)?;
    paths::write_file(
        &a.out.join("compare.json"),
        serde_json::to_string_pretty(&CompareRecord {
            case: &a.case,
            runs: &runs,
            provenance,
        })?,
    )?;
    let panel = |title: &str, x_label: &str, pick: fn(&ProfileTable) -> &Vec<f64>| Panel {
        title: title.to_owned(),
        x_label: x_label.to_owned(),
        y_label: "z [m]".to_owned(),
        series: done
            .iter()
            .map(|(n, t)| Series {
                label: n.clone(),
                x: pick(t).clone(),
                y: t.z.clone(),
            })
            .collect(),
        log_y: false,
        ..Default::default()
    };
    let panels = [
        panel("velocity", "u [m/s]", |t| &t.u),
        panel("solids fraction", "φ", |t| &t.phi),
        panel("granular temperature", "Θ [m²/s²]", |t| &t.theta),
        panel("effective friction", "τ/p", |t| &t.mu_eff),
    ];
    if !done.is_empty() {
        // Closures that are not drawn are named on the figure, with the reason.
        let notes = runs
            .iter()
            .filter(|r| r.status != "steady")
            .map(|r| {
                let name = r
                    .closure
                    .clone()
                    .unwrap_or_else(|| r.closure_file.display().to_string());
                let why = r.message.as_deref().unwrap_or("");
                let short: String = why.chars().take(110).collect();
                let cut = if short.len() < why.len() { "…" } else { "" };
                format!("not drawn: {name} ({}): {short}{cut}", r.status)
            })
            .collect();
        let figure = Figure {
            title: format!("{}: profiles by closure", a.case.display()),
            panels: panels.to_vec(),
            notes,
        };
        for ext in ["svg", "png"] {
            plot::write(&a.out.join(format!("compare.{ext}")), &figure)?;
        }
    }
    eprintln!(
        "compare: {} of {} closures reached a steady state; wrote {}",
        done.len(),
        a.closures.len(),
        a.out.display()
    );
    for r in runs.iter().filter(|r| r.status != "steady") {
        let name = r
            .closure
            .clone()
            .unwrap_or_else(|| r.closure_file.display().to_string());
        eprintln!(
            "  {} — {name}: {}",
            r.status,
            r.message.as_deref().unwrap_or("")
        );
    }
    if done.is_empty() {
        let inputs = runs.iter().filter(|r| r.status == "input error").count();
        anyhow::bail!(
            "compare: none of the {} closures reached a steady state ({inputs} input errors, {} without a steady state); see {}",
            runs.len(),
            runs.len() - inputs,
            a.out.join("compare.json").display()
        );
    }
    Ok(())
}
