//! Run a small DEM shear cell from Rust code and read its summary.
//!
//! 256 frictional spheres at φ = 0.55 (linear spring-dashpot, k_n = 2e4, γ_n = 20, μ = 0.5:
//! t_c = 1.6e-2, dt = t_c/32) under Lees–Edwards shear at γ̇ = 1 for strain 5, in units
//! d = m = 1. The case is built as a struct and range-checked by the code that checks case
//! files; the run writes its usual outputs to a temporary folder and returns the summary, from
//! which the example reads the dimensionless groups Θ* = Θ/(γ̇d)², p* = p/(ρ_s γ̇²d²) and τ/p,
//! each with its block standard error.
//!
//! Run: `cargo run --release --example dem_shear_cell`

use granflow::dem::case::*;
use granflow::dem::run::{run_case, RunOptions};
use serde::Deserialize;
use std::path::Path;

/// The summary keys read here (`summary.json` holds many more).
#[derive(Deserialize)]
struct Groups {
    theta_star: f64,
    theta_star_err: f64,
    p_star: f64,
    p_star_err: f64,
    stress_ratio: f64,
    stress_ratio_err: f64,
    samples_averaged: usize,
    steps: u64,
}

pub fn main() -> anyhow::Result<()> {
    let case = DemCase {
        dimension: 3,
        seed: 9,
        particles: ParticlesSpec {
            n: 256,
            phi: 0.55,
            diameter: 1.0,
            size_ratio: 1.0,
            fraction_large: 0.5,
            density: 6.0 / std::f64::consts::PI, // m = 1 for d = 1
        },
        contact: ContactSpec {
            normal: NormalModel::Linear,
            k_n: 2e4,
            k_t_ratio: 2.0 / 7.0,
            mu: 0.5,
            gamma_n: Some(20.0),
            gamma_t: Some(10.0),
            restitution: None,
            gamma_t_ratio: None,
            history: HistoryModel::Project,
        },
        shear: ShearSpec::Steady { rate: 1.0 },
        servo: None,
        run: RunSpec {
            dt: 5e-4,
            duration: 5.0,
            transient: 1.0,
            sample_every: 20,
            blocks: 5,
            skin: 0.3,
            initial_theta: 0.01,
        },
        packing: PackingSpec {
            growth_steps: 1000,
            relax_steps: 200,
        },
        output: OutputSpec::default(),
    };
    case.validate(Path::new("<in-memory case>"))?;
    let out = std::env::temp_dir().join("granflow-example-dem-shear-cell");
    let summary = run_case(
        &case,
        &RunOptions {
            out: out.clone(),
            restart: None,
            max_steps: None,
        },
    )?;
    let g: Groups = serde_json::from_value(summary)?;
    println!(
        "{} steps, {} samples averaged (outputs in {})",
        g.steps,
        g.samples_averaged,
        out.display()
    );
    println!("Theta* = {:.4} ± {:.4}", g.theta_star, g.theta_star_err);
    println!("p*     = {:.3} ± {:.3}", g.p_star, g.p_star_err);
    println!("tau/p  = {:.4} ± {:.4}", g.stress_ratio, g.stress_ratio_err);
    Ok(())
}
