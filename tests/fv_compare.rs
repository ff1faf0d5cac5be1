//! `granflow compare` exit status and errors (issue 9 item 6, issue 8 item 12).

use std::path::Path;
use std::process::Command;

fn granflow(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_granflow"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn compare_fails_when_no_closure_is_steady_and_names_input_errors_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    // A μ(I) rheology on the Johnson–Jackson base of the GD99 chute is an input error, not
    // "no steady state".
    let (code, err) = granflow(&[
        "compare",
        "cases/chute/garzo-dufty.toml",
        "--closure",
        "closures/mu-i-glass-beads.toml",
        "--out",
        out,
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("none of the 1 closures reached a steady state (1 input errors"),
        "{err}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("compare.json")).unwrap())
            .unwrap();
    assert_eq!(json["runs"][0]["status"], "input error");
    assert!(json["runs"][0]["message"]
        .as_str()
        .unwrap()
        .contains("chute.base.slip"));
    // With one closure that reaches a steady state the comparison succeeds, and the figure
    // names the one it could not draw.
    let (code, err) = granflow(&[
        "compare",
        "cases/chute/garzo-dufty.toml",
        "--closure",
        "closures/garzo-dufty-frictional.toml",
        "--closure",
        "closures/mu-i-glass-beads.toml",
        "--out",
        out,
    ]);
    assert_eq!(code, Some(0), "{err}");
    let svg = std::fs::read_to_string(dir.path().join("compare.svg")).unwrap();
    assert!(svg.contains("not drawn: "), "no note on the figure");
}

#[test]
fn compare_into_an_unwritable_folder_names_it() {
    let (code, err) = granflow(&[
        "compare",
        "cases/chute/garzo-dufty.toml",
        "--closure",
        "closures/garzo-dufty-frictional.toml",
        "--out",
        "/proc/granflow-x",
    ]);
    assert_eq!(code, Some(1));
    assert!(
        err.trim().lines().count() == 1 && err.contains("/proc/granflow-x"),
        "{err}"
    );
    assert!(!Path::new("/proc/granflow-x").exists());
}
