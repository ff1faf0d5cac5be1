//! Run a given μ = 0 sphere state in the shear cell and print every particle's position and
//! velocity, for step-by-step comparison with a LAMMPS dump of the same state
//! (validation/dem/lammps/trajectory/README.md).
//!
//! `cargo run --release --example dem_trace -- STATE NSTEPS DT EVERY [--lag]`
//!
//! STATE: first line `N L` (cubic box edge), then N lines `x y z vx vy vz`; d = m = 1,
//! k_n = 2×10⁵, γ_n = 42.398 (e = 0.9), γ̇ = 1. Output lines: `step id x y z vx vy vz`.
//! `--lag` starts the Lees–Edwards offset at −γ̇ L_y dt, LAMMPS's one-step-lagged box tilt.

use granflow::dem::cell::{Protocol, ShearCell};
use granflow::dem::contact::{ContactLaw, HistoryRotation, NormalDamping, NormalLaw};
use granflow::dem::forces::ForceField;
use granflow::dem::lees_edwards::LeesEdwardsBox;
use granflow::dem::particles::Particles;
use nalgebra::Vector3;
use std::io::Write;

fn numbers(line: &str) -> anyhow::Result<Vec<f64>> {
    Ok(line
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()?)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [state, nsteps, dt, every, rest @ ..] = args.as_slice() else {
        anyhow::bail!("usage: dem_trace STATE NSTEPS DT EVERY [--lag]");
    };
    let (nsteps, dt, every): (u64, f64, u64) = (nsteps.parse()?, dt.parse()?, every.parse()?);
    let lag = rest.iter().any(|a| a == "--lag");
    let text = std::fs::read_to_string(state)?;
    let mut lines = text.lines();
    let head = numbers(lines.next().unwrap_or_default())?;
    let (n, l) = (head[0] as usize, head[1]);
    let rows = lines
        .take(n)
        .map(numbers)
        .collect::<anyhow::Result<Vec<_>>>()?;
    let x = rows
        .iter()
        .map(|r| Vector3::new(r[0], r[1], r[2]))
        .collect();
    let mut p = Particles::new(x, vec![0.5; n], 6.0 / std::f64::consts::PI);
    for (v, r) in p.v.iter_mut().zip(&rows) {
        *v = Vector3::new(r[3], r[4], r[5]);
    }
    let law = ContactLaw {
        normal: NormalLaw::Linear { k_n: 2.0e5 },
        damping: NormalDamping::PerMass {
            gamma_n: 42.39785712414847,
        },
        k_t: 2.0 / 7.0 * 2.0e5,
        gamma_t_ratio: 0.5,
        mu: 0.0,
        rotation: HistoryRotation::Project,
        dt,
    };
    let mut bx = LeesEdwardsBox::new(Vector3::repeat(l));
    if lag {
        bx.offset = -l * dt;
    }
    let forces = ForceField::new(law, 0.5, n);
    let mut cell = ShearCell::new(p, bx, forces, Protocol::Steady { rate: 1.0 }, None, dt)?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for _ in 0..nsteps {
        cell.advance(false)?;
        if cell.step % every == 0 {
            for (i, (x, v)) in cell.p.x.iter().zip(&cell.p.v).enumerate() {
                writeln!(
                    out,
                    "{} {} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
                    cell.step,
                    i + 1,
                    x[0],
                    x[1],
                    x[2],
                    v[0],
                    v[1],
                    v[2]
                )?;
            }
        }
    }
    Ok(())
}
