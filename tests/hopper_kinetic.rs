//! The kinetic-theory hopper (issue 11 items 3 and 5, src/cases/hopper_kinetic.rs
//! on src/fv/compressible_surface.rs): a tiny GD99 + Srivastava–Sundaresan silo
//! discharges into its catch bin at a rate that becomes steady, with the solids
//! mass of the whole grid conserved to round-off; the closures it cannot run are
//! refused with a message naming why.

mod common {
    pub mod case_run;
}
use common::case_run::{cell_array, cell_array_names, opts, repo};
use granflow::cases::runner::{run, Outcome, TransientOutcome};
use std::path::Path;

fn tiny(out: &Path, sets: &[&str]) -> anyhow::Result<TransientOutcome> {
    match run(
        &repo("tests/hopper_cases/tiny-kinetic-silo.toml"),
        &opts(out, sets, None),
    )? {
        Outcome::Transient(o) => Ok(*o),
        Outcome::Steady(_) => panic!("a hopper case is transient"),
    }
}

#[test]
fn a_tiny_kinetic_silo_discharges_steadily_into_its_bin_with_the_solids_mass_conserved() {
    let dir = tempfile::tempdir().unwrap();
    let o = tiny(dir.path(), &[]).unwrap();
    let s = &o.summary;
    assert!(o.failure.is_none(), "{:?}", o.failure);
    let b = s.mass_balance;
    // Initial mass: ρ_s φ L H per metre of depth, 2450 × 0.6 × 0.024 × 0.03 kg/m
    // (the vacuum above the fill, φ = 1e-6, adds 1e-6 × 2450 × 0.024 × 0.01).
    approx::assert_relative_eq!(
        b.initial_mass,
        2450.0 * (0.6 * 0.024 * 0.03 + 1e-6 * 0.024 * 0.01),
        max_relative = 1e-12
    );
    // The rate is what the container lost; the independent check is the whole
    // grid: container + bin (+ the orifice's floor cells) from the last snapshot's
    // φ must still hold M(0), because continuity is a sum of face fluxes solved to
    // round-off (compressible.rs module notes). The bin starts with the vacuum's
    // φ = 1e-6 in its 6 × 15 cells and the floor's 2 orifice cells.
    let pvd = std::fs::read_to_string(dir.path().join("fields.pvd")).unwrap();
    let last = pvd
        .split("file=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .last()
        .unwrap()
        .to_owned();
    let snapshot = dir.path().join(&last);
    let phi = cell_array(&snapshot, "phi");
    let container = cell_array(&snapshot, "container");
    // Planar, Δ = 2 mm, mirrored: 2 ρ_s Δ² Σ φ.
    let cell = 2.0 * 2450.0 * 0.002 * 0.002;
    let total: f64 = phi.iter().sum::<f64>() * cell;
    let inside: f64 = phi.iter().zip(&container).map(|(p, c)| p * c).sum::<f64>() * cell;
    let bin0 = 1e-6 * (6.0 * 15.0 + 2.0) * cell;
    println!(
        "kinetic silo: {} steps, {:.2} s wall, M0 {:.6e}, container {:.6e}, discharged {:.6e}, grid total {:.6e}, balance {:.1e}, steady {:?}",
        s.steps, s.wall_time_s, b.initial_mass, inside, b.discharged, total, b.worst_relative_error, s.steady_rate
    );
    approx::assert_relative_eq!(total, b.initial_mass + bin0, max_relative = 1e-10);
    approx::assert_relative_eq!(inside, b.final_mass, max_relative = 1e-10);
    assert!(b.worst_relative_error <= 1e-10, "{b:?}");
    // It discharges: measured 31 % of the fill in the bin by 0.1 s.
    assert!(b.discharged > 0.2 * b.initial_mass, "{b:?}");
    // At a rate that is positive once the orifice flow has formed and then steady:
    // the plateau of summary.json (block rates within ±5 % of their mean) starts
    // by 0.06 s (measured: the rate grows for 0.05 s, then stays within ±1 %) and
    // lasts to the end.
    assert!(o.rows.iter().filter(|r| r.t > 0.005).all(|r| r.rate > 0.0));
    let steady = s.steady_rate.as_ref().expect("a plateau");
    assert!(steady.window_s[0] <= 0.06, "{steady:?}");
    assert!((steady.window_s[1] - 0.1).abs() < 1e-12, "{steady:?}");
    assert!(steady.spread <= 0.05 && steady.rate > 0.0, "{steady:?}");
    for want in ["phi", "velocity", "p", "theta", "container", "open"] {
        assert!(
            cell_array_names(&snapshot).iter().any(|n| n == want),
            "{want}"
        );
    }
    assert!(dir.path().join("discharge.csv").exists());
    assert!(dir.path().join("summary.json").exists());
}

#[test]
fn a_closure_without_an_energy_equation_or_a_fill_above_its_limit_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Chialvo–Sundaresan 2013: Θ is algebraic, the compressible mode has nothing to transport.
    let cs = format!(
        "closure=\"{}\"",
        repo("closures/chialvo-sundaresan-2013.toml").display()
    );
    let e = tiny(dir.path(), &[&cs, "closure_overrides={}"])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no granular-energy equation") && !e.contains('\n'),
        "{e}"
    );
    // φ at random close packing, where the Torquato g0 and the frictional pressure diverge.
    let e = tiny(dir.path(), &["hopper.kinetic.fill_phi=0.64"])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("hopper.kinetic.fill_phi") && e.contains("diverge") && !e.contains('\n'),
        "{e}"
    );
    // A μ(I) closure with the kinetic table.
    let mu_i = format!(
        "closure=\"{}\"",
        repo("closures/mu-i-glass-beads.toml").display()
    );
    let e = tiny(dir.path(), &[&mu_i, "closure_overrides={}"])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("[hopper.kinetic] is for kinetic-theory closures"),
        "{e}"
    );
}

#[test]
fn a_discharge_frozen_at_a_finite_pressure_phi_limit_stops_with_an_arrest_message() {
    // The seed's Chialvo–Sundaresan stack (φ limit 0.587, where its linearised g0 keeps the
    // pressure finite) lets 0.6 % of the fill out; then a corner cell reaches the limit and
    // the grid-wide φ correction freezes (validation/hopper/README.md, "Kinetic-theory silo"):
    // the rate falls by 12 decades within 0.001 s. The run must stop there with a one-line
    // error that says why, not run on to its stop time and report "no steady rate".
    let dir = tempfile::tempdir().unwrap();
    let cs = format!(
        "closure=\"{}\"",
        repo("closures/chialvo-sundaresan.toml").display()
    );
    let o = tiny(
        dir.path(),
        &[
            &cs,
            "closure_overrides.material.phi_max=0.587",
            "hopper.kinetic.fill_phi=0.55",
        ],
    )
    .unwrap();
    let e = o.failure.expect("the run stops with an error");
    assert!(
        e.contains("the discharge has arrested with 99.")
            && e.contains("sits at φ = 0.5870, the closure's limit 0.5870")
            && !e.contains('\n'),
        "{e}"
    );
    // It stopped at the arrest (t ≈ 0.0106 s), not at the stop time 0.1 s.
    assert!(o.summary.time_s < 0.02, "{}", o.summary.time_s);
}
