//! Property test of continuum case files (issue 8, "a fuzz target stays in the
//! repo"): the bundled cases with mutated text and hostile `--set` overrides
//! either fail with one line naming the case file, or run to a result whose
//! outputs are all finite — never a panic, never NaN in an output. Memory stays
//! bounded because load refuses `grid.cells` above `MAX_CELLS` (10⁵ cells,
//! about 250 MB measured); the runs here are capped at 12 iterations so that
//! the whole property takes seconds (`cargo test --release --test fv_case_fuzz`).

use granflow::cases::runner::{run_case, RunOptions};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};
use std::path::{Path, PathBuf};

const CASES: [&str; 5] = [
    "cases/chute/garzo-dufty.toml",
    "cases/chute/mu-i-bagnold.toml",
    "cases/chute/chialvo-sundaresan.toml",
    "cases/shear-cell/couette-adiabatic.toml",
    "cases/shear-cell/couette-gravity.toml",
];

/// Keys the mutations aim at: every key of the bundled cases and a few that are not keys.
const KEYS: [&str; 27] = [
    "name",
    "closure",
    "chute.angle_deg",
    "chute.gravity",
    "chute.mass_per_area",
    "chute.rheology_phi",
    "chute.base.velocity",
    "chute.base.slip.model",
    "chute.base.slip.specularity",
    "chute.base.energy.model",
    "chute.base.energy.wall_restitution",
    "couette.gap",
    "couette.wall_speed",
    "couette.mass_per_area",
    "couette.gravity",
    "couette.slip.model",
    "couette.slip.specularity",
    "couette.energy.wall_restitution",
    "couette.rheology_phi",
    "grid.cells",
    "grid.stretching",
    "solver.tolerance",
    "solver.dt_fraction",
    "solver.start",
    "output.snapshot_every",
    "closure_overrides.material.e",
    "chute.bogus",
];

/// Values: edges of f64, out-of-range numbers, wrong types, model names.
const VALUES: [&str; 26] = [
    "0",
    "-1",
    "1e-300",
    "5e-324",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "0.5",
    "2",
    "1.0001",
    "0.99",
    "89.9",
    "1e6",
    "100001",
    "3",
    "\"x\"",
    "\"\"",
    "true",
    "{}",
    "[1, 2]",
    "\"no-slip\"",
    "\"free-slip\"",
    "{ model = \"johnson-jackson\", specularity = 0.3 }",
    "{ model = \"no-slip\", specularity = 0.5 }",
    "\"rest\"",
];

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A text mutation of a case file: drop, duplicate or truncate a line.
#[derive(Clone, Debug)]
enum Edit {
    Drop(usize),
    Duplicate(usize),
    Truncate(usize, usize),
}

fn edit(text: &str, e: &Edit) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let n = lines.len().max(1);
    match *e {
        Edit::Drop(i) => {
            lines.remove(i % n);
        }
        Edit::Duplicate(i) => {
            let l = lines[i % n].clone();
            lines.insert(i % n, l);
        }
        Edit::Truncate(i, at) => {
            let l = &mut lines[i % n];
            let cut = l
                .char_indices()
                .nth(at % (l.chars().count() + 1))
                .map_or(l.len(), |c| c.0);
            l.truncate(cut);
        }
    }
    lines.join("\n") + "\n"
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(
        prop_oneof![
            any::<usize>().prop_map(Edit::Drop),
            any::<usize>().prop_map(Edit::Duplicate),
            (any::<usize>(), any::<usize>()).prop_map(|(i, a)| Edit::Truncate(i, a)),
        ],
        0..2,
    )
}

fn sets() -> impl Strategy<Value = Vec<String>> {
    prop::collection::vec(
        (
            prop::sample::select(&KEYS[..]),
            prop::sample::select(&VALUES[..]),
        )
            .prop_map(|(k, v)| format!("{k}={v}")),
        0..3,
    )
}

/// Every number in the text files of a finished run is finite.
fn outputs_are_finite(dir: &Path) -> Result<(), String> {
    for name in ["profile.csv", "residuals.csv"] {
        let text = std::fs::read_to_string(dir.join(name)).map_err(|e| format!("{name}: {e}"))?;
        for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
            for v in line.split(',') {
                let x: f64 = v.parse().map_err(|_| format!("{name}: `{line}`"))?;
                if !x.is_finite() {
                    return Err(format!("{name}: `{line}`"));
                }
            }
        }
    }
    let summary = std::fs::read_to_string(dir.join("summary.json")).map_err(|e| e.to_string())?;
    // serde_json writes a non-finite f64 as null; the summary's only legitimate nulls are
    // "message" of a steady run and optional checks.
    let s: serde_json::Value = serde_json::from_str(&summary).map_err(|e| e.to_string())?;
    for key in [
        "final_residual",
        "pseudo_time_s",
        "layer_depth_m",
        "top_pressure_pa",
    ] {
        if !s[key].as_f64().is_some_and(f64::is_finite) {
            return Err(format!("summary.json: {key} = {}", s[key]));
        }
    }
    let checkpoint = std::fs::read_to_string(dir.join("checkpoint.json")).unwrap_or_default();
    if checkpoint.contains("null") {
        return Err("checkpoint.json holds null".into());
    }
    Ok(())
}

/// Run `case` mutated by `edits` and `sets`. `Ok(true)`: it ran and its outputs are
/// finite; `Ok(false)`: a proper one-line input error; `Err`: a violation.
fn check(case: &str, edits: &[Edit], mut sets: Vec<String>) -> Result<bool, String> {
    let dir = tempfile::tempdir().unwrap();
    let original = repo(case);
    let text = std::fs::read_to_string(&original).unwrap();
    // The mutated copy lives elsewhere: point its closure at the bundled file.
    let root = original
        .parent()
        .unwrap()
        .join("../..")
        .canonicalize()
        .unwrap();
    let mut mutated = text.replace(
        "\"../../closures/",
        &format!("\"{}/closures/", root.display()),
    );
    for e in edits {
        mutated = edit(&mutated, e);
    }
    let path = dir.path().join("case.toml");
    std::fs::write(&path, &mutated).unwrap();
    // Short runs: the property is about inputs, not convergence.
    sets.push("solver.max_iterations=12".into());
    let out = dir.path().join("out");
    let opts = RunOptions {
        out: out.clone(),
        sets,
        ..RunOptions::default()
    };
    match run_case(&path, &opts) {
        Err(e) => {
            let line = format!("{e:#}");
            if line.contains('\n') || !line.contains("case.toml") || line.len() > 600 {
                return Err(format!("not one line naming case.toml: {line}"));
            }
            Ok(false)
        }
        Ok(_) => outputs_are_finite(&out)
            .map(|()| true)
            .map_err(|why| format!("non-finite output: {why}")),
    }
}

proptest! {
    #![proptest_config(Config {
        cases: 256,
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        max_shrink_iters: 64,
        ..Config::default()
    })]

    #[test]
    fn a_mutated_case_is_a_one_line_error_naming_the_file_or_a_finite_result(
        case in prop::sample::select(&CASES[..]),
        edits in edits(),
        sets in sets(),
    ) {
        if let Err(why) = check(case, &edits, sets) {
            prop_assert!(false, "{}", why);
        }
    }
}

#[test]
fn every_bundled_case_runs_through_the_fuzz_harness_unmutated() {
    // Otherwise the property could pass on errors of the harness's own copy alone.
    for case in CASES {
        assert_eq!(check(case, &[], Vec::new()), Ok(true), "{case}");
    }
}
