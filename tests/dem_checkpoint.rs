//! A run interrupted at a checkpoint and restarted continues bit-for-bit: particles, spins,
//! tangential spring history, Lees–Edwards offset and the samples equal those of the
//! uninterrupted run.

use granflow::dem::case::load_case;
use granflow::dem::checkpoint::Checkpoint;
use granflow::dem::run::{run_case, RunOptions};
use std::path::Path;

const CASE: &str = r#"
dimension = 3
seed = 9
[particles]
n = 150
phi = 0.55
diameter = 1.0
density = 1.909859317102744
[contact]
normal = "linear"
k_n = 2.0e4
mu = 0.5
gamma_n = 20.0
gamma_t = 10.0
history = "project"
[shear]
mode = "steady"
rate = 1.0
[run]
dt = 5.0e-4
duration = 0.6
transient = 0.1
sample_every = 20
blocks = 4
[packing]
growth_steps = 500
relax_steps = 100
"#;

fn run(dir: &Path, restart: Option<&Path>, max_steps: Option<u64>) -> Checkpoint {
    let case_path = dir.join("case.toml");
    std::fs::write(&case_path, CASE).unwrap();
    let case = load_case(&case_path, &[]).unwrap();
    let out = dir.join("out");
    run_case(
        &case,
        &RunOptions {
            out: out.clone(),
            restart: restart.map(Path::to_owned),
            max_steps,
        },
    )
    .unwrap();
    Checkpoint::read(&out.join("checkpoint.json")).unwrap()
}

#[test]
fn restart_reproduces_the_uninterrupted_trajectory_bit_for_bit() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let c = tempfile::tempdir().unwrap();
    let full = run(a.path(), None, None);
    let half = run(b.path(), None, Some(600));
    assert_eq!(half.step, 600);
    std::fs::copy(
        b.path().join("out/checkpoint.json"),
        c.path().join("half.json"),
    )
    .unwrap();
    let resumed = run(c.path(), Some(&c.path().join("half.json")), None);
    assert_eq!(full.step, 1200);
    assert_eq!(resumed.step, full.step);
    // Exact equality (not a tolerance): the restart must not perturb a single bit.
    assert_eq!(resumed.x, full.x);
    assert_eq!(resumed.v, full.v);
    assert_eq!(resumed.w, full.w);
    assert_eq!(resumed.history, full.history);
    assert!(
        full.history.iter().any(|&s| s != 0.0),
        "no tangential history to test"
    );
    assert_eq!(resumed.offset, full.offset);
    assert_eq!(resumed.samples, full.samples);
    let ts = |d: &Path| std::fs::read_to_string(d.join("out/timeseries.csv")).unwrap();
    assert_eq!(ts(c.path()), ts(a.path()));
}
