//! What `granflow dem` prints for cases that used to give confusing output (issues 8 and 9):
//! a NaN range, a 309-digit number, "inf per CPU-second", "unknown field" for a continuum
//! file, and the mean shear stress of an oscillatory run.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn granflow(args: &[&str], sets: &[&str], out: &Path) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_granflow"));
    c.current_dir(root()).args(args).arg("--out").arg(out);
    for s in sets {
        c.args(["--set", s]);
    }
    c.output().unwrap()
}

/// The single error line of a failed command.
fn error_line(o: &Output) -> String {
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr).trim().to_owned();
    assert_eq!(err.lines().count(), 1, "{err}");
    err
}

#[test]
fn extreme_contact_and_particle_values_name_the_key_and_a_range_without_nan_or_long_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let run = ["dem", "run", "cases/dem/dilute-3d.toml"];
    // k_n = 1e308 made t_c = NaN and the run.dt check print "allowed range is (0, NaN]".
    for (set, key) in [
        ("contact.k_n=1e308", "contact.k_n"),
        ("particles.diameter=1e308", "particles.diameter"),
        ("particles.diameter=1e-300", "particles.diameter"),
        ("particles.density=1e300", "particles.density"),
    ] {
        let line = error_line(&granflow(&run, &[set], dir.path()));
        assert!(
            line.contains(&format!("key `{key}`")) && line.contains("allowed range"),
            "{line}"
        );
        assert!(!line.contains("NaN") && !line.contains("inf"), "{line}");
        assert!(line.len() < 300, "{line}");
    }
}

#[test]
fn a_continuum_case_given_to_dem_run_says_to_use_granflow_run() {
    let dir = tempfile::tempdir().unwrap();
    let o = granflow(
        &["dem", "run", "cases/chute/garzo-dufty.toml"],
        &[],
        dir.path(),
    );
    let line = error_line(&o);
    assert!(
        line.contains("garzo-dufty.toml")
            && line.contains("continuum case")
            && line.contains("`granflow run`"),
        "{line}"
    );
}

#[test]
fn a_benchmark_too_short_for_the_cpu_clock_prints_no_infinite_rate() {
    // 8 steps of 300 particles take far less than one 10 ms CPU clock tick.
    let dir = tempfile::tempdir().unwrap();
    let o = granflow(
        &[
            "dem",
            "bench",
            "cases/dem/dilute-3d.toml",
            "--steps",
            "8",
            "--warmup",
            "0",
        ],
        &["particles.n=300"],
        dir.path(),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("particle-steps/s wall"), "{stdout}");
    assert!(
        !stdout.contains("inf") && !stdout.contains("NaN"),
        "{stdout}"
    );
}

#[test]
fn an_oscillatory_run_prints_the_moduli_and_the_strain_amplitude() {
    // Four periods of ω = 10 (448 steps each, 22 samples per period) on 100 disks: enough
    // for G′, G″ over three whole cycles after one discarded.
    let dir = tempfile::tempdir().unwrap();
    let o = granflow(
        &["dem", "run", "cases/dem/oscillatory-2d.toml"],
        &[
            "particles.n=100",
            "shear.omega=10",
            "run.sample_every=20",
            "run.duration=2.5132741228718345",
            "run.transient=0.6283185307179586",
            "run.blocks=2",
            "packing.growth_steps=2000",
            "packing.relax_steps=500",
        ],
        dir.path(),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let headline = stdout.lines().next().unwrap();
    assert!(
        headline.starts_with("G' = ")
            && headline.contains("G'' = ")
            && headline.contains("strain amplitude γ0 = 0.02"),
        "{headline}"
    );
    assert!(
        !headline.contains("shear stress") && !headline.contains("mu ="),
        "{headline}"
    );
}
