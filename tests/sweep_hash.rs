//! The sweep runner names a run by the hash of its full input: the same physics is the same
//! hash, any physical key changes it, output cadence does not.

use granflow::dem::case::load_case;
use granflow::sweep::input_hash;
use std::path::Path;

#[test]
fn the_input_hash_sees_every_physical_key_and_ignores_output_cadence() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/calibrate_inputs/tiny-base.toml");
    let case = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        input_hash(&load_case(&base, &sets).unwrap())
    };
    let h = case(&[]);
    assert_eq!(h.len(), 64);
    assert_eq!(h, case(&[]), "hash must be stable");
    assert_eq!(
        h,
        case(&["output.checkpoint_every=100", "output.vtk_every=7"])
    );
    for set in [
        "particles.phi=0.31",
        "contact.mu=0.1",
        "seed=8",
        "run.duration=17.0",
        "particles.n=201",
    ] {
        assert_ne!(h, case(&[set]), "{set} must change the hash");
    }
}
