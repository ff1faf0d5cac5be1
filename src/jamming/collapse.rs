//! The critical scaling collapse of seed 001 (Otsuki & Hayakawa, PRE 80, 011308 (2009);
//! closures.md §7): near the jamming point φ_J each steady-flow quantity Q ∈ {S, P, T} is
//!
//! Q(γ̇, φ) = |Δφ|^y_Q 𝒬±(γ̇ |Δφ|^(−a_Q)),  Δφ = φ − φ_J,
//!
//! with theory y_S = y_P = Δ, y_T = x = 2 + Δ, a = (Δ + 4)/2 for a contact force k δ^Δ.
//!
//! **Method.** In the scaled variables u = ln γ̇ − a ln|Δφ|, v = ln Q − y ln|Δφ| every φ
//! traces one curve, and the curves of one branch (the sign of Δφ) fall on one master curve
//! at the right (φ_J, y, a). The quality of a trial is the spread of the collapsed curves
//! measured against each other (Bhattacharjee & Seno, J. Phys. A 34, 6375 (2001)): for every
//! point i of curve k and every other curve l of its branch whose u-range covers u_i, the
//! squared distance of v_i from curve l's piecewise-linear interpolant at u_i, in units of
//! the combined error bars, r² = (v_i − v_l(u_i))² / (σ_i² + σ_l²); Q is the mean of r² over
//! all such pairs. Trials that make the curves miss each other (too few pairs to judge) are
//! penalised as if each missing pair sat [`MISSING_PAIR_R2`] apart, so the fit cannot win by
//! pulling the curves apart. S, P and T share φ_J; each has its own y and a. The sum of the
//! three qualities is minimised by a bounded Nelder–Mead from the best φ_J of a scan at the
//! theory's exponents. Errors: [`crate::jamming::analysis`] bootstraps over runs.

use super::fit::nelder_mead;
use serde::Serialize;

/// One measured value of a quantity at (φ, γ̇) with its standard error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub phi: f64,
    pub rate: f64,
    pub value: f64,
    pub err: f64,
}

/// Which points take part.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CollapseOptions {
    /// Points with |φ − φ_J| below this are left out (log|Δφ| diverges at φ_J, and the
    /// finite system rounds the transition there).
    pub min_distance: f64,
    /// Points with |φ − φ_J| above this are left out (outside the critical region).
    pub max_distance: f64,
}

impl Default for CollapseOptions {
    fn default() -> Self {
        Self {
            min_distance: 0.002,
            max_distance: 0.08,
        }
    }
}

/// Relative error floor of a point in the collapse (1 %): a run's block error can be far
/// smaller than its systematic error (finite N, finite window).
pub const ERROR_FLOOR: f64 = 0.01;

/// r² charged for each pair missing below the required overlap (3σ apart).
pub const MISSING_PAIR_R2: f64 = 9.0;

/// One φ's points in scaled variables: (above φ_J, φ, [(u, v, σ)] sorted by u).
type Curve = (bool, f64, Vec<(f64, f64, f64)>);

/// The collapse of one quantity at a trial (φ_J, y, a): the mean r² and the pairs counted.
pub fn quality(
    points: &[Point],
    phi_j: f64,
    y: f64,
    a: f64,
    opts: &CollapseOptions,
) -> (f64, usize) {
    // Curves keyed by (branch, φ); each a list of (u, v, σ) sorted by u.
    let mut curves: Vec<Curve> = Vec::new();
    let mut used = 0usize;
    for p in points {
        let d = p.phi - phi_j;
        if d.abs() < opts.min_distance || d.abs() > opts.max_distance || p.value <= 0.0 {
            continue;
        }
        let l = d.abs().ln();
        let u = p.rate.ln() - a * l;
        let v = p.value.ln() - y * l;
        let s = (p.err / p.value).abs().max(ERROR_FLOOR);
        let above = d > 0.0;
        match curves.iter_mut().find(|c| c.0 == above && c.1 == p.phi) {
            Some(c) => c.2.push((u, v, s)),
            None => curves.push((above, p.phi, vec![(u, v, s)])),
        }
        used += 1;
    }
    for c in &mut curves {
        c.2.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let (mut sum, mut pairs) = (0.0, 0usize);
    for (k, ck) in curves.iter().enumerate() {
        for (l, cl) in curves.iter().enumerate() {
            if k == l || ck.0 != cl.0 {
                continue;
            }
            for &(u, v, s) in &ck.2 {
                if let Some((vl, sl)) = interpolate(&cl.2, u) {
                    sum += (v - vl).powi(2) / (s * s + sl * sl);
                    pairs += 1;
                }
            }
        }
    }
    // Each used point should meet at least one other curve on average, half of them at least.
    let need = used.div_ceil(2).max(2);
    let missing = need.saturating_sub(pairs);
    let q = (sum + MISSING_PAIR_R2 * missing as f64) / pairs.max(need) as f64;
    (q, pairs)
}

/// v and σ of a curve (sorted by u) at u by linear interpolation; `None` outside its range.
fn interpolate(c: &[(f64, f64, f64)], u: f64) -> Option<(f64, f64)> {
    let (first, last) = (c.first()?, c.last()?);
    if u < first.0 || u > last.0 || c.len() < 2 {
        return None;
    }
    let j = c.partition_point(|p| p.0 <= u).clamp(1, c.len() - 1);
    let (a, b) = (c[j - 1], c[j]);
    if b.0 <= a.0 {
        return Some((a.1, a.2));
    }
    let t = (u - a.0) / (b.0 - a.0);
    Some((a.1 + t * (b.1 - a.1), a.2 + t * (b.2 - a.2)))
}

/// Fitted (y, a) of one quantity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Scaling {
    pub exponent_phi: f64,
    pub crossover: f64,
}

/// The joint collapse of S, P, T.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Collapse {
    pub phi_j: f64,
    /// S, P, T.
    pub quantities: [Scaling; 3],
    /// Σ of the three mean r².
    pub quality: f64,
}

/// The theory's (y, a) of S, P, T for contact exponent Δ (seed 001).
pub fn theory(delta: f64) -> [Scaling; 3] {
    let a = 0.5 * (delta + 4.0);
    [
        Scaling {
            exponent_phi: delta,
            crossover: a,
        },
        Scaling {
            exponent_phi: delta,
            crossover: a,
        },
        Scaling {
            exponent_phi: 2.0 + delta,
            crossover: a,
        },
    ]
}

/// Bounds of the search: φ_J within the data's φ range; y in (0.1, 8), a in (0.5, 8).
const Y_RANGE: (f64, f64) = (0.1, 8.0);
const A_RANGE: (f64, f64) = (0.5, 8.0);
/// Bounds of both exponents when φ_J is held ([`fit_exponents`], the oscillatory
/// collapses): [0, 8]. A bound at 0.5, as [`A_RANGE`] has for the flow crossover (≈ 2 there),
/// clipped the quasi-static crossover q of the N = 256 maps at exactly 0.5
/// (validation/jamming/README.md §2c); 0 is the limit of no scaling at all.
pub const HELD_RANGE: (f64, f64) = (0.0, 8.0);

/// Fit the joint collapse of S, P, T (`data[q]`), starting from `start` when given (the
/// bootstrap starts from the full fit) or else from a scan of φ_J at the theory's
/// exponents for Δ.
pub fn fit(
    data: &[Vec<Point>; 3],
    delta: f64,
    opts: &CollapseOptions,
    start: Option<&Collapse>,
) -> Option<Collapse> {
    let phis = data.iter().flatten().map(|p| p.phi);
    let lo = phis.clone().fold(f64::INFINITY, f64::min);
    let hi = phis.fold(f64::NEG_INFINITY, f64::max);
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let objective = |x: &[f64]| -> f64 {
        (0..3)
            .map(|q| quality(&data[q], x[0], x[1 + 2 * q], x[2 + 2 * q], opts).0)
            .sum()
    };
    let th = theory(delta);
    let start = match start {
        Some(c) => *c,
        None => {
            let mut best = (f64::INFINITY, lo);
            for k in 0..=80 {
                let pj = lo + (hi - lo) * k as f64 / 80.0;
                let mut x = vec![pj];
                for s in &th {
                    x.extend([s.exponent_phi, s.crossover]);
                }
                let q = objective(&x);
                if q < best.0 {
                    best = (q, pj);
                }
            }
            Collapse {
                phi_j: best.1,
                quantities: th,
                quality: best.0,
            }
        }
    };
    let mut x0 = vec![start.phi_j];
    for s in &start.quantities {
        x0.extend([s.exponent_phi, s.crossover]);
    }
    let mut lo_b = vec![lo];
    let mut hi_b = vec![hi];
    let mut step = vec![0.1 * (hi - lo)];
    for _ in 0..3 {
        lo_b.extend([Y_RANGE.0, A_RANGE.0]);
        hi_b.extend([Y_RANGE.1, A_RANGE.1]);
        step.extend([0.3, 0.5]);
    }
    // Two restarts: Nelder–Mead can stall on the steps of a piecewise objective.
    let (mut x, mut v) = nelder_mead(&objective, &x0, &step, &lo_b, &hi_b, 4000, 1e-9);
    for _ in 0..2 {
        let small: Vec<f64> = step.iter().map(|s| 0.3 * s).collect();
        let (x2, v2) = nelder_mead(&objective, &x, &small, &lo_b, &hi_b, 4000, 1e-9);
        if v2 >= v {
            break;
        }
        (x, v) = (x2, v2);
    }
    let s = |q: usize| Scaling {
        exponent_phi: x[1 + 2 * q],
        crossover: x[2 + 2 * q],
    };
    Some(Collapse {
        phi_j: x[0],
        quantities: [s(0), s(1), s(2)],
        quality: v,
    })
}

/// Fit (y, a) of one scaling form Q = Δφ^y 𝒬(x Δφ^−a) with φ_J held at `phi_j`, over
/// `sets` of points that share the exponents (e.g. G′ and G″ of G*; a [`Point`]'s `rate` is
/// the scaled variable x, a shear rate, amplitude or frequency): the summed [`quality`] is
/// minimised by a bounded Nelder–Mead from `start`. Returns the exponents and the quality;
/// `None` unless two φ-curves of two points or more take part and some overlap at the
/// optimum (otherwise the fit would stay at `start`).
pub fn fit_exponents(
    sets: &[&[Point]],
    phi_j: f64,
    start: Scaling,
    opts: &CollapseOptions,
) -> Option<(Scaling, f64)> {
    let curves = |pts: &[Point]| {
        let mut phis: Vec<f64> = pts
            .iter()
            .filter(|p| {
                let d = (p.phi - phi_j).abs();
                d >= opts.min_distance && d <= opts.max_distance && p.value > 0.0
            })
            .map(|p| p.phi)
            .collect();
        phis.sort_by(f64::total_cmp);
        phis.chunk_by(|a, b| a == b)
            .filter(|c| c.len() >= 2)
            .count()
    };
    if sets.iter().all(|s| curves(s) < 2) {
        return None;
    }
    let objective = |x: &[f64]| -> f64 {
        sets.iter()
            .map(|s| quality(s, phi_j, x[0], x[1], opts).0)
            .sum()
    };
    let lo = [HELD_RANGE.0; 2];
    let hi = [HELD_RANGE.1; 2];
    let x0 = [start.exponent_phi, start.crossover];
    let (x, v) = nelder_mead(&objective, &x0, &[0.3, 0.5], &lo, &hi, 2000, 1e-9);
    let (x, v) = match nelder_mead(&objective, &x, &[0.1, 0.15], &lo, &hi, 2000, 1e-9) {
        (x2, v2) if v2 < v => (x2, v2),
        _ => (x, v),
    };
    // Curves that nowhere overlap in the scaled variable at the optimum judge nothing: the
    // quality is then the missing-pair penalty alone, flat in (y, a).
    let pairs: usize = sets
        .iter()
        .map(|s| quality(s, phi_j, x[0], x[1], opts).1)
        .sum();
    if pairs == 0 {
        return None;
    }
    Some((
        Scaling {
            exponent_phi: x[0],
            crossover: x[1],
        },
        v,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_perfect_collapse_has_zero_spread_and_a_wrong_one_does_not() {
        // S = |Δφ| F(γ̇/|Δφ|^2.5) with F(z) = 1 + z^0.4 above and z²/(1 + z^1.6) below: at the
        // true exponents every curve lies on F, so each interpolated distance is 0 up to the
        // interpolant's error (≲ 1 in units of the 1 % floor at this spacing); at y = 1.5 the curves
        // are shifted apart by ≈ 0.2 in ln, r² ≈ 200.
        let mut pts = Vec::new();
        for &phi in &[0.80, 0.81, 0.82, 0.86, 0.87, 0.88] {
            for k in 0..30 {
                let rate = 10f64.powf(-7.0 + 0.2 * k as f64);
                let d: f64 = phi - 0.84;
                let z = rate / d.abs().powf(2.5);
                let f = if d > 0.0 {
                    1.0 + z.powf(0.4)
                } else {
                    z * z / (1.0 + z.powf(1.6))
                };
                pts.push(Point {
                    phi,
                    rate,
                    value: d.abs() * f,
                    err: 0.0,
                });
            }
        }
        let o = CollapseOptions::default();
        let (good, n) = quality(&pts, 0.84, 1.0, 2.5, &o);
        let (bad, _) = quality(&pts, 0.84, 1.5, 2.5, &o);
        assert!(
            n > 100 && good < 2.0 && bad > 10.0 * good,
            "{good} {bad} {n}"
        );
    }
}
