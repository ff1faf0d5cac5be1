//! Property test of DEM case files (issue 8, "a fuzz target stays in the repo"): the bundled
//! DEM cases with mutated values — NaN, ±∞, ±1e308, 5e-324, 0, negative, the wrong type —
//! dropped keys, unknown keys and hostile `--set` overrides either fail to load with one line
//! naming the case file and the key, or load; a loaded case with at most [`MAX_RUN_N`]
//! particles is also run for [`RUN_STEPS`] steps, which either stops with a one-line message
//! or writes a summary and a time series whose numbers are all finite. Never a panic. Memory
//! stays bounded because load caps `particles.n`, the box size, the step and sample counts;
//! the packing's step counts are not capped, so runs are limited to cases that pack in at most
//! [`MAX_PACKING_STEPS`]. Fixed seed and case count: the same cases every CI run, a few
//! seconds in `cargo test --release --test dem_case_fuzz`.

use granflow::dem::case::load_case;
use granflow::dem::run::{run_case, RunOptions};
use proptest::prelude::*;

mod common {
    pub mod toml_mutation;
}
use common::toml_mutation::{apply, mutation, Mutation};
use proptest::test_runner::{Config, RngSeed};
use std::path::{Path, PathBuf};

/// Mutated cases per run: a load takes well under a millisecond, a run ~10 ms; 3000 took
/// 4.7 s of CPU (12.9 s wall at load average 6 on 2 cores, 2026-12-15), inside the 30 s bound.
const CASES: u32 = 3000;
/// Runs only for cases this small (tests/inputs/dem/small-3d.toml has 150 particles).
const MAX_RUN_N: usize = 200;
const RUN_STEPS: u64 = 300;
const MAX_PACKING_STEPS: u64 = 2000;

const FILES: [&str; 5] = [
    "cases/dem/dilute-3d.toml",
    "cases/dem/jamming-2d.toml",
    "cases/dem/oscillatory-2d.toml",
    "cases/dem/reference-3d.toml",
    "tests/inputs/dem/small-3d.toml",
];

/// `--set` keys: every key of the case structs and one that is not a key.
const KEYS: [&str; 33] = [
    "dimension",
    "seed",
    "particles.n",
    "particles.phi",
    "particles.diameter",
    "particles.size_ratio",
    "particles.fraction_large",
    "particles.density",
    "contact.normal",
    "contact.k_n",
    "contact.k_t_ratio",
    "contact.mu",
    "contact.gamma_n",
    "contact.gamma_t",
    "contact.restitution",
    "contact.gamma_t_ratio",
    "contact.history",
    "shear.mode",
    "shear.rate",
    "shear.amplitude",
    "shear.omega",
    "servo.pressure",
    "servo.gain",
    "run.dt",
    "run.duration",
    "run.transient",
    "run.sample_every",
    "run.blocks",
    "run.skin",
    "run.initial_theta",
    "packing.growth_steps",
    "output.checkpoint_every",
    "particles.bogus",
];

/// `--set` values (TOML text): edges of f64, out-of-range numbers, wrong types, model names.
const SET_VALUES: [&str; 22] = [
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "5e-324",
    "0",
    "-1",
    "0.5",
    "2",
    "10",
    "1e5",
    "150",
    "9223372036854775807",
    "\"x\"",
    "true",
    "[1]",
    "{}",
    "\"hertz\"",
    "\"rotate\"",
    "\"oscillatory\"",
    "{ pressure = 1, gain = 10 }",
];

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The values a mutation may put in the file.
fn value() -> impl Strategy<Value = toml::Value> {
    use toml::Value as V;
    prop_oneof![
        Just(V::Float(f64::NAN)),
        Just(V::Float(f64::INFINITY)),
        Just(V::Float(f64::NEG_INFINITY)),
        Just(V::Float(1e308)),
        Just(V::Float(-1e308)),
        Just(V::Float(5e-324)),
        Just(V::Float(0.0)),
        Just(V::Float(-1.0)),
        Just(V::Integer(0)),
        Just(V::Integer(-1)),
        Just(V::Integer(i64::MAX)),
        (1i64..400).prop_map(V::Integer),
        (-2.0f64..2.0).prop_map(V::Float),
        Just(V::String("x".repeat(1000))),
        Just(V::Boolean(true)),
        Just(V::Array(vec![V::Integer(1)])),
        Just(V::Table(toml::Table::new())),
    ]
}

fn sets() -> impl Strategy<Value = Vec<String>> {
    let set = (
        prop::sample::select(&KEYS[..]),
        prop::sample::select(&SET_VALUES[..]),
    )
        .prop_map(|(k, v)| format!("{k}={v}"));
    prop::collection::vec(set, 0..3)
}

fn one_line(what: &str, message: &str) -> Result<(), String> {
    if message.contains('\n') || message.chars().count() > 1000 {
        return Err(format!("{what} is not one short line: {message}"));
    }
    Ok(())
}

/// Every number in the summary is finite: serde_json writes a non-finite f64 as `null`, and
/// the only legitimate nulls are the window's ends when the window holds no sample and the
/// optional keys of the case echoed under `inputs` (`contact.gamma_n` or `restitution`).
fn summary_is_finite(v: &serde_json::Value, at: &str) -> Result<(), String> {
    use serde_json::Value as V;
    match v {
        V::Null if at.ends_with("_window") => Ok(()),
        V::Null => Err(format!("summary: `{at}` is null (non-finite)")),
        V::Array(a) => a.iter().try_for_each(|x| summary_is_finite(x, at)),
        V::Object(o) => o
            .iter()
            .filter(|(k, _)| !(at.is_empty() && k.as_str() == "inputs"))
            .try_for_each(|(k, x)| summary_is_finite(x, k)),
        _ => Ok(()),
    }
}

/// Every number of `timeseries.csv` parses and is finite.
fn timeseries_is_finite(dir: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).map_err(|e| e.to_string())?;
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        if !line
            .split(',')
            .all(|v| v.trim().parse::<f64>().is_ok_and(f64::is_finite))
        {
            return Err(format!("timeseries.csv: `{line}`"));
        }
    }
    Ok(())
}

/// Load `file` mutated by `mutations` and `sets`, and run it when it is small. `Ok(Some(true))`:
/// it ran with finite outputs; `Ok(Some(false))`: loaded, not run; `Ok(None)`: a proper input
/// error; `Err`: a violation.
fn check(file: &str, mutations: &[Mutation], sets: &[String]) -> Result<Option<bool>, String> {
    let original = repo(file);
    let mut t: toml::Table = std::fs::read_to_string(&original).unwrap().parse().unwrap();
    for m in mutations {
        apply(&mut t, m);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(original.file_name().unwrap());
    std::fs::write(&path, toml::to_string(&t).unwrap()).unwrap();
    let case = match load_case(&path, sets) {
        Err(e) => {
            let m = e.to_string();
            one_line("load error", &m)?;
            if !m.starts_with(&path.display().to_string()) {
                return Err(format!("load error does not name the file: {m}"));
            }
            return Ok(None);
        }
        Ok(case) => case,
    };
    if case.particles.n > MAX_RUN_N
        || case.packing.growth_steps + case.packing.relax_steps > MAX_PACKING_STEPS
    {
        return Ok(Some(false));
    }
    let out = dir.path().join("out");
    let opts = RunOptions {
        out: out.clone(),
        restart: None,
        max_steps: Some(RUN_STEPS),
    };
    match run_case(&case, &opts) {
        // A run that cannot go on (blew up) says why, on one line.
        Err(e) => one_line("run error", &format!("{e:#}")).map(|()| Some(false)),
        Ok(summary) => {
            summary_is_finite(&summary, "")?;
            timeseries_is_finite(&out)?;
            Ok(Some(true))
        }
    }
}

proptest! {
    #![proptest_config(Config {
        cases: CASES,
        rng_seed: RngSeed::Fixed(8),
        failure_persistence: None,
        max_shrink_iters: 200,
        ..Config::default()
    })]

    #[test]
    fn a_mutated_dem_case_is_a_one_line_error_naming_the_file_or_runs_to_finite_outputs(
        // Half the cases mutate the small case, the one that runs.
        file in prop_oneof![prop::sample::select(&FILES[..4]), Just(FILES[4])],
        mutations in prop::collection::vec(mutation(value()), 0..3),
        sets in sets(),
    ) {
        if let Err(why) = check(file, &mutations, &sets) {
            prop_assert!(false, "{}", why);
        }
    }
}

#[test]
fn every_bundled_dem_case_loads_through_the_fuzz_harness_and_the_small_one_runs() {
    // Otherwise the property could pass on the harness's own errors alone.
    for file in FILES {
        let ran = check(file, &[], &[]);
        let expected = Some(file.ends_with("small-3d.toml"));
        assert_eq!(ran, Ok(expected), "{file}");
    }
}

#[test]
fn a_run_cut_short_before_its_window_fills_reports_no_averages_instead_of_zeros_and_nulls() {
    // Found by this fuzz: small-3d.toml with `run.transient = 0.5` stopped after 300 steps
    // (t = 0.15, `max_steps` as tests, the library and `dem bench`'s warm-up use it) averaged
    // an empty window: p = τ = Θ = 0 and Γ/(γ̇τ) = 0/0 written as null. Such a run now gets
    // the facts without averages, as an interrupted one does.
    let dir = tempfile::tempdir().unwrap();
    let case = load_case(&repo(FILES[4]), &["run.transient=0.5".into()]).unwrap();
    let opts = RunOptions {
        out: dir.path().to_owned(),
        restart: None,
        max_steps: Some(RUN_STEPS),
    };
    let s = run_case(&case, &opts).unwrap();
    assert_eq!(s["samples_averaged"], 0, "{s}");
    assert!(
        s.get("p").is_none() && s.get("dissipation_over_input").is_none(),
        "{s}"
    );
    assert!(
        s["note"].as_str().unwrap().contains("no averages yet"),
        "{s}"
    );
    assert!(s["cpu_time_s"].as_f64().is_some_and(f64::is_finite), "{s}");
    summary_is_finite(&s, "").unwrap();
}
