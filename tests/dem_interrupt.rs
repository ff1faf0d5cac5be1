//! Ctrl-C is a request, not a kill (issue 8, item 8): the run finishes the step it is in,
//! writes a checkpoint, a summary marked "interrupted" and whole CSV lines, and returns
//! `interrupt::Interrupted` (the binary exits non-zero). Before, SIGINT killed the process
//! at once and `timeseries.csv` ended in a torn line that `dem plot` could not read.
//!
//! The flag is process-wide, so the test that raises it from code is the only one in this
//! file that runs the library in-process; the other drives the binary.

use granflow::dem::case::load_case;
use granflow::dem::checkpoint::Checkpoint;
use granflow::dem::run::{run_case, RunOptions};
use granflow::interrupt::{self, Interrupted};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

fn small() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/inputs/dem/small-3d.toml")
}

/// Data lines (not `#`, not the header) of a time series, and whether the file ends in a
/// whole line with as many fields as the header on every line.
fn series(path: &Path) -> (usize, bool) {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let Some(header) = lines.next() else {
        return (0, false);
    };
    let width = header.split(',').count();
    let rows: Vec<&str> = lines.collect();
    let whole = text.ends_with('\n') && rows.iter().all(|r| r.split(',').count() == width);
    (rows.len(), whole)
}

fn wait_for(what: &str, limit: Duration, mut done: impl FnMut() -> bool) {
    let t = Instant::now();
    while !done() {
        assert!(t.elapsed() < limit, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn run(
    out: &Path,
    restart: Option<&Path>,
    max_steps: Option<u64>,
) -> anyhow::Result<serde_json::Value> {
    let case = load_case(&small(), &["run.duration=50".into()])?;
    run_case(
        &case,
        &RunOptions {
            out: out.to_owned(),
            restart: restart.map(Path::to_owned),
            max_steps,
        },
    )
}

#[test]
fn an_interrupt_request_stops_packing_at_once_and_shearing_after_the_step_with_a_checkpoint_that_restarts_bit_for_bit(
) {
    let dir = tempfile::tempdir().unwrap();
    // Raised before the run: the packing stops at its first step, with nothing to restart
    // from, and says so (one test, so that the process-wide flag is raised once at a time).
    interrupt::request();
    let e = run(&dir.path().join("packing"), None, None).expect_err("interrupted");
    interrupt::reset();
    let line = format!("{e:#}");
    assert!(
        line.contains("interrupted at packing step 1 of 600")
            && line.contains("nothing to restart from"),
        "{line}"
    );
    let out = dir.path().join("interrupted");
    let ts = out.join("timeseries.csv");
    let watcher = {
        let ts = ts.clone();
        std::thread::spawn(move || {
            wait_for("samples", Duration::from_secs(120), || series(&ts).0 >= 3);
            interrupt::request();
        })
    };
    // 100 000 steps: far more than the watcher needs to see three samples.
    let e = run(&out, None, None).expect_err("interrupted");
    watcher.join().unwrap();
    interrupt::reset();
    let i = e
        .downcast_ref::<Interrupted>()
        .expect("an Interrupted error");
    assert_eq!(i.checkpoint, out.join("checkpoint.json"));
    let ck = Checkpoint::read(&i.checkpoint).unwrap();
    assert!(ck.step > 0 && ck.step < 100_000, "step {}", ck.step);
    assert!(i.what.contains(&format!("step {}", ck.step)), "{}", i.what);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    assert_eq!(summary["steps"], ck.step);
    let (rows, whole) = series(&ts);
    assert!(
        whole && rows == ck.samples.len(),
        "{rows} rows, {} samples",
        ck.samples.len()
    );

    // The restarted run and an uninterrupted one, both to 100 steps past the interrupt.
    let end = ck.step + 100;
    run(&dir.path().join("resumed"), Some(&i.checkpoint), Some(end)).unwrap();
    run(&dir.path().join("straight"), None, Some(end)).unwrap();
    let read = |d: &str| Checkpoint::read(&dir.path().join(d).join("checkpoint.json")).unwrap();
    let (a, b) = (read("resumed"), read("straight"));
    assert_eq!(a.step, end);
    assert_eq!(
        (&a.x, &a.v, &a.w, &a.history),
        (&b.x, &b.v, &b.w, &b.history)
    );
    assert_eq!(a.samples, b.samples);
}

#[test]
fn sigint_to_the_binary_leaves_a_restartable_checkpoint_and_a_whole_time_series() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let bin = env!("CARGO_BIN_EXE_granflow");
    let mut child = Command::new(bin)
        .args(["dem", "run"])
        .arg(small())
        .args(["--set", "run.duration=500", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Collect stderr (not a terminal: progress comes as lines) while the run goes on.
    let lines = Arc::new(Mutex::new(Vec::<String>::new()));
    let reader = {
        let lines = lines.clone();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines() {
                lines.lock().unwrap().push(l.unwrap_or_default());
            }
        })
    };
    // A progress line (one per 5 % of 10⁶ steps, at most one a second) shows the run is in
    // its shear steps with samples written.
    wait_for("a progress line", Duration::from_secs(120), || {
        lines.lock().unwrap().iter().any(|l| l.starts_with("step "))
    });
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    reader.join().unwrap();
    let stderr = lines.lock().unwrap().join("\n");
    assert!(!status.success(), "{stderr}");
    assert!(
        stderr.contains("packing 150 particles to φ = 0.55"),
        "{stderr}"
    );
    let progress = stderr.lines().find(|l| l.starts_with("step ")).unwrap();
    assert!(
        progress.contains("/1000000 (") && progress.contains("eta"),
        "{progress}"
    );
    assert!(stderr.contains("error: interrupted: step"), "{stderr}");
    let (rows, whole) = series(&out.join("timeseries.csv"));
    assert!(rows > 0 && whole, "{rows} rows, whole = {whole}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"interrupted\""), "{summary}");

    // Continue to a little past the interrupt (and at least to the averaging window).
    let ck = Checkpoint::read(&out.join("checkpoint.json")).unwrap();
    let duration = (ck.step as f64 * 5e-4 + 0.05).max(0.2);
    let again = dir.path().join("again");
    let res = Command::new(bin)
        .args(["dem", "run"])
        .arg(small())
        .args(["--set", &format!("run.duration={duration}"), "--restart"])
        .arg(out.join("checkpoint.json"))
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert!(
        res.status.success(),
        "{}",
        String::from_utf8_lossy(&res.stderr)
    );
    let (rows_again, whole) = series(&again.join("timeseries.csv"));
    assert!(whole && rows_again > rows, "{rows_again} rows after {rows}");
}
