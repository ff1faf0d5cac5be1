//! The frictional hysteresis loop (seed 001, μ = 2: a discontinuous transition). Each φ is
//! swept up in γ̇ from a fresh packing and back down, every run starting from the final
//! state of the one before (`sweep::chain`), once per packing (the sweep file's `seeds`). At
//! the lowest rate of each branch the state is classified by the local flow-curve slope
//! s = d ln P / d ln γ̇ between the two lowest rates of that branch: liquid (Bagnold, s → 2)
//! when s > 1, solid (yield stress, s → 0) when s ≤ 1. A φ where some packing's up and down
//! branches end in different states is hysteretic.
//!
//! Critical densities: φ_S from the solid states' pressures, P = A (φ − φ_S)^Δ, and φ_L
//! from the liquid states' Bagnold coefficients, P/γ̇² = A (φ_L − φ)^−4 (seed 001,
//! "Scaling laws, frictional"), each over both branches of one packing, where three φ or
//! more are in that state; always the bracket of φ over which the two states meet is
//! reported. Each packing is fitted alone — its critical densities are its own (a small
//! system jams at a density that varies from packing to packing), and a pooled fit of the
//! diverging Bagnold coefficient over packings with different φ_L has no sharp minimum.
//! The reported value is the mean over the packings fitted and its error the standard
//! error of that mean; with one packing, the standard deviation over bootstrap resamples
//! of its points, one per φ (Efron & Tibshirani 1993, ch. 6).

use super::analysis::{fixed_exponent_fit, BranchFit};
use super::fit::mean_sd;
use super::table::{distinct, log_panel, FlowRow};
use crate::dem::rng::Rng;
use crate::io::plot::{Figure, Panel, Series, Window};
use serde::Serialize;

/// The end of one branch of one loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BranchEnd {
    pub phi: f64,
    /// The packing (the case's seed).
    pub seed: u64,
    pub branch: String,
    pub rate: f64,
    pub pressure: f64,
    pub pressure_err: f64,
    pub shear_stress: f64,
    /// d ln P / d ln γ̇ between the branch's two lowest rates.
    pub slope: f64,
    pub solid: bool,
}

/// A critical density: the mean over the packings fitted, with its error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Critical {
    pub phi_c: f64,
    /// Standard error of the mean over packings; with one packing the bootstrap standard
    /// deviation over its φ (NaN when neither has two values).
    pub phi_c_err: f64,
    /// Each packing's fit: (seed, fit).
    pub packings: Vec<(u64, BranchFit)>,
}

/// The loops' summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Loops {
    pub ends: Vec<BranchEnd>,
    /// Loops (φ, packing) in the table.
    pub loops: usize,
    /// φ where some packing's two branches end in different states.
    pub hysteretic_phi: Vec<f64>,
    /// Lowest φ that ends solid on some branch, highest φ that ends liquid on some branch.
    pub lowest_solid_phi: Option<f64>,
    pub highest_liquid_phi: Option<f64>,
    pub phi_s: Option<Critical>,
    pub phi_l: Option<Critical>,
    pub delta: f64,
    pub bootstrap: usize,
}

/// Slope between the two lowest rates above which the end state counts as liquid: halfway
/// between the yield stress (0) and Bagnold's γ̇² (2).
pub const LIQUID_SLOPE: f64 = 1.0;

/// The branch ends of every loop, in the table's (φ, seed) order.
fn branch_ends(rows: &[FlowRow]) -> Vec<BranchEnd> {
    let mut ends = Vec::new();
    for (phi, seed) in loop_keys(rows) {
        for branch in ["up", "down"] {
            let mut b: Vec<&FlowRow> = rows
                .iter()
                .filter(|r| r.phi == phi && r.seed == seed && r.branch == branch)
                .collect();
            b.sort_by(|x, y| x.rate.total_cmp(&y.rate));
            if b.len() < 2 || b[0].pressure <= 0.0 || b[1].pressure <= 0.0 {
                continue;
            }
            let slope = (b[1].pressure / b[0].pressure).ln() / (b[1].rate / b[0].rate).ln();
            ends.push(BranchEnd {
                phi,
                seed,
                branch: branch.to_owned(),
                rate: b[0].rate,
                pressure: b[0].pressure,
                pressure_err: b[0].pressure_err,
                shear_stress: b[0].shear_stress,
                slope,
                solid: slope <= LIQUID_SLOPE,
            });
        }
    }
    ends
}

/// The distinct (φ, seed) of the rows, sorted.
fn loop_keys(rows: &[FlowRow]) -> Vec<(f64, u64)> {
    let mut k: Vec<(f64, u64)> = rows.iter().map(|r| (r.phi, r.seed)).collect();
    k.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    k.dedup();
    k
}

/// The state a critical density is fitted on: φ_S on the solid ends, φ_L on the liquid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Solid,
    Liquid,
}

/// The points of a critical-density fit: one per loop that ends in `state` (the branch
/// with the larger value when both do), P for solid ends, P/γ̇² for liquid ends.
fn loop_points(ends: &[&BranchEnd], state: State) -> Vec<(f64, f64)> {
    let solid = state == State::Solid;
    let mut v: Vec<(f64, u64, f64)> = Vec::new();
    for e in ends.iter().filter(|e| e.solid == solid) {
        let y = if solid {
            e.pressure
        } else {
            e.pressure / (e.rate * e.rate)
        };
        match v.iter_mut().find(|p| p.0 == e.phi && p.1 == e.seed) {
            Some(p) => p.2 = p.2.max(y),
            None => v.push((e.phi, e.seed, y)),
        }
    }
    v.into_iter().map(|(phi, _, y)| (phi, y)).collect()
}

/// φ_S (P = A (φ − φ_S)^Δ) or φ_L (P/γ̇² = A (φ_L − φ)^−4) of `pts`; `None` below three
/// distinct φ: repeated packings of one φ do not fix a power law's origin.
fn critical_fit(pts: &[(f64, f64)], delta: f64, state: State) -> Option<BranchFit> {
    let phis = distinct(pts.iter().map(|p| p.0));
    if phis.len() < 3 {
        return None;
    }
    match state {
        State::Solid => fixed_exponent_fit(pts, delta, phis[0] - 0.2, phis[0] - 1e-4),
        State::Liquid => {
            let hi = phis[phis.len() - 1];
            fixed_exponent_fit(pts, -4.0, hi + 1e-4, hi + 0.2)
        }
    }
}

/// The critical density of `state` for each packing and their mean; with one packing the
/// error is the standard deviation over `samples` bootstrap resamples of its points (drawn
/// with replacement, a point drawn twice counting twice; generator `rng`).
fn critical(
    ends: &[BranchEnd],
    delta: f64,
    state: State,
    samples: usize,
    rng: &mut Rng,
) -> Option<Critical> {
    let mut seeds: Vec<u64> = ends.iter().map(|e| e.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let points: Vec<(u64, Vec<(f64, f64)>)> = seeds
        .iter()
        .map(|&s| {
            let own: Vec<&BranchEnd> = ends.iter().filter(|e| e.seed == s).collect();
            (s, loop_points(&own, state))
        })
        .collect();
    // (index into `points`, fit) of the packings with enough φ in `state`.
    let fitted: Vec<(usize, BranchFit)> = points
        .iter()
        .enumerate()
        .filter_map(|(k, (_, pts))| critical_fit(pts, delta, state).map(|f| (k, f)))
        .collect();
    let values: Vec<f64> = fitted.iter().map(|p| p.1.phi_c).collect();
    let (mean, err) = match values.len() {
        0 => return None,
        1 => {
            let pts = &points[fitted[0].0].1;
            let boot: Vec<f64> = (0..samples)
                .filter_map(|_| {
                    let drawn: Vec<(f64, f64)> =
                        (0..pts.len()).map(|_| pts[rng.index(pts.len())]).collect();
                    critical_fit(&drawn, delta, state).map(|f| f.phi_c)
                })
                .collect();
            let err = if boot.len() >= 2 {
                mean_sd(&boot).1
            } else {
                f64::NAN
            };
            (values[0], err)
        }
        n => {
            let (m, sd) = mean_sd(&values);
            (m, sd / (n as f64).sqrt())
        }
    };
    Some(Critical {
        phi_c: mean,
        phi_c_err: err,
        packings: fitted.into_iter().map(|(k, f)| (points[k].0, f)).collect(),
    })
}

/// Classify the branch ends and fit the critical densities (errors: see the module notes;
/// `samples` bootstrap resamples with generator `seed` where one packing is fitted).
pub fn loops(rows: &[FlowRow], delta: f64, samples: usize, seed: u64) -> Loops {
    let ends = branch_ends(rows);
    let keys = loop_keys(rows);
    let phis = distinct(rows.iter().map(|r| r.phi));
    let hysteretic_phi = phis
        .iter()
        .copied()
        .filter(|&phi| {
            keys.iter().filter(|k| k.0 == phi).any(|&(_, s)| {
                let st: Vec<bool> = ends
                    .iter()
                    .filter(|e| e.phi == phi && e.seed == s)
                    .map(|e| e.solid)
                    .collect();
                st.len() == 2 && st[0] != st[1]
            })
        })
        .collect();
    let lowest_solid_phi = ends
        .iter()
        .filter(|e| e.solid)
        .map(|e| e.phi)
        .reduce(f64::min);
    let highest_liquid_phi = ends
        .iter()
        .filter(|e| !e.solid)
        .map(|e| e.phi)
        .reduce(f64::max);
    let mut rng = Rng::new(seed);
    let phi_s = critical(&ends, delta, State::Solid, samples, &mut rng);
    let phi_l = critical(&ends, delta, State::Liquid, samples, &mut rng);
    Loops {
        loops: keys.len(),
        hysteretic_phi,
        lowest_solid_phi,
        highest_liquid_phi,
        phi_s,
        phi_l,
        ends,
        delta,
        bootstrap: samples,
    }
}

impl Loops {
    pub fn table(&self) -> String {
        let mut s = format!(
            "hysteresis loops: {} loops (φ × packing), state at the lowest rate of each branch (solid: d ln P/d ln γ̇ ≤ 1)\n",
            self.loops
        );
        s += "  phi      seed  branch  rate        P            slope   state\n";
        for e in &self.ends {
            s += &format!(
                "  {:<8} {:<5} {:<7} {:<11.3e} {:<12.4e} {:>6.2}  {}\n",
                e.phi,
                e.seed,
                e.branch,
                e.rate,
                e.pressure,
                e.slope,
                if e.solid { "solid" } else { "liquid" }
            );
        }
        s += &format!(
            "  hysteretic φ (a packing's branches end in different states): {:?}\n",
            self.hysteretic_phi
        );
        s += &format!(
            "  lowest φ ending solid: {:?}; highest φ ending liquid: {:?}\n",
            self.lowest_solid_phi, self.highest_liquid_phi
        );
        let fit = |f: &Option<Critical>| match f {
            Some(c) => {
                let each: Vec<String> = c
                    .packings
                    .iter()
                    .map(|(s, f)| format!("{:.4} (seed {s}, {} φ)", f.phi_c, f.points))
                    .collect();
                let how = if c.packings.len() > 1 {
                    format!("mean of {} packings ± its standard error", c.packings.len())
                } else {
                    format!(
                        "one packing, error from {} bootstrap resamples of its φ",
                        self.bootstrap
                    )
                };
                format!(
                    "{:.4} ± {:.4} ({how}: {})",
                    c.phi_c,
                    c.phi_c_err,
                    each.join(", ")
                )
            }
            None => "not fitted (3 φ in that state in some packing needed)".to_owned(),
        };
        s += &format!(
            "  φ_S (P = A (φ − φ_S)^Δ, solid ends): {}\n",
            fit(&self.phi_s)
        );
        s += &format!(
            "  φ_L (P = A γ̇² (φ_L − φ)^−4, liquid ends): {}\n",
            fit(&self.phi_l)
        );
        s
    }

    /// P and S against γ̇, the up and down branch of each loop.
    pub fn figure(&self, rows: &[FlowRow]) -> Figure {
        let keys = loop_keys(rows);
        let many = keys.iter().any(|k| k.1 != keys[0].1);
        let panel = |name: &str, get: &dyn Fn(&FlowRow) -> f64| {
            let mut series = Vec::new();
            for &(phi, seed) in &keys {
                for branch in ["up", "down"] {
                    let mut b: Vec<&FlowRow> = rows
                        .iter()
                        .filter(|r| r.phi == phi && r.seed == seed && r.branch == branch)
                        .collect();
                    b.sort_by(|x, y| x.rate.total_cmp(&y.rate));
                    let packing = if many {
                        format!(" (seed {seed})")
                    } else {
                        String::new()
                    };
                    series.push(Series {
                        label: format!("φ = {phi} {branch}{packing}"),
                        x: b.iter().map(|r| r.rate).collect(),
                        y: b.iter().map(|r| get(r)).collect(),
                    });
                }
            }
            log_panel(name, "shear rate γ̇", name, series)
        };
        Figure {
            title: format!(
                "Hysteresis loops (μ = {}): rate up from a fresh packing, then down",
                rows.first().map_or(0.0, |r| r.mu)
            ),
            panels: vec![
                panel("pressure P", &|r| r.pressure),
                panel("shear stress S", &|r| r.shear_stress),
            ],
            notes: vec![format!("hysteretic φ: {:?}", self.hysteretic_phi)],
        }
    }

    /// The phase diagram (seed 001, frictional): the pressure at the lowest rate and the
    /// flow curve's slope there against φ, up and down branches apart (each point one
    /// packing), with the band φ_S … φ_L shaded.
    pub fn phase_diagram(&self) -> Figure {
        let window = match (&self.phi_s, &self.phi_l) {
            (Some(s), Some(l)) => Some(Window {
                label: format!(
                    "φ_S = {:.4} ± {:.4} … φ_L = {:.4} ± {:.4}",
                    s.phi_c, s.phi_c_err, l.phi_c, l.phi_c_err
                ),
                from: s.phi_c.min(l.phi_c),
                to: s.phi_c.max(l.phi_c),
            }),
            _ => None,
        };
        let series = |get: &dyn Fn(&BranchEnd) -> f64| -> Vec<Series> {
            ["up", "down"]
                .iter()
                .map(|&branch| {
                    let mut e: Vec<&BranchEnd> =
                        self.ends.iter().filter(|e| e.branch == branch).collect();
                    e.sort_by(|a, b| a.phi.total_cmp(&b.phi).then(a.seed.cmp(&b.seed)));
                    Series {
                        label: if branch == "up" {
                            "up: rate raised from a fresh packing".to_owned()
                        } else {
                            "down: rate lowered from the top".to_owned()
                        },
                        x: e.iter().map(|e| e.phi).collect(),
                        y: e.iter().map(|e| get(e)).collect(),
                    }
                })
                .collect()
        };
        // Each branch ends at its own lowest rate; name them all, not the first end's.
        let rate = match distinct(self.ends.iter().map(|e| e.rate)).as_slice() {
            [] => "–".to_owned(),
            [r] => format!("{r:e}"),
            [lo, .., hi] => format!("{lo:e} … {hi:e} (each branch's lowest)"),
        };
        let mut slope = series(&|e| e.slope);
        let (lo, hi) = self
            .ends
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), e| {
                (a.min(e.phi), b.max(e.phi))
            });
        slope.push(Series {
            label: format!("liquid above, solid below (slope {LIQUID_SLOPE})"),
            x: vec![lo, hi],
            y: vec![LIQUID_SLOPE; 2],
        });
        Figure {
            title: format!(
                "Frictional phase diagram (Δ = {}): state at the lowest rate γ̇ = {rate}",
                self.delta
            ),
            panels: vec![
                Panel {
                    title: format!("pressure at γ̇ = {rate}"),
                    x_label: "packing fraction φ".into(),
                    y_label: "P".into(),
                    series: series(&|e| e.pressure),
                    log_x: false,
                    log_y: true,
                    window: window.clone(),
                },
                Panel {
                    title: "flow-curve slope d ln P / d ln γ̇ (2 liquid, 0 solid)".into(),
                    x_label: "packing fraction φ".into(),
                    y_label: "slope".into(),
                    series: slope,
                    log_x: false,
                    log_y: false,
                    window,
                },
            ],
            notes: vec![format!(
                "{} loops; hysteretic φ (a packing's branches end in different states): {:?}",
                self.loops, self.hysteretic_phi
            )],
        }
    }
}
