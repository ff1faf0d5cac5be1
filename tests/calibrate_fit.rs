//! The fit recovers the parameters of a known calibrated closure from synthetic DEM data
//! made by that closure (homogeneous steady shear) with 1 % Gaussian noise and 1 % error
//! bars: every parameter within 3.5 standard errors of the truth, χ²/dof near 1, and the
//! written closure file loads back equal.

use granflow::calibrate::data::DemMeasurement;
use granflow::calibrate::fit::{calibrate, FitForm};
use granflow::closures::calibrated::{
    CalibratedCorrection, CalibratedDissipationLength, CalibratedRadial, CalibratedRestitution,
    CalibratedSpec, CalibratedStressRatio, Grid, LineValue,
};
use granflow::closures::garzo_dufty::ViscosityForm;
use granflow::closures::simple_shear::at_phi;
use granflow::closures::spec::{ClosureFile, ClosureSpec};
use granflow::closures::Material;
use granflow::dem::average::Estimate;
use granflow::dem::rng::Rng;

fn truth() -> CalibratedSpec {
    CalibratedSpec {
        name: "truth".into(),
        reference: String::new(),
        material: Material {
            e: 0.7,
            mu: 0.0,
            d: 1.0,
            rho_s: 1.0,
            phi_max: None,
        },
        grid: Grid {
            e: vec![0.7, 0.9],
            mu: vec![0.0, 0.2, 0.5],
        },
        radial: CalibratedRadial {
            phi_c: vec![0.636, 0.605, 0.587],
            alpha: vec![vec![0.6, 0.8, 1.0], vec![0.5, 0.7, 0.9]],
            n: LineValue::Shared(1.5),
            linearise_width: 0.01,
        },
        restitution: CalibratedRestitution::Seed { a: 1.5, b: 3.0 },
        stress_ratio: CalibratedStressRatio::Seed {
            eta_s: vec![0.12, 0.3, 0.38],
            alpha2: 0.4,
            i0: 0.25,
        },
        viscosity: ViscosityForm::NavierStokes,
        dissipation_length: None,
        correction: None,
        frictional: granflow::closures::frictional::FrictionalModel::None {},
        calibration: None,
    }
}

const NOISE: f64 = 0.01;

fn synthetic(spec: &CalibratedSpec, rng: &mut Rng) -> Vec<DemMeasurement> {
    let mut out = Vec::new();
    for &e in &spec.grid.e {
        for (j, &mu) in spec.grid.mu.iter().enumerate() {
            let mut s = spec.clone();
            s.material.e = e;
            s.material.mu = mu;
            let closure = s.resolve().stack();
            let top = spec.radial.phi_c[j] - 0.02;
            let phis = [
                0.03,
                0.05,
                0.08,
                0.2,
                0.3,
                0.4,
                0.45,
                0.5,
                0.53,
                0.55,
                top - 0.02,
                top,
            ];
            for &phi in &phis {
                let st = at_phi(&closure, phi, 1.0).unwrap();
                let mut noisy = |v: f64| Estimate {
                    mean: v * (1.0 + NOISE * rng.normal()),
                    err: NOISE * v,
                };
                out.push(DemMeasurement {
                    phi: Estimate {
                        mean: phi,
                        err: 0.0,
                    },
                    e,
                    mu,
                    n: 2000,
                    k_star: 1e5,
                    theta_star: noisy(st.theta_star.unwrap()),
                    p_star: noisy(st.p_star),
                    stress_ratio: noisy(st.stress_ratio),
                    inertial_number: Estimate {
                        mean: st.inertial_number,
                        err: 0.0,
                    },
                    z: Estimate::default(),
                    // What p = ρ_s φ Θ (1 + 2(1 + e) φ g0) gives back: the closure's g0.
                    g0_pressure: noisy(st.g0.unwrap()),
                    g0_contact: st.g0.unwrap(),
                    dissipation_over_input: Estimate {
                        mean: 1.0,
                        err: 0.0,
                    },
                    theta_drift: Estimate::default(),
                    steady: true,
                    hard_particle: true,
                    hash: format!("{e}-{mu}-{phi}"),
                });
            }
        }
    }
    out
}

#[test]
fn the_fit_recovers_known_parameters_from_noisy_synthetic_data() {
    recovers("theory");
}

#[test]
fn the_fit_recovers_them_with_j_from_the_frictionless_runs() {
    // The synthetic μ = 0 points are the closure's own, so the frictionless-DEM reference
    // is the theory up to their noise: the same parameters come back.
    recovers("frictionless-dem");
}

/// The forms of the shipped calibration: the Grad-USF viscosity, a correlation length in
/// the dissipation and the kinetic blend of τ/p, with n and k per (e, μ) line.
fn truth_new_forms() -> CalibratedSpec {
    CalibratedSpec {
        radial: CalibratedRadial {
            n: LineValue::PerLine(vec![vec![1.5, 1.6, 1.7], vec![1.8, 1.6, 1.4]]),
            ..truth().radial
        },
        stress_ratio: CalibratedStressRatio::KineticBlend {
            eta_s: vec![0.12, 0.3, 0.38],
            i0: vec![vec![0.3, 0.25, 0.2], vec![0.15, 0.2, 0.25]],
            exponent: vec![vec![1.0, 1.5, 1.5], vec![1.8, 1.5, 2.0]],
            kinetic: vec![vec![1.2, 1.1, 1.0], vec![1.05, 1.0, 1.1]],
        },
        viscosity: ViscosityForm::GradUsf,
        dissipation_length: Some(CalibratedDissipationLength {
            g_l: vec![vec![15.0, 20.0, 25.0], vec![20.0, 30.0, 40.0]],
            k: LineValue::Shared(1.5),
        }),
        ..truth()
    }
}

#[test]
fn the_fit_recovers_the_grad_correlation_length_and_kinetic_blend_forms() {
    let form = "[radial]\nn = 2.0\nn_per_line = true\n[kinetic]\nviscosity = \"grad-usf\"\n\
        [dissipation_length]\nform = \"correlation\"\nrefit_restitution = true\n\
        [stress_ratio]\nform = \"kinetic-blend\"\n\
        [restitution]\nj_from = \"frictionless-dem\"\n";
    // 3 φ_c + 6 α + 6 n, 6 G_L + k with a and b refitted, 3 η_s + 3 × 6 blend entries.
    recovers_from(truth_new_forms(), form, 3 + 6 + 6 + 9 + 3 + 18);
}

#[test]
fn with_correction_tables_the_fit_predicts_a_corrected_closure_between_its_points() {
    // The truth: the shipped forms times a correction in φ of the size the DEM asks for (a
    // 10 % bump in f_Γ at φ = 0.3, 3 % in f_p, 2 % in f_τ). The tables and the forms of
    // stages 1–4 trade off (a longer correlation length and a larger f_Γ give the same Θ), so
    // what is identifiable is the closure's prediction: at φ between the data (0.25, 0.35,
    // 0.475), on every line, the fitted closure must give the truth's Θ*, p* and τ/p within
    // 3 % (the data carry 1 % noise; without the tables the bump alone is 10 % of Θ*).
    let knots = vec![0.03, 0.1, 0.2, 0.3, 0.4, 0.5, 0.55, 0.6];
    let line = |v: [f64; 8]| vec![vec![v.to_vec(); 3]; 2];
    let t = CalibratedSpec {
        correction: Some(CalibratedCorrection {
            phi: knots.clone(),
            dissipation: line([1.0, 1.0, 1.05, 1.1, 1.05, 1.0, 0.97, 0.97]),
            pressure: line([1.0, 1.0, 1.0, 1.02, 1.03, 1.03, 1.0, 1.0]),
            stress_ratio: line([1.0, 1.0, 1.0, 1.0, 0.98, 0.98, 1.0, 1.0]),
        }),
        ..truth_new_forms()
    };
    let data = synthetic(&t, &mut Rng::new(7));
    let form = format!(
        "name = \"fit\"\n[radial]\nn = 2.0\nn_per_line = true\n[kinetic]\nviscosity = \"grad-usf\"\n\
         [dissipation_length]\nform = \"correlation\"\nrefit_restitution = true\n\
         [stress_ratio]\nform = \"kinetic-blend\"\n[restitution]\nj_from = \"frictionless-dem\"\n\
         [correction]\nform = \"density-table\"\nphi = {knots:?}\nsmoothness = 0.01\n"
    );
    let form: FitForm = toml::from_str(&form).unwrap();
    let cal = calibrate(&data, &form, "synthetic", "none").unwrap();
    for &e in &t.grid.e {
        for &mu in &t.grid.mu {
            let at = |s: &CalibratedSpec| {
                let mut s = s.clone();
                s.material.e = e;
                s.material.mu = mu;
                s.resolve().stack()
            };
            let (want, got) = (at(&t), at(&cal.spec));
            for phi in [0.25, 0.35, 0.475] {
                let (w, g) = (
                    at_phi(&want, phi, 1.0).unwrap(),
                    at_phi(&got, phi, 1.0).unwrap(),
                );
                for (what, a, b) in [
                    ("Θ*", w.theta_star.unwrap(), g.theta_star.unwrap()),
                    ("p*", w.p_star, g.p_star),
                    ("τ/p", w.stress_ratio, g.stress_ratio),
                ] {
                    assert!(
                        (b / a - 1.0).abs() < 0.03,
                        "e = {e}, μ = {mu}, φ = {phi}: {what} {b} against the truth's {a}"
                    );
                }
            }
        }
    }
}

fn recovers(j_from: &str) {
    let form = format!("[radial]\nn = 2.0\n[restitution]\nj_from = \"{j_from}\"\n");
    // 3 φ_c + 6 α + n, a and b, 3 η_s + α2 + I0.
    recovers_from(truth(), &form, 3 + 6 + 1 + 2 + 5);
}

fn recovers_from(t: CalibratedSpec, form: &str, parameters: usize) {
    let data = synthetic(&t, &mut Rng::new(12));
    let form: FitForm = toml::from_str(&format!("name = \"fit\"\n{form}")).unwrap();
    let cal = calibrate(&data, &form, "synthetic", "none").unwrap();
    let rec = cal.spec.calibration.clone().unwrap();
    let mut checked = 0;
    // The fit names its parameters as the closure API does: the truth by the same name.
    let truth = t.parameters();
    let expect = |name: &str| -> f64 {
        truth
            .iter()
            .find(|p| p.name == name)
            .unwrap_or_else(|| panic!("unexpected parameter {name}"))
            .value
    };
    // With the Grad viscosity cooled at e_eff the dilute inversion of stage 2 (J unchanged
    // by friction) is only a start: `refit_restitution` fits a and b again with L on every
    // φ, and that stage is the one checked.
    let refit = form.dissipation_length.refit_restitution;
    for stage in rec.stage.iter().filter(|s| !(refit && s.name == "e_eff")) {
        assert!(
            stage.chi2_per_dof > 0.3 && stage.chi2_per_dof < 2.5,
            "{}: χ²/dof = {}",
            stage.name,
            stage.chi2_per_dof
        );
        for p in &stage.parameter {
            let want = expect(&p.name);
            assert!(
                (p.value - want).abs() < 3.5 * p.stderr && p.stderr < 0.2 * want,
                "{}: {} ± {} against {want}",
                p.name,
                p.value,
                p.stderr
            );
            checked += 1;
        }
    }
    assert_eq!(checked, parameters);
    // The written file is a normal closure file and reads back equal, record included.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fit.toml");
    std::fs::write(&path, cal.spec.to_toml().unwrap()).unwrap();
    let ClosureSpec::Calibrated(back) = ClosureFile::load(&path).unwrap().spec else {
        panic!("kind")
    };
    assert_eq!(*back, cal.spec);
}

#[test]
fn a_form_that_extends_another_takes_its_keys_and_overrides_them_by_table() {
    // The cross-validation forms are `extends = "form.toml"` plus a `[data]` table: the base's
    // forms are kept, its `[data]` keys merged with the new ones; a bad `extends` is a
    // one-line error naming the file and the key.
    use granflow::calibrate::fit::load_form;
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    write(
        "base.toml",
        "name = \"base\"\n[radial]\nn = 2.5\nfit_n = false\n[data]\ninflate_unsteady = true\n",
    );
    let f = load_form(&write(
        "cv.toml",
        "extends = \"base.toml\"\nname = \"cv\"\n[data]\nleave_out_mu = [0.3]\n",
    ))
    .unwrap();
    assert_eq!(f.name, "cv");
    assert_eq!((f.radial.n, f.radial.fit_n), (2.5, false));
    assert!(f.data.inflate_unsteady);
    assert_eq!(f.data.leave_out_mu, vec![0.3]);
    let bad = write("bad.toml", "extends = 3\nname = \"x\"\n");
    let msg = load_form(&bad).unwrap_err().to_string();
    assert!(msg.contains("bad.toml") && msg.contains("extends"), "{msg}");
    assert_eq!(msg.lines().count(), 1, "{msg}");
    let missing = write("missing.toml", "extends = \"nowhere.toml\"\nname = \"x\"\n");
    let msg = load_form(&missing).unwrap_err().to_string();
    assert!(msg.contains("nowhere.toml"), "{msg}");
}

#[test]
fn a_form_holds_named_stress_ratio_parameters_and_refuses_a_name_its_form_lacks() {
    // `stress_ratio.hold` keeps parameters at the form's values (the tiny pipeline test holds
    // the seed's shared α2 and I0); a name the stage does not have is a one-line error naming
    // the entry and the allowed names.
    use granflow::calibrate::fit::load_form;
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let f = load_form(&write(
        "hold.toml",
        "name = \"h\"\n[stress_ratio]\nhold = [\"alpha2\", \"i0\"]\n",
    ))
    .unwrap();
    assert_eq!(f.stress_ratio.hold, vec!["alpha2", "i0"]);
    let bad = write(
        "bad-hold.toml",
        "name = \"h\"\n[stress_ratio]\nform = \"kinetic-blend\"\nhold = [\"i0\", \"alpha2\"]\n",
    );
    let msg = load_form(&bad).unwrap_err().to_string();
    assert!(
        msg.contains("bad-hold.toml")
            && msg.contains("stress_ratio.hold[1]")
            && msg.contains("eta_s, i0, exponent, kinetic"),
        "{msg}"
    );
    assert_eq!(msg.lines().count(), 1, "{msg}");
}
