//! Property test over closure files (issue 8): mutate the bundled closure files —
//! values set to NaN, ±∞, ±huge, tiny, 0, negative or the wrong type; keys dropped;
//! unknown keys added — and check that loading and `closure shear` either give one
//! line naming the file or finite numbers, and never panic. The next parser change
//! is fuzzed too. Bounded: CASES cases take a few seconds in `cargo test --release`.

use granflow::closures::simple_shear::{self, ShearState};
use granflow::closures::{ClosureFile, ClosureKind};
use proptest::prelude::*;

mod common {
    pub mod toml_mutation;
}
use common::toml_mutation::{apply, mutation};
use std::path::{Path, PathBuf};

/// Cases per run: ~1 ms each (a parse and a few root solves), so a few seconds.
const CASES: u32 = 3000;
/// Solids fractions and inertial numbers at which every loaded closure is sheared.
const PHIS: [f64; 3] = [0.05, 0.3, 0.55];
const INERTIAL_NUMBERS: [f64; 2] = [1e-3, 0.3];

fn bundled() -> Vec<(PathBuf, toml::Table)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("closures");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let t = std::fs::read_to_string(&p).unwrap().parse().unwrap();
            (p, t)
        })
        .collect()
}

/// The replacement values a mutation may set.
fn value() -> impl Strategy<Value = toml::Value> {
    use toml::Value as V;
    prop_oneof![
        Just(V::Float(f64::NAN)),
        Just(V::Float(f64::INFINITY)),
        Just(V::Float(f64::NEG_INFINITY)),
        Just(V::Float(1e308)),
        Just(V::Float(-1e308)),
        Just(V::Float(5e-324)),
        Just(V::Float(1e-300)),
        Just(V::Float(0.0)),
        Just(V::Float(-1.0)),
        Just(V::Integer(0)),
        Just(V::Integer(i64::MAX)),
        (-2.0f64..2.0).prop_map(V::Float),
        Just(V::String("x".repeat(1000))),
        Just(V::String("none".into())),
        Just(V::Boolean(true)),
        Just(V::Array(vec![V::Integer(1)])),
        Just(V::Table(toml::Table::new())),
    ]
}

fn assert_one_line_naming(file: &Path, message: &str) {
    let name = file.display().to_string();
    assert!(
        message.starts_with(&name),
        "error must name the file: {message}"
    );
    assert!(!message.contains('\n'), "error must be one line: {message}");
    assert!(message.chars().count() < 1000, "error too long: {message}");
}

fn assert_finite(s: &ShearState) {
    let opt = [s.g0, s.theta_star, s.e, s.mu];
    let all = [
        s.phi,
        s.p_star,
        s.tau_star,
        s.stress_ratio,
        s.inertial_number,
    ];
    assert!(
        all.iter().all(|v| v.is_finite()) && opt.iter().flatten().all(|v| v.is_finite()),
        "non-finite state returned: {s:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: CASES,
        max_shrink_iters: 200,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_closure_files_give_one_line_errors_or_finite_states(
        file in 0usize..64,
        mutations in prop::collection::vec(mutation(value()), 1..4),
    ) {
        let files = bundled();
        let (original, table) = &files[file % files.len()];
        let mut t = table.clone();
        for m in &mutations {
            apply(&mut t, m);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(original.file_name().unwrap());
        std::fs::write(&path, toml::to_string(&t).unwrap()).unwrap();
        match ClosureFile::load(&path) {
            Err(e) => assert_one_line_naming(&path, &e.to_string()),
            Ok(file) => {
                let closure = file.build();
                let c = closure.as_ref();
                let mut results: Vec<Result<ShearState, String>> = PHIS
                    .iter()
                    .map(|&phi| simple_shear::at_phi(c, phi, 1.0).map_err(|e| e.to_string()))
                    .collect();
                if c.kind() == ClosureKind::Rheology {
                    results.extend(INERTIAL_NUMBERS.iter().map(|&i| {
                        simple_shear::at_inertial_number(c, i, 1.0).map_err(|e| e.to_string())
                    }));
                }
                for r in results {
                    match r {
                        Ok(s) => assert_finite(&s),
                        // The CLI prefixes the file; the library's message is one line.
                        Err(m) => assert!(!m.contains('\n'), "{m}"),
                    }
                }
            }
        }
    }
}
