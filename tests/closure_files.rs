//! Closure files: every shipped and every `good/` file loads and solves; every
//! `bad/` file fails with a one-line message naming the file and the key, as
//! written on the file's `# expect:` line (lumol's good/bad input tests).

use granflow::closures::simple_shear;
use granflow::closures::{ClosureFile, ClosureKind};
use std::path::{Path, PathBuf};

fn toml_files(dir: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&root)
        .unwrap_or_else(|e| panic!("{}: {e}", root.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no files in {dir}");
    files
}

#[test]
fn bad_files_give_the_expected_one_line_error() {
    for path in toml_files("tests/inputs/closures/bad") {
        let text = std::fs::read_to_string(&path).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# expect: ...`", path.display()));
        let err = ClosureFile::load(&path)
            .expect_err(&path.display().to_string())
            .to_string();
        assert!(
            err.contains(expect),
            "{}:\n  got: {err}\n  expected: {expect}",
            path.display()
        );
        assert!(
            err.starts_with(&path.display().to_string()),
            "error must name the file: {err}"
        );
        assert!(!err.contains('\n'), "error must be one line: {err}");
    }
}

#[test]
fn shipped_and_good_files_load_and_solve() {
    let mut files = toml_files("closures");
    files.extend(toml_files("tests/inputs/closures/good"));
    for path in files {
        let file = ClosureFile::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let closure = file.build();
        // Every kinetic closure has a steady state at φ = 0.3; a dilatant rheology
        // inside its φ(I) range; an incompressible one has none at given φ.
        let phi = match closure.kind() {
            ClosureKind::Rheology => 0.55,
            _ => 0.3,
        };
        let incompressible =
            closure.kind() == ClosureKind::Rheology && closure.dilatancy_phi(0.1).is_none();
        match simple_shear::at_phi(closure.as_ref(), phi, 1.0) {
            Ok(s) => {
                assert!(!incompressible);
                assert!(
                    s.p_star > 0.0 && s.tau_star > 0.0 && s.stress_ratio.is_finite(),
                    "{}",
                    path.display()
                );
                let params = closure.parameters();
                assert!(
                    params.get("kind").is_some(),
                    "provenance record names the kind"
                );
            }
            Err(e) => assert!(incompressible, "{}: {e}", path.display()),
        }
    }
}

#[test]
fn overrides_are_validated() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("closures/garzo-dufty.toml");
    let err = ClosureFile::load(&path)
        .unwrap()
        .with_material(Some(1.5), None)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("material.e") && err.contains("(0, 1]"),
        "{err}"
    );
    let mu_i = Path::new(env!("CARGO_MANIFEST_DIR")).join("closures/mu-i-glass-beads.toml");
    assert!(ClosureFile::load(&mu_i)
        .unwrap()
        .with_material(Some(0.9), None)
        .is_err());
}
