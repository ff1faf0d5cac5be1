//! The oscillatory-map and hysteresis analyses of `granflow jamming analyse` recover what
//! synthetic tables were made with: the seed 001 quasi-static scaling G′ = Δφ^(1/2) h(γ0/Δφ)
//! with h(x) = (1 + x)^(−1/2) (tail x^(−1/2), yield strain γ_c = 3Δφ where h = 1/2), the
//! large-amplitude collapse G* = Δφ g(ω/Δφ^(5/2)), and frictional loops with known φ_S and φ_L.

use granflow::dem::rng::Rng;
use granflow::jamming::hysteresis::loops;
use granflow::jamming::oscillation::{analyse_moduli, packing_means};
use granflow::jamming::table::{FlowRow, ModuliRow};

const PHI_J: f64 = 0.84;

fn moduli(phi: f64, amplitude: f64, omega: f64, g: (f64, f64), rel_err: f64) -> ModuliRow {
    ModuliRow {
        phi,
        amplitude,
        omega,
        g_storage: g.0,
        g_storage_err: rel_err * g.0,
        g_loss: g.1,
        g_loss_err: rel_err * g.1,
        cycles: 2,
        pressure: 1.0,
        pressure_err: 0.0,
        seed: 0,
        mu: 0.0,
        delta: 1.0,
        dimension: 2,
        n: 256,
        cpu_time_s: 0.0,
    }
}

#[test]
fn a_point_run_on_three_packings_becomes_their_mean_with_the_larger_error() {
    // G′ = 1, 2, 3 with 0.1 each: standard error of the mean sd/√3 = 1/√3 = 0.577 beats the
    // combined own errors √3·0.1/3 = 0.058; G″ = 1.0, 1.01, 0.99 with 0.1 each: the scatter's
    // 0.0058 loses to 0.058. A point run on one packing passes unchanged.
    let mut rows: Vec<ModuliRow> = [(1.0, 1.0), (2.0, 1.01), (3.0, 0.99)]
        .into_iter()
        .enumerate()
        .map(|(k, g)| ModuliRow {
            seed: 15 + k as u64,
            cpu_time_s: 1.0,
            ..moduli(0.86, 1e-3, 0.1, g, 0.0)
        })
        .map(|r| ModuliRow {
            g_storage_err: 0.1,
            g_loss_err: 0.1,
            ..r
        })
        .collect();
    let single = moduli(0.88, 1e-3, 0.1, (5.0, 0.5), 0.02);
    rows.push(single.clone());
    let means = packing_means(&rows);
    assert_eq!(means.len(), 2);
    let m = &means[0];
    assert!(
        (m.g_storage - 2.0).abs() < 1e-12 && (m.g_storage_err - 1.0 / 3f64.sqrt()).abs() < 1e-12
    );
    assert!((m.g_loss - 1.0).abs() < 1e-12 && (m.g_loss_err - 0.1 / 3f64.sqrt()).abs() < 1e-12);
    assert_eq!((m.seed, m.cpu_time_s), (15, 3.0));
    assert_eq!(means[1], single);
}

/// 2 % multiplicative noise on every value, stated as the error bar.
const NOISE: f64 = 0.02;

#[test]
fn the_quasi_static_collapse_recovers_h_its_tail_and_the_yield_strain() {
    let mut rng = Rng::new(3);
    let mut rows = Vec::new();
    for phi in [0.85, 0.86, 0.87, 0.88, 0.89, 0.90] {
        let d: f64 = phi - PHI_J;
        for k in 0..9 {
            let g0 = 10f64.powf(-4.0 + 0.5 * k as f64);
            let h = (1.0 + g0 / d).powf(-0.5);
            let n = |r: &mut Rng| (NOISE * r.normal()).exp();
            let g = (d.sqrt() * h * n(&mut rng), 0.1 * d.sqrt() * n(&mut rng));
            rows.push(moduli(phi, g0, 0.01, g, NOISE));
        }
    }
    let a = analyse_moduli(&rows, PHI_J, 40, 5);
    let c = a.quasi_static.expect("the quasi-static collapse is fitted");
    // One ω per φ at the largest γ0: single points cannot overlap, so there is no
    // large-amplitude collapse to report (it would sit at the seed's start values).
    assert!(a.large_amplitude.is_none());
    // Tolerances: several bootstrap errors (≈ 0.01–0.03 at this noise and grid).
    assert!(
        (c.exponent_phi - 0.5).abs() < 0.06 && (c.crossover - 1.0).abs() < 0.08,
        "p = {} ± {}, q = {} ± {}",
        c.exponent_phi,
        c.exponent_phi_err,
        c.crossover,
        c.crossover_err
    );
    assert!(c.exponent_phi_err > 0.0 && c.exponent_phi_err < 0.05);
    // The tail of (1 + x)^(−1/2) over x > 2 … 300 has a local slope −(x/(1+x))/2, between
    // −1/3 and −1/2: the pooled fit sits near −0.45.
    let tail = a.fits.iter().find(|f| f.what.starts_with("h = ")).unwrap();
    assert!(
        tail.fit.exponent < -0.40 && tail.fit.exponent > -0.52,
        "{}",
        tail.fit.exponent
    );
    // γ_c = 3Δφ exactly; the half-sampled γ0 grid and log interpolation leave ≲ 20 %.
    let y = a.fits.iter().find(|f| f.what.starts_with("yield")).unwrap();
    assert!((y.fit.exponent - 1.0).abs() < 0.1, "{}", y.fit.exponent);
    for (phi, g) in &a.yield_strain {
        let r = g / (3.0 * (phi - PHI_J));
        assert!(r > 0.8 && r < 1.25, "φ = {phi}: γ_c/3Δφ = {r}");
    }
}

#[test]
fn the_large_amplitude_collapse_recovers_the_frequency_scaling() {
    let mut rng = Rng::new(4);
    let mut rows = Vec::new();
    for phi in [0.85, 0.86, 0.87, 0.88, 0.89, 0.90] {
        let d: f64 = phi - PHI_J;
        for k in 0..7 {
            let w = 10f64.powf(-2.0 + 0.5 * k as f64);
            // g′(z) = 1 + z^(0.4), g″(z) = z^(0.5)/(1 + z^(0.1)) of z = ω/(10³ Δφ^(5/2)):
            // the crossovers fall inside the grid's z = 0.01 … 10³ (a pure power law
            // would fix only p − q·slope).
            let z = w / (1e3 * d.powf(2.5));
            let n = |r: &mut Rng| (NOISE * r.normal()).exp();
            let g = (
                d * (1.0 + z.powf(0.4)) * n(&mut rng),
                d * z.sqrt() / (1.0 + z.powf(0.1)) * n(&mut rng),
            );
            rows.push(moduli(phi, 0.3, w, g, NOISE));
        }
    }
    let a = analyse_moduli(&rows, PHI_J, 40, 5);
    let c = a
        .large_amplitude
        .expect("the large-amplitude collapse is fitted");
    assert!(
        (c.exponent_phi - 1.0).abs() < 0.1 && (c.crossover - 2.5).abs() < 0.15,
        "p = {} ± {}, q = {} ± {}",
        c.exponent_phi,
        c.exponent_phi_err,
        c.crossover,
        c.crossover_err
    );
}

fn flow(phi: f64, seed: u64, branch: &str, rate: f64, p: f64) -> FlowRow {
    FlowRow {
        phi,
        rate,
        shear_stress: 0.3 * p,
        shear_stress_err: 0.01 * p,
        pressure: p,
        pressure_err: 0.01 * p,
        temperature: 1e-4,
        temperature_err: 1e-6,
        z: 3.0,
        steady: true,
        branch: branch.to_owned(),
        seed,
        mu: 2.0,
        delta: 1.0,
        dimension: 2,
        n: 256,
        cpu_time_s: 0.0,
    }
}

#[test]
fn three_packings_give_the_critical_densities_with_error_bars() {
    // Liquid: P = γ̇² (φ_L − φ)^−4 (slope 2); solid: P = 50 (φ − φ_S) (1 + γ̇) (slope ≈ 0).
    // Between φ_S and φ_L the rate-up branch stays liquid and the rate-down branch solid
    // (the seed's two-phase region). The packings shift both by −0.002, 0, +0.002.
    let (phi_s, phi_l) = (0.79, 0.81);
    let mut rows = Vec::new();
    for (seed, shift) in [(15, -0.002), (16, 0.0), (17, 0.002)] {
        let (s, l) = (phi_s + shift, phi_l + shift);
        for k in 0..11 {
            // Off the critical densities' grid (0.788 … 0.812 in steps of 0.002).
            let phi = 0.776 + 0.005 * k as f64;
            for branch in ["up", "down"] {
                let solid = phi > l || (phi > s && branch == "down");
                for rate in [0.01, 0.0316, 0.1] {
                    let p = if solid {
                        50.0 * (phi - s) * (1.0 + rate)
                    } else {
                        rate * rate * (l - phi).powi(-4)
                    };
                    rows.push(flow(phi, seed, branch, rate, p));
                }
            }
        }
    }
    let r = loops(&rows, 1.0, 100, 2);
    assert_eq!(r.loops, 33);
    let s = r.phi_s.expect("φ_S fitted");
    let l = r.phi_l.expect("φ_L fitted");
    // Each packing's own φ_S, φ_L is exact (noiseless power laws); their mean is the truth
    // and its standard error that of −0.002, 0, +0.002: 0.002/√3.
    for (c, truth) in [(&s, phi_s), (&l, phi_l)] {
        assert_eq!(c.packings.len(), 3);
        for (k, (_, f)) in c.packings.iter().enumerate() {
            let own = truth + 0.002 * (k as f64 - 1.0);
            assert!((f.phi_c - own).abs() < 1e-5, "{} vs {own}", f.phi_c);
        }
        assert!((c.phi_c - truth).abs() < 1e-5, "{} vs {truth}", c.phi_c);
        let se = 0.002 / 3f64.sqrt();
        assert!((c.phi_c_err - se).abs() < 1e-5, "{} vs {se}", c.phi_c_err);
    }
    // φ strictly inside (φ_S, φ_L) for some packing are hysteretic; far outside never.
    assert!(r.hysteretic_phi.iter().any(|p| (p - 0.801).abs() < 1e-9));
    assert!(r.hysteretic_phi.iter().all(|p| (0.78..=0.82).contains(p)));
}

#[test]
fn one_packings_bootstrap_error_matches_the_scatter_of_repeated_experiments() {
    // One packing, solid at every φ: P = 50 (φ − φ_S)(1 + γ̇) with 5 % noise on each run.
    // The bootstrap error of one data set must be the spread of φ_S over independent data
    // sets (Efron & Tibshirani 1993, ch. 6): within a factor 2 of the standard deviation
    // over 30 repetitions (the bootstrap's own scatter at 11 points is ≈ 20–30 %).
    let phi_s = 0.79;
    let mut rng = Rng::new(11);
    let data = |rng: &mut Rng| {
        let mut rows = Vec::new();
        for k in 0..11 {
            let phi = 0.80 + 0.005 * k as f64;
            for branch in ["up", "down"] {
                for rate in [0.01, 0.0316, 0.1] {
                    let p = 50.0 * (phi - phi_s) * (1.0 + rate) * (0.05 * rng.normal()).exp();
                    rows.push(flow(phi, 15, branch, rate, p));
                }
            }
        }
        rows
    };
    let one = loops(&data(&mut rng), 1.0, 200, 2);
    let s = one.phi_s.expect("φ_S fitted");
    assert!(one.phi_l.is_none());
    let repeats: Vec<f64> = (0..30)
        .map(|_| {
            loops(&data(&mut rng), 1.0, 0, 2)
                .phi_s
                .expect("φ_S fitted")
                .phi_c
        })
        .collect();
    let m = repeats.iter().sum::<f64>() / 30.0;
    let sd = (repeats.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 29.0).sqrt();
    assert!(
        s.phi_c_err > 0.5 * sd && s.phi_c_err < 2.0 * sd,
        "bootstrap {} against the repetitions' {sd}",
        s.phi_c_err
    );
    assert!((m - phi_s).abs() < 3.0 * sd / 30f64.sqrt() + 1e-4, "{m}");
}
