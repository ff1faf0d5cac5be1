//! Restarting from a checkpoint that is valid JSON for the same case but whose arrays do not
//! fit (issue 8, item 2: `x`, `v`, `radius`, `history`, `list_j`, `l` shortened, indices out
//! of range) used to panic in dem/cell.rs, dem/forces.rs or nalgebra; each is now a one-line
//! error naming the checkpoint file and the field. A restart asked to end before the
//! checkpoint's time (item 9) is refused the same way.

use granflow::dem::case::load_case;
use granflow::dem::run::{run_case, RunOptions};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn case_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/inputs/dem/small-3d.toml")
}

fn run(
    out: &Path,
    restart: Option<&Path>,
    sets: &[&str],
    max_steps: Option<u64>,
) -> anyhow::Result<Value> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let case = load_case(&case_path(), &sets)?;
    run_case(
        &case,
        &RunOptions {
            out: out.to_owned(),
            restart: restart.map(Path::to_owned),
            max_steps,
        },
    )
}

/// The error line of a restart from `ck` (the CLI prints `{:#}`).
fn restart_error(dir: &Path, ck: &Path, sets: &[&str]) -> String {
    let e = run(&dir.join("restarted"), Some(ck), sets, None).expect_err("restart must fail");
    let line = format!("{e:#}");
    assert!(!line.contains('\n'), "not one line: {line}");
    line
}

#[test]
fn a_checkpoint_with_arrays_that_do_not_fit_is_a_one_line_error_naming_the_file_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    run(&dir.path().join("first"), None, &[], Some(200)).unwrap();
    let text = std::fs::read_to_string(dir.path().join("first/checkpoint.json")).unwrap();
    let good: Value = serde_json::from_str(&text).unwrap();
    assert!(
        !good["list_j"].as_array().unwrap().is_empty(),
        "no pairs to corrupt"
    );
    let pop = |field: &'static str| {
        move |v: &mut Value| {
            v[field].as_array_mut().unwrap().pop();
        }
    };
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(&str, &str, Edit)> = vec![
        ("x shortened", "`x`", Box::new(pop("x"))),
        ("v shortened", "`v`", Box::new(pop("v"))),
        ("w shortened", "`w`", Box::new(pop("w"))),
        ("f shortened", "`f`", Box::new(pop("f"))),
        ("radius shortened", "`radius`", Box::new(pop("radius"))),
        ("history shortened", "`history`", Box::new(pop("history"))),
        ("list_j shortened", "list_j", Box::new(pop("list_j"))),
        (
            "list_start shortened",
            "`list_start`",
            Box::new(pop("list_start")),
        ),
        ("l shortened", "`l`", Box::new(pop("l"))),
        (
            "sigma_ref shortened",
            "`sigma_ref`",
            Box::new(pop("sigma_ref")),
        ),
        (
            "near_sigma shortened",
            "`near_sigma`",
            Box::new(pop("near_sigma")),
        ),
        (
            "a neighbour index past the last particle",
            "`list_j`",
            Box::new(|v: &mut Value| v["list_j"][0] = 1_000_000.into()),
        ),
        (
            "a position outside the box",
            "`x`",
            Box::new(|v: &mut Value| v["x"][4] = 1e9.into()),
        ),
        (
            "a negative radius",
            "`radius`",
            Box::new(|v: &mut Value| v["radius"][7] = (-0.5).into()),
        ),
    ];
    for (what, field, edit) in &cases {
        let mut v = good.clone();
        edit(&mut v);
        let ck = dir.path().join("corrupt.json");
        std::fs::write(&ck, serde_json::to_string(&v).unwrap()).unwrap();
        let line = restart_error(dir.path(), &ck, &[]);
        assert!(
            line.contains("corrupt.json") && line.contains(field),
            "{what}: {line}"
        );
    }
}

#[test]
fn a_restart_asked_to_end_before_the_checkpoint_is_refused() {
    // The checkpoint is at step 600 (t = 0.3); run.duration = 0.2 ends at step 400: the
    // loop would not run and the summary would average samples past the requested end.
    let dir = tempfile::tempdir().unwrap();
    run(&dir.path().join("first"), None, &[], Some(600)).unwrap();
    let ck = dir.path().join("first/checkpoint.json");
    let line = restart_error(dir.path(), &ck, &["run.duration=0.2"]);
    assert!(
        line.contains("checkpoint.json")
            && line.contains("run.duration = 0.2")
            && line.contains("t = 0.3"),
        "{line}"
    );
    // Continuing to a later end is what a restart is for.
    let s = run(
        &dir.path().join("later"),
        Some(&ck),
        &["run.duration=0.4"],
        None,
    )
    .unwrap();
    assert_eq!(s["steps"], 800);
}
