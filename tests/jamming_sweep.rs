//! A tiny 2D jamming sweep end to end through the command line: `jamming flow` runs a grid
//! on the shared sweep runner and resumes it, `jamming analyse --format json` prints φ_J and
//! the exponents under the keys of issue 15, and `jamming hysteresis` chains its runs.

use std::path::Path;
use std::process::Command;

fn granflow(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_granflow"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "granflow {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A sweep file over the bundled base case with 64 disks and short runs.
fn sweep_file(dir: &Path, phi: &str, rate: &str) -> String {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dem/jamming-flow-2d.toml");
    let text = format!(
        "base = {base:?}\nthreads = 2\nphi = {phi}\nrate = {rate}\nstrain = 0.6\ntransient_strain = 0.2\nsamples = 32\n[set]\nparticles.n = 64\npacking.growth_steps = 4000\npacking.relax_steps = 1000\n"
    );
    let path = dir.join("sweep.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn a_tiny_flow_sweep_runs_resumes_and_is_analysed_into_the_issues_json_keys() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(tmp.path(), "[0.80, 0.82, 0.86, 0.88]", "[0.1, 0.316]");
    let out = tmp.path().join("out");
    let o = out.display().to_string();
    granflow(&["jamming", "flow", &sweep, "--out", &o]);
    let table = std::fs::read_to_string(out.join("flow.csv")).unwrap();
    assert_eq!(
        table.lines().filter(|l| !l.starts_with('#')).count(),
        1 + 8,
        "{table}"
    );
    // A second call finds every run finished (resumable by input hash).
    let again = granflow(&["jamming", "flow", &sweep, "--out", &o]);
    let log = String::from_utf8_lossy(&again.stderr);
    assert!(log.contains("8 reused, 0 run now"), "{log}");
    let a = granflow(&[
        "jamming",
        "analyse",
        &o,
        "--format",
        "json",
        "--bootstrap",
        "8",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    let phi_j = v["phi_j"].as_f64().unwrap();
    assert!((0.80..=0.88).contains(&phi_j), "{v}");
    assert!(v["phi_j_err"].is_number(), "{v}");
    for q in ["shear_stress", "pressure", "temperature"] {
        for k in [
            "exponent_phi",
            "exponent_phi_err",
            "crossover",
            "crossover_err",
        ] {
            assert!(v[q][k].is_number(), "{q}.{k} in {v}");
        }
    }
    for f in ["analysis.json", "flow-curves.svg", "collapse.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
}

#[test]
fn a_hysteresis_loop_chains_each_run_from_the_last_ones_final_state() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(tmp.path(), "[0.84]", "[0.1, 0.316]");
    let out = tmp.path().join("loop");
    let o = out.display().to_string();
    let run = granflow(&["jamming", "hysteresis", &sweep, "--out", &o]);
    let log = String::from_utf8_lossy(&run.stderr);
    // Up 0.1 → 0.316, then down to 0.1: three runs, one packing (the first).
    assert_eq!(log.matches("packing 64 particles").count(), 1, "{log}");
    let table = std::fs::read_to_string(out.join("flow.csv")).unwrap();
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .collect();
    assert_eq!(rows.len(), 3, "{table}");
    assert_eq!(
        rows.iter().filter(|r| r.starts_with("down,")).count(),
        1,
        "{table}"
    );
    // The down run at 0.1 is another run than the up run at 0.1 (another hash, another
    // folder), so the two branches can differ.
    let runs = std::fs::read_dir(out.join("runs")).unwrap().count();
    assert_eq!(runs, 3);
    let a = granflow(&["jamming", "analyse", &o]);
    assert!(String::from_utf8_lossy(&a.stdout).contains("hysteretic"));
    assert!(out.join("hysteresis.svg").exists());
}

#[test]
fn the_bundled_jamming_sweeps_load_with_their_grid_sizes() {
    // cases/dem/sweeps/ holds what README tells a user to run first; each file names its
    // base case relative to itself. The sizes are the products of the files' own lists.
    use granflow::jamming::sweep_file::{load_flow, load_hysteresis, load_oscillation};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dem/sweeps");
    let flow = load_flow(&dir.join("jamming-flow-2d-sweep.toml"), &[]).unwrap();
    assert_eq!(flow.points.len(), 5 * 4);
    let oscillate = load_oscillation(&dir.join("jamming-oscillate-2d.toml"), &[]).unwrap();
    assert_eq!(oscillate.points.len(), 2 * 3 * 2);
    let loop_ = load_hysteresis(&dir.join("jamming-hysteresis-2d.toml"), &[]).unwrap();
    assert!(!loop_.points.is_empty());
    assert_eq!(flow.base.dimension, 2);
}

#[test]
fn seeds_run_every_point_once_per_packing_and_the_base_seed_keeps_its_hash() {
    // The bundled flow sweep's base case has seed = 15: listing it among `seeds` must name
    // the same computation as not listing seeds at all (its committed runs are reused), and
    // each other seed is another packing, so another run.
    use granflow::jamming::sweep_file::{load_flow, load_hysteresis, load_oscillation};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dem/sweeps");
    let flow = dir.join("jamming-flow-2d-sweep.toml");
    let one = load_flow(&flow, &[]).unwrap();
    let two = load_flow(&flow, &["seeds=[15, 16]".to_owned()]).unwrap();
    assert_eq!(two.points.len(), 2 * one.points.len());
    let hashes = |g: &granflow::jamming::sweep_file::Grid| -> Vec<String> {
        g.points.iter().map(|p| p.hash()).collect()
    };
    let (h1, h2) = (hashes(&one), hashes(&two));
    for h in &h1 {
        assert!(h2.contains(h), "the seed-15 point {h} lost its hash");
    }
    assert_eq!(
        h2.iter().filter(|h| !h1.contains(h)).count(),
        one.points.len()
    );
    assert!(two.points.iter().any(|p| p.case.seed == 16));
    // A repeated seed is the same packing twice (one run, two rows the bootstrap would count
    // as independent): a one-line error naming the entry.
    let e = load_flow(&flow, &["seeds=[15, 16, 15]".to_owned()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("seeds[2]") && !e.contains('\n'), "{e}");
    // Loops: one per φ and packing, each chained within itself only.
    let loops = dir.join("jamming-hysteresis-2d.toml");
    let l1 = load_hysteresis(&loops, &[]).unwrap();
    let l3 = load_hysteresis(&loops, &["seeds=[1, 2, 3]".to_owned()]).unwrap();
    assert_eq!(l3.points.len(), 3 * l1.points.len());
    // Oscillatory grids run the fastest (highest ω) first.
    let osc = load_oscillation(&dir.join("jamming-oscillate-2d.toml"), &[]).unwrap();
    let w: Vec<f64> = osc
        .points
        .iter()
        .map(|p| match p.case.shear {
            granflow::dem::case::ShearSpec::Oscillatory { omega, .. } => omega,
            _ => panic!("not oscillatory"),
        })
        .collect();
    assert!(w.windows(2).all(|p| p[0] >= p[1]), "{w:?}");
    // One measured period gives G′, G″ without an error, so no table row: refused up front.
    let short = ["cycles=3".to_owned(), "transient_cycles=2".to_owned()];
    let e = load_oscillation(&dir.join("jamming-oscillate-2d.toml"), &short)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cycles") && e.contains("transient_cycles + 2 = 4") && !e.contains('\n'),
        "{e}"
    );
}

#[test]
fn an_oscillatory_folder_without_its_time_series_is_still_analysed_as_in_a_fresh_clone() {
    // A committed sweep folder keeps run.json and moduli.csv, not the runs' timeseries.csv
    // (.gitignore): the analysis must come from the table, and only the Lissajous figure,
    // drawn from the time series, is left out.
    let tmp = tempfile::tempdir().unwrap();
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dem/jamming-flow-2d.toml");
    let sweep = tmp.path().join("oscillate.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = {base:?}\nthreads = 2\nphi = [0.86, 0.90]\namplitude = [1.0e-3, 1.0e-1]\nomega = [0.1]\ncycles = 3\ntransient_cycles = 1\nsamples_per_cycle = 32\n[set]\nparticles.n = 64\npacking.growth_steps = 4000\npacking.relax_steps = 1000\n"
        ),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = out.display().to_string();
    granflow(&[
        "jamming",
        "oscillate",
        &sweep.display().to_string(),
        "--out",
        &o,
    ]);
    let args = [
        "jamming",
        "analyse",
        &o,
        "--phi-j",
        "0.8398",
        "--bootstrap",
        "8",
    ];
    granflow(&args);
    let with_series = std::fs::read_to_string(out.join("analysis.json")).unwrap();
    assert!(out.join("lissajous.svg").exists());
    std::fs::remove_file(out.join("lissajous.svg")).unwrap();
    let mut removed = 0;
    for run in std::fs::read_dir(out.join("runs")).unwrap() {
        let ts = run.unwrap().path().join("timeseries.csv");
        if ts.exists() {
            std::fs::remove_file(ts).unwrap();
            removed += 1;
        }
    }
    assert_eq!(removed, 4);
    let again = granflow(&args);
    let log = String::from_utf8_lossy(&again.stderr);
    assert!(log.contains("lissajous.svg not drawn"), "{log}");
    assert_eq!(
        std::fs::read_to_string(out.join("analysis.json")).unwrap(),
        with_series
    );
    assert!(out.join("moduli.svg").exists() && !out.join("lissajous.svg").exists());
}
