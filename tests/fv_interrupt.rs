//! Issue 8 item 8, continuum half: Ctrl-C is a request. The run finishes its
//! pseudo-time iteration, writes a checkpoint, a summary marked "interrupted" and
//! whole CSV lines, and returns `interrupt::Interrupted` (the binary exits
//! non-zero); `--restart` from that checkpoint completes the run. One test per
//! binary: the request flag is process-wide.

use granflow::cases::runner::{run_case, RunOptions};
use granflow::interrupt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Every line of every CSV file of `dir` has as many fields as its header.
fn csv_lines_are_whole(dir: &Path) {
    for name in ["residuals.csv", "profile.csv"] {
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        assert!(text.ends_with('\n'), "{name} ends in a torn line");
        let mut lines = text.lines().filter(|l| !l.starts_with('#'));
        let fields = lines.next().unwrap().split(',').count();
        for l in lines {
            assert_eq!(l.split(',').count(), fields, "{name}: `{l}`");
        }
    }
}

#[test]
fn an_interrupt_checkpoints_marks_the_summary_and_the_restart_finishes_the_run() {
    // In-process request: the run stops after its first accepted iteration.
    let (whole, cut) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let case = repo("cases/chute/garzo-dufty.toml");
    let opts = |out: &Path| RunOptions {
        out: out.to_owned(),
        sets: vec!["output.checkpoint_every=0".into()],
        ..RunOptions::default()
    };
    let full = run_case(&case, &opts(whole.path())).unwrap();
    assert!(full.failure.is_none());
    interrupt::request();
    let err = run_case(&case, &opts(cut.path())).unwrap_err();
    interrupt::reset();
    let stop = err
        .downcast_ref::<interrupt::Interrupted>()
        .unwrap_or_else(|| panic!("not an interrupt: {err:#}"));
    assert_eq!(stop.what, "iteration 1");
    assert_eq!(stop.checkpoint, cut.path().join("checkpoint.json"));
    let s = summary(cut.path());
    assert_eq!(s["status"], "interrupted");
    assert_eq!(s["iterations"], 1);
    csv_lines_are_whole(cut.path());
    let mut o = opts(cut.path());
    o.restart = Some(stop.checkpoint.clone());
    let resumed = run_case(&case, &o).unwrap();
    assert!(resumed.failure.is_none(), "{:?}", resumed.failure);
    assert_eq!(resumed.summary.iterations, full.summary.iterations);

    // End to end: SIGINT to the binary in the middle of a long run (20 000 cells of the
    // GD99 chute take ~0.2 s per iteration on this machine; the run needs far more than the
    // second it is given).
    let out = tempfile::tempdir().unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_granflow"))
        .args(["run", case.to_str().unwrap(), "--out"])
        .arg(out.path())
        .args([
            "--set",
            "grid.cells=20000",
            "--set",
            "output.checkpoint_every=0",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let t = Instant::now();
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("interrupted: iteration"), "{stderr}");
    // It stopped within an iteration or two, not at the end of the run.
    assert!(t.elapsed() < Duration::from_secs(20), "{:?}", t.elapsed());
    assert_eq!(summary(out.path())["status"], "interrupted");
    assert!(out.path().join("checkpoint.json").exists());
    csv_lines_are_whole(out.path());
}
