//! Issue 8, continuum half: a failed run keeps a restartable state (item 7), a
//! restart into its own folder appends to the residual history and continues the
//! snapshot series (item 9), and the column solver's memory is linear in cells
//! (item 10: the bordered Jacobian of a confined cell).

use granflow::cases::checkpoint::Checkpoint;
use granflow::cases::runner::{run_case, RunOptions};
use std::path::{Path, PathBuf};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn opts(out: &Path, sets: &[&str]) -> RunOptions {
    RunOptions {
        out: out.to_owned(),
        sets: sets.iter().map(|s| s.to_string()).collect(),
        ..RunOptions::default()
    }
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// (iteration, file) of every data set of a .pvd.
fn series(dir: &Path) -> Vec<(f64, String)> {
    let pvd = std::fs::read_to_string(dir.join("fields.pvd")).unwrap();
    pvd.split("<DataSet ")
        .skip(1)
        .map(|d| {
            let attr = |name: &str| {
                let start = d.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                d[start..start + d[start..].find('"').unwrap()].to_owned()
            };
            (attr("timestep").parse().unwrap(), attr("file"))
        })
        .collect()
}

#[test]
fn issue_8_7_a_run_failing_at_iteration_1_keeps_a_finite_restartable_state() {
    // Gravity 1e20 (with g = 1 the case's unit) makes the linear solve fail at the first
    // iteration (sparse LU "SymbolicSingular", measured). The run used to write
    // `"residual": null` (the residual of a state never observed), a checkpoint no restart
    // could read.
    let dir = tempfile::tempdir().unwrap();
    let case = repo("cases/chute/garzo-dufty.toml");
    let sets = ["chute.gravity=1e20"];
    let outcome = run_case(&case, &opts(dir.path(), &sets)).unwrap();
    let message = outcome.failure.expect("no steady state");
    assert!(message.contains("iteration 1"), "{message}");
    let s = summary(dir.path());
    assert!(s["final_residual"].as_f64().unwrap().is_finite(), "{s}");
    let text = std::fs::read_to_string(dir.path().join("checkpoint.json")).unwrap();
    assert!(!text.contains("null"), "{text}");
    let c: Checkpoint = serde_json::from_str(&text).unwrap();
    assert!(c.is_restartable());
    assert!(s["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .any(|o| o == "checkpoint.json"));
    // The restart reads it (and fails the same way, as a run, not as an input error).
    let again = tempfile::tempdir().unwrap();
    let mut o = opts(again.path(), &sets);
    o.restart = Some(dir.path().join("checkpoint.json"));
    assert!(run_case(&case, &o).unwrap().failure.is_some());
}

#[test]
fn issue_8_9_a_restart_into_its_own_folder_appends_residuals_and_continues_the_series() {
    // GD99 chute: 34 iterations uninterrupted (tests/fv_cases.rs); cut at 10, resumed in place.
    let (whole, cut) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let case = repo("cases/chute/garzo-dufty.toml");
    let full = run_case(&case, &opts(whole.path(), &[])).unwrap();
    assert!(full.failure.is_none());
    let capped = run_case(
        &case,
        &opts(
            cut.path(),
            &["solver.max_iterations=10", "output.snapshot_every=3"],
        ),
    )
    .unwrap();
    assert!(capped.failure.is_some());
    let before = series(cut.path());
    let mut o = opts(cut.path(), &["output.snapshot_every=3"]);
    o.restart = Some(cut.path().join("checkpoint.json"));
    let resumed = run_case(&case, &o).unwrap();
    assert!(resumed.failure.is_none(), "{:?}", resumed.failure);
    // residuals.csv: one row per residual of the whole run, numbered from 0 without a gap,
    // as long as the uninterrupted run's.
    let rows = |d: &Path| -> Vec<(usize, f64)> {
        std::fs::read_to_string(d.join("residuals.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let (i, r) = l.split_once(',').unwrap();
                (i.parse().unwrap(), r.parse().unwrap())
            })
            .collect()
    };
    let (a, b) = (rows(whole.path()), rows(cut.path()));
    assert_eq!(a.len(), b.len());
    for (k, (i, _)) in b.iter().enumerate() {
        assert_eq!(*i, k);
    }
    // The same residuals up to the JSON round trip of the state (relative 1e-6 is generous:
    // the state is written with 17 digits).
    for ((_, ra), (_, rb)) in a.iter().zip(&b) {
        assert!(
            (ra - rb).abs() <= 1e-6 * ra.abs().max(1e-12),
            "{ra} vs {rb}"
        );
    }
    // The series keeps every earlier snapshot and continues: iteration labels increase,
    // file numbers are consecutive, every file exists.
    let after = series(cut.path());
    assert_eq!(&after[..before.len()], &before[..]);
    assert!(after.len() > before.len() + 2, "{after:?}");
    for (k, (it, file)) in after.iter().enumerate() {
        assert_eq!(file, &format!("fields_{k:04}.vtr"));
        assert!(cut.path().join(file).exists());
        if k > 0 {
            assert!(*it > after[k - 1].0, "{after:?}");
        }
    }
    assert_eq!(
        after.last().unwrap().0,
        summary(cut.path())["iterations"].as_f64().unwrap()
    );
}

#[test]
fn issue_8_10_a_confined_column_solves_in_time_linear_in_cells() {
    // Couette cell with gravity: the top pressure borders the banded Jacobian. Given to the
    // sparse LU as one matrix it cost N³ (0.36 s at 750 cells, 15.8 s at 3000 on this
    // machine); eliminated by blocks it is linear (0.17 s and 0.40 s, 26 iterations).
    // Same iteration count at both sizes (21 and 26 measured): the bound below is on time
    // per iteration, with a factor 3 of slack for a loaded 2-core machine.
    let per_iteration = |cells: usize| {
        let dir = tempfile::tempdir().unwrap();
        let t = std::time::Instant::now();
        let o = run_case(
            &repo("cases/shear-cell/couette-gravity.toml"),
            &opts(dir.path(), &[&format!("grid.cells={cells}")]),
        )
        .unwrap();
        assert!(o.failure.is_none(), "{:?}", o.failure);
        t.elapsed().as_secs_f64() / o.summary.iterations as f64
    };
    let (small, large) = (per_iteration(500), per_iteration(4000));
    let ratio = large / small;
    assert!(
        ratio < 3.0 * 8.0,
        "8x the cells cost {ratio:.1}x per iteration"
    );
}
