//! The closure commands as a user (and the validation scripts) call them.

use std::process::Command;

fn granflow(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_granflow"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("run granflow")
}

fn shear_json(closure: &str) -> serde_json::Value {
    let out = granflow(&[
        "closure",
        "shear",
        "--closure",
        closure,
        "--phi",
        "0.3",
        "--e",
        "0.9",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v[0].clone()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn shear_reference_points() {
    // c* = 0: closures.md §3 (the seed's F, J closed form): Θ* = 1.23271, τ/p = 0.277586.
    let s = shear_json("closures/garzo-dufty-c0.toml");
    assert!(rel(s["theta_star"].as_f64().unwrap(), 1.23271) < 1e-4);
    assert!(rel(s["stress_ratio"].as_f64().unwrap(), 0.277586) < 1e-4);
    // Full GD99 with the HCS c*: the issue's values from the coefficients of
    // closures.md §2 (Θ* = (25π/13824) η*/(φ² ζ*)): 1.23636 and 0.277238.
    let s = shear_json("closures/garzo-dufty.toml");
    assert!(rel(s["theta_star"].as_f64().unwrap(), 1.23636) < 1e-4);
    assert!(rel(s["stress_ratio"].as_f64().unwrap(), 0.277238) < 1e-4);
    for key in [
        "phi",
        "e",
        "mu",
        "g0",
        "theta_star",
        "p_star",
        "tau_star",
        "stress_ratio",
        "inertial_number",
    ] {
        assert!(s.get(key).is_some(), "missing key {key}");
    }
}

#[test]
fn shear_range_and_formats() {
    let out = granflow(&[
        "closure",
        "shear",
        "--closure",
        "closures/garzo-dufty.toml",
        "--phi",
        "0.1:0.5:0.1",
        "--format",
        "csv",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text.lines().count(),
        6,
        "header + 5 rows (stop inclusive):\n{text}"
    );
    assert!(text.starts_with("phi,e,mu,g0,theta_star"));
}

#[test]
fn shear_out_file_records_provenance() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    let out = granflow(&[
        "closure",
        "shear",
        "--closure",
        "closures/jenkins-berzi.toml",
        "--phi",
        "0.5",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert!(v["provenance"]["program"]
        .as_str()
        .unwrap()
        .starts_with("granflow "));
    assert_eq!(v["closure"]["dissipation_length"]["model"], "jenkins-berzi");
    assert_eq!(v["states"].as_array().unwrap().len(), 1);
}

#[test]
fn phi_at_or_beyond_phi_c_is_a_clear_error() {
    let out = granflow(&[
        "closure",
        "shear",
        "--closure",
        "closures/chialvo-sundaresan.toml",
        "--phi",
        "0.6",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("closures/chialvo-sundaresan.toml")
            && err.contains("--phi")
            // The open interval (0, φ_max): φ = 0 is outside it too (issue 8 item 12
            // pinned the old, contradictory "[0, 0.587)").
            && err.contains("(0, φ_max = 0.587)"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let out = granflow(&[
        "closure",
        "shear",
        "--closure",
        "closures/garzo-dufty.toml",
        "--phi",
        "0.1:x:0.1",
    ]);
    assert!(!out.status.success());
}

#[test]
fn coeffs_json_keys_and_elastic_values() {
    // e = 1, φ = 0.5, Carnahan–Starling: η* = 20.2744, κ* = 20.9851 (closures.md §2).
    let out = granflow(&[
        "closure",
        "coeffs",
        "--closure",
        "closures/garzo-dufty.toml",
        "--phi",
        "0.5",
        "--e",
        "1",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "g0",
        "p_star",
        "c_star",
        "eta_star",
        "gamma_star",
        "kappa_star",
        "mu_star",
        "zeta_star",
        "zeta_u",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert!(rel(v["eta_star"].as_f64().unwrap(), 20.2744) < 1e-5);
    assert!(rel(v["kappa_star"].as_f64().unwrap(), 20.9851) < 1e-5);
}

#[test]
fn plot_writes_a_figure_with_every_closure() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("cmp.svg");
    let out = granflow(&[
        "closure",
        "plot",
        "--closure",
        "closures/garzo-dufty.toml",
        "--closure",
        "closures/chialvo-sundaresan-2013.toml",
        "--out",
        out_path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&out_path).unwrap();
    assert!(svg.contains("Garzó–Dufty 1999") && svg.contains("Chialvo–Sundaresan 2013"));
    // Four panels, one curve per closure each (dashed curves are several polylines).
    assert!(svg.matches("<polyline").count() >= 8);
}

fn stderr_line(out: &std::process::Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    let err = String::from_utf8_lossy(&out.stderr).trim().to_owned();
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    err
}

#[test]
fn issue_8_elastic_cs2013_is_an_error_naming_e_not_nan() {
    // ψ ∝ (1 − e²)^(−3/2) makes CS 2013's dilute slope β infinite at e = 1 with μ = 0.5
    // (the analytic limit of ψ √(K/K′)); the CSV used to print NaN.
    let out = granflow(&[
        "closure",
        "shear",
        "--closure",
        "closures/chialvo-sundaresan-2013.toml",
        "--phi",
        "0.3",
        "--e",
        "1",
        "--format",
        "csv",
    ]);
    let err = stderr_line(&out);
    assert!(
        err.contains("material.e") && err.contains("psi_exponent") && !err.contains("NaN"),
        "{err}"
    );
    assert!(out.stdout.is_empty(), "no partial CSV");
}

#[test]
fn issue_8_unclear_errors_are_clear() {
    // --phi 0: the open interval; a non-finite range part; shear rates outside a
    // physical range; a huge diameter named by its key, compactly.
    let cases: [(&[&str], &str); 5] = [
        (&["--phi", "0"], "outside (0, φ_max = 0.64)"),
        (&["--phi", "0.1:nan:0.1"], "`nan` is not a finite number"),
        (
            &["--phi", "0.3", "--shear-rate", "1e-200"],
            "--shear-rate 1e-200: allowed range is [1e-6, 1e6]",
        ),
        (
            &["--phi", "0.3", "--shear-rate", "inf"],
            "--shear-rate inf: allowed range",
        ),
        (&["--phi", "0.3", "--e", "1"], "heat without bound (e = 1"),
    ];
    for (args, expect) in cases {
        let mut all = vec!["closure", "shear", "--closure", "closures/garzo-dufty.toml"];
        all.extend_from_slice(args);
        let err = stderr_line(&granflow(&all));
        assert!(err.contains(expect), "{args:?}: {err}");
    }
}

#[test]
fn mu_i_shear_is_tau_over_p_against_inertial_number() {
    // Incompressible μ(I) glass beads (Jop et al. 2005): at I = I0 = 0.279,
    // μ = (μ_s + μ_2)/2 = 0.512665, and φ is the law's fixed 0.6.
    let out = granflow(&[
        "closure",
        "shear",
        "--closure",
        "closures/mu-i-glass-beads.toml",
        "--inertial-number",
        "0.279",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(rel(v[0]["stress_ratio"].as_f64().unwrap(), 0.512665) < 1e-6);
    assert_eq!(v[0]["phi"].as_f64().unwrap(), 0.6);
    assert!(v[0]["theta_star"].is_null(), "a rheology has no Θ");
}

#[test]
fn coeffs_on_a_mu_i_file_says_what_is_wrong() {
    let err = stderr_line(&granflow(&[
        "closure",
        "coeffs",
        "--closure",
        "closures/mu-i-glass-beads.toml",
        "--phi",
        "0.3",
    ]));
    assert!(
        err.contains("kinetic-theory") && !err.contains("--e"),
        "{err}"
    );
}

#[test]
fn plot_names_the_closures_it_cannot_draw_and_writes_into_a_new_folder() {
    // The incompressible μ(I) file has no Θ(φ) or p(φ) (it used to abort the figure);
    // an elastic GD99 (e = 1) has no steady state anywhere: both are named on the figure.
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("new/folder/cmp.svg");
    let out = granflow(&[
        "closure",
        "plot",
        "--closure",
        "closures/garzo-dufty-c0.toml",
        "--closure",
        "closures/mu-i-glass-beads.toml",
        "--out",
        out_path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&out_path).unwrap();
    assert!(
        svg.contains("μ(I), glass beads: not in the granular temperature and pressure panels"),
        "note missing"
    );
    let out = granflow(&[
        "closure",
        "plot",
        "--closure",
        "closures/garzo-dufty-c0.toml",
        "--closure",
        "closures/garzo-dufty.toml",
        "--e",
        "1",
        "--out",
        out_path.to_str().unwrap(),
    ]);
    let err = stderr_line(&out);
    assert!(err.contains("no closure has a steady state"), "{err}");
}

#[test]
fn shear_out_into_a_missing_folder_is_created_and_an_unwritable_one_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a/b/s.json");
    let args = |p: &str| {
        granflow(&[
            "closure",
            "shear",
            "--closure",
            "closures/garzo-dufty.toml",
            "--phi",
            "0.3",
            "--out",
            p,
        ])
    };
    assert!(args(path.to_str().unwrap()).status.success());
    assert!(path.exists());
    let err = stderr_line(&args("/proc/granflow-test/s.json"));
    assert!(
        err.contains("/proc/granflow-test") && err.contains("cannot write"),
        "{err}"
    );
}

#[test]
fn a_calibrated_closure_off_its_mu_lines_warns_that_it_is_interpolated() {
    // The shipped calibration's lines include μ = 0.4 and 0.5 and nothing between them
    // (validation/calibration/sweep.toml): μ = 0.45 is an interpolation, μ = 0.4 a fitted line.
    let at = |mu: &str| {
        let c = "closures/calibrated/granflow-dem.toml";
        granflow(&[
            "closure",
            "shear",
            "--closure",
            c,
            "--phi",
            "0.3",
            "--mu",
            mu,
        ])
    };
    let off = at("0.45");
    assert!(
        off.status.success(),
        "{}",
        String::from_utf8_lossy(&off.stderr)
    );
    let err = String::from_utf8_lossy(&off.stderr);
    assert!(
        err.contains("warning:")
            && err.contains("μ = 0.45 lies between the calibrated lines μ = 0.4 and 0.5"),
        "{err}"
    );
    let on = at("0.4");
    assert!(on.status.success());
    assert!(!String::from_utf8_lossy(&on.stderr).contains("warning"));
}

#[test]
fn a_calibrated_closure_above_its_densest_dem_state_warns_that_it_is_extrapolated() {
    // The shipped calibration's densest DEM state is φ = 0.626 (μ = 0, the last knot of its
    // correction tables, validation/calibration/sweep.toml); its frictionless g0 pole lies at
    // φ_c = 0.705, above random close packing, so φ = 0.65 still evaluates — with a warning.
    let at = |phi: &str| {
        granflow(&[
            "closure",
            "shear",
            "--closure",
            "closures/calibrated/granflow-dem.toml",
            "--phi",
            phi,
            "--mu",
            "0",
        ])
    };
    let above = at("0.65");
    assert!(above.status.success());
    let err = String::from_utf8_lossy(&above.stderr);
    assert!(
        err.contains("warning:")
            && err.contains("φ = 0.65 lies above the densest calibrated state φ = 0.626"),
        "{err}"
    );
    let inside = at("0.6");
    assert!(inside.status.success());
    assert!(!String::from_utf8_lossy(&inside.stderr).contains("warning"));
}
