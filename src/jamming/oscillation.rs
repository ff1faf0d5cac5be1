//! The oscillatory maps of seed 001: G′, G″ over (γ0, ω, φ) and the regimes' exponents,
//! each a weighted power-law fit ([`super::fit::power_law`]) beside the seed's value:
//!
//! - small amplitude (Voigt-like): at the smallest γ0 and ω, G′ ∝ Δφ^(1/2) over φ > φ_J;
//!   at the smallest γ0 and each φ, G″ ∝ ω;
//! - quasi-static limit (the smallest ω): at each φ, G′ ∝ γ0^(−1/2) for γ0 > Δφ; over
//!   all φ, the collapse G′ = Δφ^p h(γ0/Δφ^q) (seed p = 1/2, q = 1), the tail of h at
//!   x = γ0/Δφ > [`X_TAIL`] (seed x^(−1/2)) and the yield strain γ_c, where G′ has fallen
//!   to half its small-amplitude value, against Δφ (seed γ_c ∝ Δφ);
//! - large amplitude (the largest γ0): the collapse G* = Δφ^p g(ω/Δφ^q) of G′ and G″
//!   together (seed p = 1, q = 5/2).
//!
//! The collapses are [`super::collapse::fit_exponents`] with φ_J held; their errors are the
//! standard deviations over bootstrap resamples of the runs that take part.

use super::collapse::{fit_exponents, CollapseOptions, Point, Scaling, HELD_RANGE};
use super::fit::{mean_sd, power_law, PowerLaw};
use super::table::{distinct, log_panel, ModuliRow};
use crate::dem::rng::Rng;
use crate::dem::timeseries::TimeSeries;
use crate::io::plot::{Figure, Panel, Series};
use crate::sweep::RunRecord;
use serde::Serialize;
use std::path::Path;

/// A regime's fit at one φ (or over φ) beside the seed's exponent.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RegimeFit {
    pub what: String,
    /// The φ of the fit (None for a fit over φ).
    pub phi: Option<f64>,
    pub fit: PowerLaw,
    pub seed_exponent: f64,
}

/// A scaling collapse Q = Δφ^p 𝒬(x/Δφ^q) of the moduli with φ_J held, beside the seed's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModuliCollapse {
    pub what: String,
    /// p and its bootstrap error.
    pub exponent_phi: f64,
    pub exponent_phi_err: f64,
    /// q and its bootstrap error.
    pub crossover: f64,
    pub crossover_err: f64,
    pub seed_exponent_phi: f64,
    pub seed_crossover: f64,
    /// Mean r² of the collapse ([`super::collapse::quality`]).
    pub quality: f64,
    /// The points that take part (each the mean over its packings, [`packing_means`]).
    pub runs: usize,
    /// Bootstrap resamples fitted.
    pub resamples: usize,
}

impl ModuliCollapse {
    /// Whether p or q sits on a bound of [`HELD_RANGE`] (the optimum is then outside it).
    pub fn at_bound(&self) -> bool {
        [self.exponent_phi, self.crossover]
            .iter()
            .any(|&v| v <= HELD_RANGE.0 + 1e-9 || v >= HELD_RANGE.1 - 1e-9)
    }
}

/// The regimes found in a moduli table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModuliAnalysis {
    pub phi_j: f64,
    pub fits: Vec<RegimeFit>,
    /// G′ = Δφ^p h(γ0/Δφ^q) at the smallest ω.
    pub quasi_static: Option<ModuliCollapse>,
    /// G* = Δφ^p g(ω/Δφ^q) at the largest γ0.
    pub large_amplitude: Option<ModuliCollapse>,
    /// (φ, γ_c): the amplitude at which G′ (smallest ω) falls to half its value at the
    /// smallest γ0, log-interpolated between the two amplitudes around it.
    pub yield_strain: Vec<(f64, f64)>,
    /// G″/G′ at the smallest γ0 and ω of each φ.
    pub loss_tangent: Vec<(f64, f64)>,
    pub runs: usize,
    /// Distinct (φ, γ0, ω): the fits' points, each the mean over its packings
    /// ([`packing_means`]).
    pub points: usize,
}

/// Smallest x = γ0/Δφ counted in the tail of h(x) (seed: h ∝ x^(−1/2) for x ≫ 1; below
/// about 2 the crossover at the yield strain γ_c ≈ Δφ still bends the curve).
pub const X_TAIL: f64 = 2.0;

/// A modulus of a row with its error (G′ or G″).
type Measure = fn(&ModuliRow) -> (f64, f64);

/// What one moduli collapse scales: its name, the scaled variable of a row (γ0 or ω), the
/// moduli that share the exponents, and the seed's exponents (also the fit's start).
struct CollapseSpec<'a> {
    what: String,
    x: fn(&ModuliRow) -> f64,
    measures: &'a [Measure],
    seed: Scaling,
}

/// The collapse of `rows` as `spec` says, with errors from `samples` bootstrap resamples of
/// the rows.
fn moduli_collapse(
    spec: &CollapseSpec,
    rows: &[&ModuliRow],
    phi_j: f64,
    samples: usize,
    rng: &mut Rng,
) -> Option<ModuliCollapse> {
    let (x, seed) = (spec.x, spec.seed);
    let sets = |rs: &[&ModuliRow]| -> Vec<Vec<Point>> {
        spec.measures
            .iter()
            .map(|g| {
                rs.iter()
                    .map(|r| {
                        let (value, err) = g(r);
                        Point {
                            phi: r.phi,
                            rate: x(r),
                            value,
                            err,
                        }
                    })
                    .collect()
            })
            .collect()
    };
    let opts = CollapseOptions::default();
    let fit = |rs: &[&ModuliRow], start: Scaling| {
        let s = sets(rs);
        let refs: Vec<&[Point]> = s.iter().map(Vec::as_slice).collect();
        fit_exponents(&refs, phi_j, start, &opts)
    };
    let (best, quality) = fit(rows, seed)?;
    let (mut p, mut q) = (Vec::new(), Vec::new());
    for _ in 0..samples {
        let pick: Vec<&ModuliRow> = (0..rows.len())
            .map(|_| rows[rng.index(rows.len())])
            .collect();
        if let Some((b, _)) = fit(&pick, best) {
            p.push(b.exponent_phi);
            q.push(b.crossover);
        }
    }
    let err = |v: &[f64]| if v.len() >= 2 { mean_sd(v).1 } else { f64::NAN };
    Some(ModuliCollapse {
        what: spec.what.clone(),
        exponent_phi: best.exponent_phi,
        exponent_phi_err: err(&p),
        crossover: best.crossover,
        crossover_err: err(&q),
        seed_exponent_phi: seed.exponent_phi,
        seed_crossover: seed.crossover,
        quality,
        runs: rows.len(),
        resamples: p.len(),
    })
}

/// The amplitude at which G′ of `rows` (one φ, one ω) falls to half its value at the
/// smallest amplitude; `None` if it never does.
fn half_drop(rows: &[&ModuliRow]) -> Option<f64> {
    let mut r: Vec<&&ModuliRow> = rows.iter().filter(|r| r.g_storage > 0.0).collect();
    r.sort_by(|a, b| a.amplitude.total_cmp(&b.amplitude));
    let half = 0.5 * r.first()?.g_storage;
    r.windows(2).find_map(|w| {
        let (a, b) = (w[0], w[1]);
        (a.g_storage > half && b.g_storage <= half).then(|| {
            let t = (half.ln() - a.g_storage.ln()) / (b.g_storage.ln() - a.g_storage.ln());
            (a.amplitude.ln() + t * (b.amplitude.ln() - a.amplitude.ln())).exp()
        })
    })
}

/// The runs of a map reduced to one row per (φ, γ0, ω): a point run on several packings
/// (the sweep's `seeds`) becomes the mean of its G′, G″ and P, each error the larger of the
/// packings' standard error of the mean (their scatter, which the cycles of one packing do not
/// sample) and the runs' own errors combined, √(Σσ²)/n; `seed` is the first packing's, `cycles`
/// the fewest, `cpu_time_s` the sum. A point run once passes unchanged. Sorted by φ, γ0, ω.
pub fn packing_means(rows: &[ModuliRow]) -> Vec<ModuliRow> {
    let key = |r: &ModuliRow| (r.phi, r.amplitude, r.omega);
    let mut sorted: Vec<&ModuliRow> = rows.iter().collect();
    sorted.sort_by(|a, b| {
        let (a, b) = (key(a), key(b));
        a.0.total_cmp(&b.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.total_cmp(&b.2))
    });
    sorted
        .chunk_by(|a, b| key(a) == key(b))
        .map(|runs| {
            let mean = |m: Measure| {
                let (v, e): (Vec<f64>, Vec<f64>) = runs.iter().map(|r| m(r)).unzip();
                if v.len() == 1 {
                    return (v[0], e[0]);
                }
                let (mean, sd) = mean_sd(&v);
                let n = v.len() as f64;
                let own = e.iter().map(|e| e * e).sum::<f64>().sqrt() / n;
                (mean, (sd / n.sqrt()).max(own))
            };
            let (g_storage, g_storage_err) = mean(|r| (r.g_storage, r.g_storage_err));
            let (g_loss, g_loss_err) = mean(|r| (r.g_loss, r.g_loss_err));
            let (pressure, pressure_err) = mean(|r| (r.pressure, r.pressure_err));
            ModuliRow {
                g_storage,
                g_storage_err,
                g_loss,
                g_loss_err,
                pressure,
                pressure_err,
                cycles: runs.iter().map(|r| r.cycles).min().unwrap_or(0),
                cpu_time_s: runs.iter().map(|r| r.cpu_time_s).sum(),
                ..runs[0].clone()
            }
        })
        .collect()
}

/// Fit the regimes (see the module notes), collapse errors from `samples` bootstrap
/// resamples (generator `seed`).
pub fn analyse_moduli(runs: &[ModuliRow], phi_j: f64, samples: usize, seed: u64) -> ModuliAnalysis {
    let points = packing_means(runs);
    let rows = points.as_slice();
    let mut fits = Vec::new();
    let (Some(g0), Some(w0)) = (
        rows.iter().map(|r| r.amplitude).reduce(f64::min),
        rows.iter().map(|r| r.omega).reduce(f64::min),
    ) else {
        return ModuliAnalysis {
            phi_j,
            fits,
            quasi_static: None,
            large_amplitude: None,
            yield_strain: vec![],
            loss_tangent: vec![],
            runs: 0,
            points: 0,
        };
    };
    let small: Vec<&ModuliRow> = rows
        .iter()
        .filter(|r| r.amplitude == g0 && r.omega == w0 && r.phi > phi_j)
        .collect();
    let x: Vec<f64> = small.iter().map(|r| r.phi - phi_j).collect();
    let y: Vec<f64> = small.iter().map(|r| r.g_storage).collect();
    let e: Vec<f64> = small.iter().map(|r| r.g_storage_err).collect();
    if let Some(f) = power_law(&x, &y, &e) {
        fits.push(RegimeFit {
            what: format!("G′ against Δφ at γ0 = {g0:e}, ω = {w0:e}"),
            phi: None,
            fit: f,
            seed_exponent: 0.5,
        });
    }
    for phi in distinct(rows.iter().map(|r| r.phi)) {
        let at: Vec<&ModuliRow> = rows
            .iter()
            .filter(|r| r.phi == phi && r.amplitude == g0)
            .collect();
        let (x, y, e): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            at.iter().map(|r| r.omega).collect(),
            at.iter().map(|r| r.g_loss).collect(),
            at.iter().map(|r| r.g_loss_err).collect(),
        );
        if let Some(f) = power_law(&x, &y, &e) {
            fits.push(RegimeFit {
                what: format!("G″ against ω at γ0 = {g0:e}"),
                phi: Some(phi),
                fit: f,
                seed_exponent: 1.0,
            });
        }
        let d = phi - phi_j;
        let qs: Vec<&ModuliRow> = rows
            .iter()
            .filter(|r| r.phi == phi && r.omega == w0 && d > 0.0 && r.amplitude > d)
            .collect();
        let (x, y, e): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            qs.iter().map(|r| r.amplitude).collect(),
            qs.iter().map(|r| r.g_storage).collect(),
            qs.iter().map(|r| r.g_storage_err).collect(),
        );
        if let Some(f) = power_law(&x, &y, &e) {
            fits.push(RegimeFit {
                what: format!("G′ against γ0 (γ0 > Δφ) at ω = {w0:e}"),
                phi: Some(phi),
                fit: f,
                seed_exponent: -0.5,
            });
        }
    }
    let loss_tangent = rows
        .iter()
        .filter(|r| r.amplitude == g0 && r.omega == w0)
        .map(|r| (r.phi, r.g_loss / r.g_storage))
        .collect();
    let mut rng = Rng::new(seed);
    let storage: Measure = |r| (r.g_storage, r.g_storage_err);
    let loss: Measure = |r| (r.g_loss, r.g_loss_err);
    let slow: Vec<&ModuliRow> = rows
        .iter()
        .filter(|r| r.omega == w0 && r.phi > phi_j)
        .collect();
    let quasi_static = moduli_collapse(
        &CollapseSpec {
            what: format!("G′ = Δφ^p h(γ0/Δφ^q) at ω = {w0:e}"),
            x: |r| r.amplitude,
            measures: &[storage],
            seed: Scaling {
                exponent_phi: 0.5,
                crossover: 1.0,
            },
        },
        &slow,
        phi_j,
        samples,
        &mut rng,
    );
    let tail: Vec<&&ModuliRow> = slow
        .iter()
        .filter(|r| r.amplitude / (r.phi - phi_j) > X_TAIL)
        .collect();
    let (x, y, e): (Vec<f64>, Vec<f64>, Vec<f64>) = (
        tail.iter().map(|r| r.amplitude / (r.phi - phi_j)).collect(),
        tail.iter()
            .map(|r| r.g_storage / (r.phi - phi_j).sqrt())
            .collect(),
        tail.iter()
            .map(|r| r.g_storage_err / (r.phi - phi_j).sqrt())
            .collect(),
    );
    if let Some(f) = power_law(&x, &y, &e) {
        fits.push(RegimeFit {
            what: format!("h = G′/Δφ^1/2 against x = γ0/Δφ, x > {X_TAIL}, all φ, ω = {w0:e}"),
            phi: None,
            fit: f,
            seed_exponent: -0.5,
        });
    }
    let yield_strain: Vec<(f64, f64)> = distinct(slow.iter().map(|r| r.phi))
        .into_iter()
        .filter_map(|phi| {
            let at: Vec<&ModuliRow> = slow.iter().copied().filter(|r| r.phi == phi).collect();
            half_drop(&at).map(|g| (phi, g))
        })
        .collect();
    let (x, y): (Vec<f64>, Vec<f64>) = yield_strain.iter().map(|&(p, g)| (p - phi_j, g)).unzip();
    if let Some(f) = power_law(&x, &y, &vec![0.0; x.len()]) {
        fits.push(RegimeFit {
            what: format!(
                "yield strain γ_c (G′ at half its small-γ0 value) against Δφ, ω = {w0:e}"
            ),
            phi: None,
            fit: f,
            seed_exponent: 1.0,
        });
    }
    let top = rows.iter().map(|r| r.amplitude).fold(0.0, f64::max);
    let large: Vec<&ModuliRow> = rows
        .iter()
        .filter(|r| r.amplitude == top && r.phi > phi_j)
        .collect();
    let large_amplitude = moduli_collapse(
        &CollapseSpec {
            what: format!("G′, G″ = Δφ^p g(ω/Δφ^q) at γ0 = {top:e}"),
            x: |r| r.omega,
            measures: &[storage, loss],
            seed: Scaling {
                exponent_phi: 1.0,
                crossover: 2.5,
            },
        },
        &large,
        phi_j,
        samples,
        &mut rng,
    );
    ModuliAnalysis {
        phi_j,
        fits,
        quasi_static,
        large_amplitude,
        yield_strain,
        loss_tangent,
        runs: runs.len(),
        points: rows.len(),
    }
}

impl ModuliAnalysis {
    pub fn table(&self) -> String {
        let mut s = format!(
            "oscillatory regimes: {} runs at {} (φ, γ0, ω) points (a point's runs on several packings averaged), Δφ = φ − φ_J with φ_J = {}\n",
            self.runs, self.points, self.phi_j
        );
        for f in &self.fits {
            let at = f.phi.map_or(String::new(), |p| format!(" (φ = {p})"));
            s += &format!(
                "  {}{at}: exponent {:.3} ± {:.3} over {} points (seed {})\n",
                f.what, f.fit.exponent, f.fit.exponent_err, f.fit.points, f.seed_exponent
            );
        }
        if self.fits.is_empty() {
            s += "  no regime has two runs to fit yet\n";
        }
        for c in [&self.quasi_static, &self.large_amplitude]
            .into_iter()
            .flatten()
        {
            s += &format!(
                "  collapse {}: p = {:.3} ± {:.3}, q = {:.3} ± {:.3} (seed {}, {}), quality {:.2}, {} points, errors from {} bootstrap resamples{}\n",
                c.what,
                c.exponent_phi,
                c.exponent_phi_err,
                c.crossover,
                c.crossover_err,
                c.seed_exponent_phi,
                c.seed_crossover,
                c.quality,
                c.runs,
                c.resamples,
                if c.at_bound() {
                    "; at the bound of the search [0, 8]: not a fitted value"
                } else {
                    ""
                }
            );
        }
        for (phi, g) in &self.yield_strain {
            s += &format!(
                "  yield strain γ_c at φ = {phi}: {g:.3e} (γ_c/Δφ = {:.2})\n",
                g / (phi - self.phi_j)
            );
        }
        for (phi, t) in &self.loss_tangent {
            s += &format!("  G″/G′ at the smallest γ0 and ω, φ = {phi}: {t:.4}\n");
        }
        s
    }

    /// G′, G″ against γ0 (smallest ω) and against ω (smallest γ0), one curve per φ, and the
    /// scaled large-amplitude panel G*/Δφ against ω/Δφ^(5/2); the means over packings.
    pub fn figure(&self, runs: &[ModuliRow]) -> Figure {
        let points = packing_means(runs);
        let rows = points.as_slice();
        let g0 = rows
            .iter()
            .map(|r| r.amplitude)
            .reduce(f64::min)
            .unwrap_or(0.0);
        let w0 = rows.iter().map(|r| r.omega).reduce(f64::min).unwrap_or(0.0);
        let mut by_amp = Vec::new();
        let mut by_omega = Vec::new();
        let mut scaled = Vec::new();
        let mut quasi = Vec::new();
        let top = rows.iter().map(|r| r.amplitude).fold(0.0, f64::max);
        // The collapses at their fitted exponents (the seed's where none was fitted).
        let exps = |c: &Option<ModuliCollapse>, seed: (f64, f64)| {
            c.as_ref().map_or(seed, |c| (c.exponent_phi, c.crossover))
        };
        let (qp, qq) = exps(&self.quasi_static, (0.5, 1.0));
        let (lp, lq) = exps(&self.large_amplitude, (1.0, 2.5));
        for phi in distinct(rows.iter().map(|r| r.phi)) {
            let mut a: Vec<&ModuliRow> = rows
                .iter()
                .filter(|r| r.phi == phi && r.omega == w0)
                .collect();
            a.sort_by(|x, y| x.amplitude.total_cmp(&y.amplitude));
            for (name, get) in [
                ("G′", (|r: &ModuliRow| r.g_storage) as fn(&ModuliRow) -> f64),
                ("G″", |r: &ModuliRow| r.g_loss),
            ] {
                by_amp.push(Series {
                    label: format!("{name} φ = {phi}"),
                    x: a.iter().map(|r| r.amplitude).collect(),
                    y: a.iter().map(|r| get(r)).collect(),
                });
            }
            let mut w: Vec<&ModuliRow> = rows
                .iter()
                .filter(|r| r.phi == phi && r.amplitude == g0)
                .collect();
            w.sort_by(|x, y| x.omega.total_cmp(&y.omega));
            for (name, get) in [
                ("G′", (|r: &ModuliRow| r.g_storage) as fn(&ModuliRow) -> f64),
                ("G″", |r: &ModuliRow| r.g_loss),
            ] {
                by_omega.push(Series {
                    label: format!("{name} φ = {phi} (vs ω)"),
                    x: w.iter().map(|r| r.omega).collect(),
                    y: w.iter().map(|r| get(r)).collect(),
                });
            }
            let d = phi - self.phi_j;
            if d > 0.0 {
                let mut big: Vec<&ModuliRow> = rows
                    .iter()
                    .filter(|r| r.phi == phi && r.amplitude == top)
                    .collect();
                big.sort_by(|x, y| x.omega.total_cmp(&y.omega));
                for (name, get) in [
                    ("G′", (|r: &ModuliRow| r.g_storage) as fn(&ModuliRow) -> f64),
                    ("G″", |r: &ModuliRow| r.g_loss),
                ] {
                    scaled.push(Series {
                        label: format!("{name} φ = {phi} (γ0 = {top:e})"),
                        x: big.iter().map(|r| r.omega / d.powf(lq)).collect(),
                        y: big.iter().map(|r| get(r) / d.powf(lp)).collect(),
                    });
                }
                quasi.push(Series {
                    label: format!("G′ φ = {phi} (ω = {w0:e})"),
                    x: a.iter().map(|r| r.amplitude / d.powf(qq)).collect(),
                    y: a.iter().map(|r| r.g_storage / d.powf(qp)).collect(),
                });
            }
        }
        // The seed's tail h ∝ x^(−1/2), through the largest-x point of the collapse.
        if let Some((x1, y1)) = quasi
            .iter()
            .flat_map(|s| s.x.iter().copied().zip(s.y.iter().copied()))
            .max_by(|a, b| a.0.total_cmp(&b.0))
        {
            let x0 = x1 / 100.0;
            quasi.push(Series {
                label: "seed: h ∝ x^−1/2".into(),
                x: vec![x0, x1],
                y: vec![y1 * 10.0, y1],
            });
        }
        let panel = log_panel;
        Figure {
            title: format!("Oscillatory moduli (Δφ from φ_J = {})", self.phi_j),
            panels: vec![
                panel(
                    &format!("against γ0 at ω = {w0:e}"),
                    "strain amplitude γ0",
                    "G′, G″",
                    by_amp,
                ),
                panel(
                    &format!("against ω at γ0 = {g0:e}"),
                    "frequency ω",
                    "G′, G″",
                    by_omega,
                ),
                panel(
                    &format!("quasi-static: G′ = Δφ^p h(γ0/Δφ^q), p = {qp:.2}, q = {qq:.2}"),
                    "γ0 / Δφ^q",
                    "G′ / Δφ^p",
                    quasi,
                ),
                panel(
                    &format!("large γ0: G* = Δφ^p g(ω/Δφ^q), p = {lp:.2}, q = {lq:.2}"),
                    "ω / Δφ^q",
                    "G′, G″ / Δφ^p",
                    scaled,
                ),
            ],
            notes: vec![],
        }
    }
}

/// Most loops drawn (the figure stays readable).
const MAX_LOOPS: usize = 8;

/// (σ − ⟨σ⟩)/γ0 against γ/γ0 over the last whole cycle of each oscillatory run under `runs`
/// (at most [`MAX_LOOPS`], spread over the runs in hash order): an ellipse of slope G′ and
/// width ∝ G″ in the linear regime. Only runs that still hold their `timeseries.csv` are
/// drawn (a committed folder keeps the run records, not the time series); `None` when none
/// does.
pub fn lissajous_figure(runs: &Path) -> anyhow::Result<Option<Figure>> {
    if !runs.is_dir() {
        return Ok(None);
    }
    let mut dirs: Vec<_> = std::fs::read_dir(runs)
        .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", runs.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("timeseries.csv").is_file() && RunRecord::read(p).is_some())
        .collect();
    if dirs.is_empty() {
        return Ok(None);
    }
    dirs.sort();
    let stride = dirs.len().div_ceil(MAX_LOOPS).max(1);
    let mut series = Vec::new();
    for dir in dirs.iter().step_by(stride) {
        let Some(rec) = RunRecord::read(dir) else {
            continue;
        };
        let shear = &rec.summary["inputs"]["shear"];
        let (Some(g0), Some(w), Some(phi)) = (
            shear["amplitude"].as_f64(),
            shear["omega"].as_f64(),
            rec.summary["inputs"]["particles"]["phi"].as_f64(),
        ) else {
            continue;
        };
        let ts = TimeSeries::read(dir)?;
        let (t, g, s) = (
            ts.column("t")?,
            ts.column("strain")?,
            ts.column("shear_stress")?,
        );
        let end = t.last().copied().unwrap_or(0.0);
        let period = 2.0 * std::f64::consts::PI / w;
        let keep: Vec<usize> = (0..t.len()).filter(|&k| t[k] > end - period).collect();
        // The residual stress of the jammed packing (constant over the cycle, no part of G*)
        // would shift each loop by ⟨σ⟩/γ0: loops are drawn about their cycle mean.
        let mean = keep.iter().map(|&k| s[k]).sum::<f64>() / keep.len().max(1) as f64;
        series.push(Series {
            label: format!("φ = {phi}, γ0 = {g0:e}, ω = {w:e}"),
            x: keep.iter().map(|&k| g[k] / g0).collect(),
            y: keep.iter().map(|&k| (s[k] - mean) / g0).collect(),
        });
    }
    Ok(Some(Figure {
        title: "Lissajous loops, last cycle".into(),
        panels: vec![Panel {
            title: "(σ − ⟨σ⟩)/γ0 against γ/γ0".into(),
            x_label: "γ / γ0".into(),
            y_label: "(σ − ⟨σ⟩) / γ0".into(),
            series,
            log_x: false,
            log_y: false,
            window: None,
        }],
        notes: vec![],
    }))
}
