//! `granflow dem plot` on the output of `granflow dem run`, as a user calls them: the run's CSVs
//! carry their provenance, the figure is written, and a wrong column or label count is a
//! one-line error that names what is wrong.

use std::path::Path;
use std::process::{Command, Output};

const CASE: &str = r#"
dimension = 2
seed = 4
[particles]
n = 60
phi = 0.5
diameter = 1.0
density = 1.0
[contact]
normal = "linear"
k_n = 1.0e4
mu = 0.3
restitution = 0.8
[shear]
mode = "steady"
rate = 1.0
[run]
dt = 5.0e-4
duration = 0.5
transient = 0.1
sample_every = 10
blocks = 4
[packing]
growth_steps = 300
relax_steps = 50
[output]
vtk_every = 0
checkpoint_every = 0
"#;

fn granflow(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granflow"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run granflow")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn plots_a_run_and_names_bad_columns() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("case.toml"), CASE).unwrap();
    let run = granflow(d, &["dem", "run", "case.toml", "--out", "run"]);
    assert!(run.status.success(), "{}", stderr(&run));
    // Each CSV opens with what wrote it and every input (the brief's provenance rule), as
    // `#` lines that CSV readers skip.
    for csv in ["timeseries.csv", "g_r.csv"] {
        let text = std::fs::read_to_string(d.join("run").join(csv)).unwrap();
        let mut lines = text.lines();
        let who = lines.next().unwrap();
        assert!(
            who.starts_with("# granflow ") && who.contains("dem run case.toml"),
            "{csv}: {who}"
        );
        let inputs = lines.next().unwrap();
        assert!(
            inputs.starts_with("# inputs: {") && inputs.contains("\"k_n\":10000.0"),
            "{csv}: {inputs}"
        );
    }

    let plot = granflow(
        d,
        &[
            "dem",
            "plot",
            "run",
            "--quantity",
            "theta,z",
            "--block",
            "0.1",
            "--label",
            "my run",
            "--out",
            "fig.svg",
        ],
    );
    assert!(plot.status.success(), "{}", stderr(&plot));
    let svg = std::fs::read_to_string(d.join("fig.svg")).unwrap();
    assert!(svg.contains("my run"), "legend label missing");
    assert!(svg.contains("Θ"), "axis label missing");

    let bad = granflow(d, &["dem", "plot", "run", "--quantity", "temperature"]);
    assert!(!bad.status.success());
    let msg = stderr(&bad);
    assert!(
        msg.contains("timeseries.csv") && msg.contains("`temperature`") && msg.contains("theta"),
        "{msg}"
    );

    std::fs::write(d.join("empty.csv"), "strain,theta\n").unwrap();
    let empty = stderr(&granflow(
        d,
        &["dem", "plot", "empty.csv", "--quantity", "theta"],
    ));
    assert!(empty.contains("empty.csv: no samples"), "{empty}");

    let missing = stderr(&granflow(d, &["dem", "plot", "no-such-run"]));
    assert_eq!(missing.matches("no-such-run").count(), 1, "{missing}");
    assert_eq!(missing.trim().lines().count(), 1, "{missing}");

    let labels = granflow(d, &["dem", "plot", "run", "--label", "a", "--label", "b"]);
    assert!(!labels.status.success());
    assert!(
        stderr(&labels).contains("2 labels for 1 runs"),
        "{}",
        stderr(&labels)
    );
}
