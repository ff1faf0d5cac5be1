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
    // Full GD99 with the HCS c*: the values from the coefficients of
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
            && err.contains("[0, 0.587)"),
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
    // Three panels, one curve per closure each.
    assert!(svg.matches("<polyline").count() >= 6);
}
