//! The library examples (issue 9, item 16) run to their end: each is compiled into this test
//! as a module and its `main` called, so `cargo test` fails when an example stops compiling,
//! errors, or — the chute — finds τ/p ≠ tan θ on a face of its steady profile, or — the shear
//! cell — reads a summary group that is missing or non-finite (null).

#[path = "../examples/chute_in_code.rs"]
mod chute_in_code;
#[path = "../examples/dem_shear_cell.rs"]
mod dem_shear_cell;

#[test]
fn the_chute_example_solves_a_closure_built_in_memory_with_tau_over_p_equal_to_tan_theta() {
    chute_in_code::main().unwrap();
}

#[test]
fn the_dem_shear_cell_example_runs_and_reads_finite_groups_from_its_summary() {
    dem_shear_cell::main().unwrap();
}
