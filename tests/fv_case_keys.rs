//! The case-key reference (issue 9 item 13): docs/case-keys.md is the output of
//! `granflow case keys`, and that output covers every key the structs have and
//! every range load checks.

use granflow::cases::file::RANGES;
use granflow::cases::keys::{case_keys, markdown};
use std::path::Path;

#[test]
fn docs_case_keys_md_is_the_output_of_granflow_case_keys() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/case-keys.md");
    let file = std::fs::read_to_string(&path).unwrap();
    assert!(
        file == markdown(),
        "docs/case-keys.md is stale: regenerate with `granflow case keys > docs/case-keys.md`"
    );
}

#[test]
fn every_checked_range_belongs_to_a_listed_key_and_models_list_their_choices() {
    let keys = case_keys();
    for r in RANGES {
        let doc = keys.iter().find(|d| d.key == r.key);
        let doc = doc.unwrap_or_else(|| panic!("range of `{}` has no key in the structs", r.key));
        assert!(doc.allowed.starts_with(&r.interval()), "{doc:?}");
    }
    for model in [
        "couette.slip.model",
        "chute.base.energy.model",
        "solver.start",
    ] {
        let d = keys.iter().find(|d| d.key == model).unwrap();
        assert!(d.allowed.contains('`'), "{d:?}");
    }
    // Defaults come from serde: the solver's tolerance, the grid's stretching.
    let default = |k: &str| keys.iter().find(|d| d.key == k).unwrap().default.clone();
    assert_eq!(default("solver.tolerance"), "`1e-9`");
    assert_eq!(default("grid.stretching"), "`1`");
    assert_eq!(default("grid.cells"), "required");
}
