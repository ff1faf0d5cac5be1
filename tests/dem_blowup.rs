//! Runs that cannot be resolved stop with the cause and keep their last good state; dilute
//! boxes run in bounded memory (issue 8, items 3, 6, 7).
//!
//! `shear.rate = 1e5` at the reference point ran to Θ = 5e47 and exited 0; `1e20` with
//! `checkpoint_every = 5` overwrote the last checkpoint with `null`s; `particles.phi = 1e-15`
//! died with "capacity overflow" in the cell grid; the pressure servo grew the box by a factor
//! 2 per step until a 21 GB allocation.

use granflow::dem::case::load_case;
use granflow::dem::checkpoint::Checkpoint;
use granflow::dem::run::{run_case, RunOptions};
use std::path::{Path, PathBuf};

fn cases() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dem")
}

fn small() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/inputs/dem/small-3d.toml")
}

fn run(
    case: &Path,
    out: &Path,
    sets: &[&str],
    max_steps: Option<u64>,
) -> anyhow::Result<serde_json::Value> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    run_case(
        &load_case(case, &sets)?,
        &RunOptions {
            out: out.to_owned(),
            restart: None,
            max_steps,
        },
    )
}

#[test]
fn a_shear_rate_the_contacts_cannot_resolve_stops_with_the_cause_and_what_to_change() {
    // γ̇ = 1e5 with k_n = 2e4, m_eff = 1/2: impacts at γ̇ d alone overlap
    // 1e5 √(0.5/2e4) = 500 d, and γ̇ dt = 50 strain per step.
    let dir = tempfile::tempdir().unwrap();
    let e = run(&small(), dir.path(), &["shear.rate=1e5"], None).expect_err("must stop");
    let line = format!("{e:#}");
    assert!(!line.contains('\n'), "{line}");
    for part in [
        "blew up",
        "overlap",
        "shear.rate",
        "run.dt",
        "contact.k_n",
        "no checkpoint",
    ] {
        assert!(line.contains(part), "no `{part}` in: {line}");
    }
    assert!(!dir.path().join("summary.json").exists());
}

#[test]
fn a_diverging_run_never_overwrites_the_last_checkpoint() {
    // γ̇ = 1e20 makes the state non-finite within the first steps; the checkpoint due at
    // step 5 must not be written over what the folder holds.
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("checkpoint.json");
    std::fs::write(&ck, "last good state").unwrap();
    let e = run(
        &small(),
        dir.path(),
        &["shear.rate=1e20", "output.checkpoint_every=5"],
        None,
    )
    .expect_err("must stop");
    assert!(format!("{e:#}").contains("blew up"), "{e:#}");
    assert_eq!(std::fs::read_to_string(&ck).unwrap(), "last good state");
    let ts = std::fs::read_to_string(dir.path().join("timeseries.csv")).unwrap();
    assert!(
        !ts.to_lowercase().contains("nan") && !ts.contains("inf"),
        "{ts}"
    );
}

#[test]
fn a_run_that_blows_up_later_keeps_its_last_good_checkpoint_and_names_it() {
    // The dilute point under a pressure servo whose target (p = 1e-3) a sheared gas cannot
    // reach: the servo expands the box at its limit (1e-3 per step), the velocity jumps
    // across it (γ̇ L_y) heat the gas (p = ρ φ Θ grows as L_y), and after ~4000 steps the
    // impacts overlap beyond d/4. The checkpoints every 1000 steps before that are good:
    // finite, and they restart.
    let dir = tempfile::tempdir().unwrap();
    let sets = [
        "particles.n=300",
        "servo.pressure=1e-3",
        "servo.gain=10",
        "run.duration=5",
        "run.transient=1",
        "output.checkpoint_every=1000",
    ];
    let e = run(&cases().join("dilute-3d.toml"), dir.path(), &sets, None).expect_err("blows up");
    let line = format!("{e:#}");
    assert!(
        line.contains("blew up") && line.contains("last good checkpoint"),
        "{line}"
    );
    assert!(line.contains("servo.pressure"), "{line}");
    let ck_path = dir.path().join("checkpoint.json");
    assert!(line.contains(&ck_path.display().to_string()), "{line}");
    let ck = Checkpoint::read(&ck_path).unwrap();
    assert!(ck.step >= 1000 && ck.step % 1000 == 0, "step {}", ck.step);
    assert!(line.contains(&format!("(step {})", ck.step)), "{line}");
    ck.check::<3>(&ck_path, 300).unwrap();
}

#[test]
fn a_gas_at_phi_1e_minus_15_runs_in_a_bounded_cell_grid() {
    // Box edge (300 π/6 / 1e-15)^{1/3} = 5.4e5 d: the cutoff-sized grid would have 5e16
    // cells. The run must complete (a dilute gas is a legitimate state) with the grid capped.
    let dir = tempfile::tempdir().unwrap();
    let s = run(
        &cases().join("dilute-3d.toml"),
        dir.path(),
        &["particles.n=300", "particles.phi=1e-15"],
        Some(400),
    )
    .unwrap();
    assert_eq!(s["steps"], 400);
    let peak_kb = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|st| {
            st.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        });
    // The whole test process, all tests of this file included, stays far below the
    // gigabytes the uncapped grid asked for.
    if let Some(kb) = peak_kb {
        assert!(kb < 1_000_000, "peak {kb} kB");
    }
}

#[test]
fn the_pressure_servo_changes_the_box_by_at_most_a_thousandth_per_step() {
    // Target pressure 1e-6 of the gas's: the servo law asks for L̇_y/L_y = g ≈ 1e7 per time
    // unit, a factor 1e3 per step at dt = 1e-4; the limit allows 1 + 1e-3 per step.
    use granflow::dem::cell::MAX_SERVO_STRAIN_PER_STEP;
    let dir = tempfile::tempdir().unwrap();
    let _ = run(
        &cases().join("dilute-3d.toml"),
        dir.path(),
        &[
            "particles.n=300",
            "servo.pressure=1e-6",
            "servo.gain=10",
            "output.checkpoint_every=10",
        ],
        Some(10),
    );
    let ck = Checkpoint::read(&dir.path().join("checkpoint.json")).unwrap();
    let l0 = ck.l[0]; // x is not servoed: the initial cubic edge
    let bound = l0 * (1.0 + MAX_SERVO_STRAIN_PER_STEP).powi(10);
    assert!(
        ck.l[1] > l0 && ck.l[1] <= bound * (1.0 + 1e-12),
        "{} vs {bound}",
        ck.l[1]
    );
}
