//! Monotone piecewise-cubic Hermite interpolation (PCHIP) of a table y_k at knots x_k, held
//! constant outside the knots: the interpolant of the calibrated correction tables
//! ([`super::correction`]) and of their fit ([`crate::calibrate::smooth`]).
//!
//! Why not linear: the piecewise-linear table has a jump of its derivative at every knot, and
//! the pressure factor's derivative enters ∂p/∂φ, which the continuum solvers differentiate
//! again (the Newton Jacobian of a column). (That jump was suspected of the couette-gravity
//! regression of calib4 and measured not to be its cause — the kinetic blend's yield stress
//! was: validation/calibration/README.md — but a Newton solver needs C¹ all the same.)
//! PCHIP is C¹, its derivative is exact (below), and it is shape preserving: between two
//! knots it stays between their values, so a table fitted to data never overshoots where the
//! data do not.
//!
//! Slopes (Fritsch & Butland, SIAM J. Sci. Stat. Comput. 5, 300 (1984); the form of Moler,
//! *Numerical Computing with MATLAB*, ch. 3, and of SciPy's `PchipInterpolator`): at an interior
//! knot, with the secants δ_{k−1}, δ_k of the two intervals h_{k−1}, h_k,
//! d_k = 0 where δ_{k−1} δ_k ≤ 0, else the weighted harmonic mean
//! d_k = (w₁ + w₂)/(w₁/δ_{k−1} + w₂/δ_k), w₁ = 2h_k + h_{k−1}, w₂ = h_k + 2h_{k−1}, which lies
//! within 3 min(|δ_{k−1}|, |δ_k|) (the Fritsch–Carlson monotonicity region). At the first and
//! last knot d = 0: the table is constant beyond them, so a zero end slope is what makes it C¹
//! there too (and 0 is inside the monotonicity region of any end interval).
//!
//! For the fit: every slope is positively homogeneous of degree one in y, so the interpolant
//! is too, and Euler's identity P(x; y) = Σ_k ∂P/∂y_k · y_k holds wherever it is
//! differentiable ([`gradient`]): a Gauss–Newton step of a least-squares fit of y is the linear
//! least-squares problem with the matrix of these gradients.

/// The Hermite slope at knot `k`, and its gradient with respect to (y_{k−1}, y_k, y_{k+1})
/// (zero at the two end knots).
fn slope(xs: &[f64], ys: &[f64], k: usize) -> (f64, [f64; 3]) {
    let n = xs.len();
    if k == 0 || k + 1 >= n {
        return (0.0, [0.0; 3]);
    }
    let (h0, h1) = (xs[k] - xs[k - 1], xs[k + 1] - xs[k]);
    let (a, b) = ((ys[k] - ys[k - 1]) / h0, (ys[k + 1] - ys[k]) / h1);
    if a * b <= 0.0 {
        return (0.0, [0.0; 3]);
    }
    let (w1, w2) = (2.0 * h1 + h0, h1 + 2.0 * h0);
    let d = (w1 + w2) / (w1 / a + w2 / b);
    // ∂d/∂a = d² w₁/((w₁ + w₂) a²), ∂d/∂b = d² w₂/((w₁ + w₂) b²); a = (y_k − y_{k−1})/h0,
    // b = (y_{k+1} − y_k)/h1.
    let da = d * d * w1 / ((w1 + w2) * a * a);
    let db = d * d * w2 / ((w1 + w2) * b * b);
    (d, [-da / h0, da / h0 - db / h1, db / h1])
}

/// The interval [x_k, x_{k+1}] that holds `x` and the position t ∈ [0, 1) in it, or `None`
/// outside (x ≤ x₀ or x ≥ x_last, where the table is constant); also `None` for a NaN x, so
/// that a NaN state reaches the caller's finiteness checks instead of panicking the search.
fn interval(xs: &[f64], x: f64) -> Option<(usize, f64)> {
    let n = xs.len();
    if n < 2 || !(x > xs[0] && x < xs[n - 1]) {
        return None;
    }
    let k = xs.partition_point(|&v| v <= x) - 1;
    Some((k, (x - xs[k]) / (xs[k + 1] - xs[k])))
}

/// The value at the nearest end of the table (outside the knots); 1 for an empty table.
fn held(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    match (ys.first(), ys.last()) {
        (Some(&first), Some(&last)) => {
            if x <= xs[0] {
                first
            } else {
                last
            }
        }
        _ => 1.0,
    }
}

/// (P(x), P′(x)) of the table (`xs` strictly increasing, one `ys` per knot); constant with
/// zero slope outside the knots, 1 for an empty table.
pub fn eval(xs: &[f64], ys: &[f64], x: f64) -> (f64, f64) {
    let Some((k, t)) = interval(xs, x) else {
        return (held(xs, ys, x), 0.0);
    };
    hermite(xs, ys, k, t, slope(xs, ys, k).0, slope(xs, ys, k + 1).0)
}

/// The end slope of Moler's `pchip` (*Numerical Computing with MATLAB*, ch. 3; SciPy's
/// `PchipInterpolator`): the one-sided three-point estimate from the end interval (width
/// `h0`, secant `s0`) and the next (`h1`, `s1`), zero where its sign is not the end
/// secant's, and at most 3 s0 where the data turn in the next interval (the Fritsch–Carlson
/// monotonicity region).
fn end_slope(h0: f64, h1: f64, s0: f64, s1: f64) -> f64 {
    let d = ((2.0 * h0 + h1) * s0 - h0 * s1) / (h0 + h1);
    if s0 == 0.0 || d.signum() != s0.signum() {
        0.0
    } else if s0.signum() != s1.signum() && d.abs() > 3.0 * s0.abs() {
        3.0 * s0
    } else {
        d
    }
}

/// P(x) of a table read only between its knots (the μ axis of a calibrated closure, where
/// an (e, μ) outside the grid is an input error): the interior slopes of [`eval`], but end
/// slopes from the data ([`end_slope`]) instead of zero, so that the first and last
/// intervals follow the trend of the next one (φ_c(μ) falls steeply from μ = 0); two knots
/// give the straight line, one a constant. Outside the knots: the nearest end value.
pub fn eval_between(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    let Some((k, t)) = interval(xs, x) else {
        return held(xs, ys, x);
    };
    let secant = |j: usize| (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j]);
    let at = |j: usize| match (j, n) {
        (_, 2) => secant(0),
        (0, _) => end_slope(xs[1] - xs[0], xs[2] - xs[1], secant(0), secant(1)),
        (j, _) if j == n - 1 => end_slope(
            xs[n - 1] - xs[n - 2],
            xs[n - 2] - xs[n - 3],
            secant(n - 2),
            secant(n - 3),
        ),
        (j, _) => slope(xs, ys, j).0,
    };
    hermite(xs, ys, k, t, at(k), at(k + 1)).0
}

/// The cubic Hermite interpolant on [x_k, x_{k+1}] with end slopes `d0`, `d1`, at position
/// `t` ∈ [0, 1): (value, derivative in x).
fn hermite(xs: &[f64], ys: &[f64], k: usize, t: f64, d0: f64, d1: f64) -> (f64, f64) {
    let h = xs[k + 1] - xs[k];
    let (t2, t3) = (t * t, t * t * t);
    // Cubic Hermite basis on [0, 1] and its derivative in t.
    let (h00, h10, h01, h11) = (
        2.0 * t3 - 3.0 * t2 + 1.0,
        t3 - 2.0 * t2 + t,
        3.0 * t2 - 2.0 * t3,
        t3 - t2,
    );
    let (g00, g10, g11) = (
        6.0 * t2 - 6.0 * t,
        3.0 * t2 - 4.0 * t + 1.0,
        3.0 * t2 - 2.0 * t,
    );
    let value = h00 * ys[k] + h01 * ys[k + 1] + h * (h10 * d0 + h11 * d1);
    let derivative = g00 * (ys[k] - ys[k + 1]) / h + g10 * d0 + g11 * d1;
    (value, derivative)
}

/// ∂P(x)/∂y_k for every knot k, into `out` (length of `xs`): the row of the fit's design
/// matrix at x. Outside the knots it is 1 at the nearest end knot.
pub fn gradient(xs: &[f64], ys: &[f64], x: f64, out: &mut [f64]) {
    out.iter_mut().for_each(|g| *g = 0.0);
    let n = xs.len();
    let Some((k, t)) = interval(xs, x) else {
        if n > 0 {
            out[if x <= xs[0] { 0 } else { n - 1 }] = 1.0;
        }
        return;
    };
    let h = xs[k + 1] - xs[k];
    let (t2, t3) = (t * t, t * t * t);
    out[k] += 2.0 * t3 - 3.0 * t2 + 1.0;
    out[k + 1] += 3.0 * t2 - 2.0 * t3;
    for (knot, weight) in [(k, h * (t3 - 2.0 * t2 + t)), (k + 1, h * (t3 - t2))] {
        let (_, g) = slope(xs, ys, knot);
        for (j, gj) in g.iter().enumerate() {
            // g[j] is ∂d/∂y at knot − 1 + j; the end knots have g = 0 (no knot −1 is read).
            if *gj != 0.0 {
                out[knot + j - 1] += weight * gj;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XS: [f64; 6] = [0.05, 0.1, 0.3, 0.45, 0.5, 0.6];
    const YS: [f64; 6] = [1.0, 0.95, 0.85, 0.9, 1.2, 1.25];

    #[test]
    fn the_table_passes_through_its_knots_and_is_constant_outside() {
        for (x, y) in XS.iter().zip(YS) {
            assert!((eval(&XS, &YS, *x).0 - y).abs() < 1e-15, "{x}");
        }
        assert_eq!(eval(&XS, &YS, 0.01), (1.0, 0.0));
        assert_eq!(eval(&XS, &YS, 0.7), (1.25, 0.0));
        assert_eq!(eval(&[], &[], 0.3), (1.0, 0.0));
        assert_eq!(eval(&[0.2], &[1.1], 0.3), (1.1, 0.0));
    }

    #[test]
    fn the_derivative_is_exact_and_continuous_across_every_knot() {
        // Against a central difference inside each interval (O(h²) ≈ 1e-10 here), and the
        // left and right one-sided slopes at each knot (C¹), end knots included (slope 0).
        let h = 1e-6;
        for w in XS.windows(2) {
            for s in [0.1, 0.37, 0.5, 0.83] {
                let x = w[0] + s * (w[1] - w[0]);
                let fd = (eval(&XS, &YS, x + h).0 - eval(&XS, &YS, x - h).0) / (2.0 * h);
                assert!((eval(&XS, &YS, x).1 - fd).abs() < 1e-6, "{x}: {fd}");
            }
        }
        for &x in &XS {
            let left = eval(&XS, &YS, x - 1e-9).1;
            let right = eval(&XS, &YS, x + 1e-9).1;
            assert!((left - right).abs() < 1e-5, "{x}: {left} | {right}");
        }
        assert!(eval(&XS, &YS, XS[0] + 1e-9).1.abs() < 1e-5);
    }

    #[test]
    fn read_between_its_knots_a_table_keeps_the_end_trend_and_the_interior_cubic() {
        // Interior intervals: the same cubic as `eval`. End intervals: the end slope of
        // Moler's pchipend, here for the first interval h0 = 0.05, h1 = 0.2, secants −1 and
        // −0.5: d = ((0.1 + 0.2)(−1) − 0.05(−0.5))/0.25 = −1.1 (same sign, no turn: kept), so
        // at t = ½ the Hermite value is ½(y0 + y1) + h0 (d0 − d1)/8 with d1 the interior
        // slope at 0.1.
        for x in [0.2, 0.35, 0.47] {
            assert!(
                (eval_between(&XS, &YS, x) - eval(&XS, &YS, x).0).abs() < 1e-15,
                "{x}"
            );
        }
        for (x, y) in XS.iter().zip(YS) {
            assert!((eval_between(&XS, &YS, *x) - y).abs() < 1e-15, "{x}");
        }
        let d1 = slope(&XS, &YS, 1).0;
        let mid = 0.5 * (YS[0] + YS[1]) + 0.05 * (-1.1 - d1) / 8.0;
        assert!((eval_between(&XS, &YS, 0.075) - mid).abs() < 1e-14);
        // Two knots: the straight line; outside: the end values.
        assert!((eval_between(&[0.0, 1.0], &[1.0, 3.0], 0.25) - 1.5).abs() < 1e-15);
        assert_eq!(eval_between(&XS, &YS, 0.7), 1.25);
        // The end slope is limited: a turn in the next interval caps it at 3 s0, and a
        // sign change zeroes it.
        assert_eq!(end_slope(1.0, 1.0, 1.0, -10.0), 3.0);
        assert_eq!(end_slope(1.0, 1.0, 1.0, 4.0), 0.0);
    }

    #[test]
    fn between_two_knots_the_table_stays_between_their_values() {
        // Shape preservation (Fritsch–Carlson): no overshoot, where a C¹ spline through the
        // same values would (the step from 0.9 at 0.45 to 1.2 at 0.5).
        for w in 0..XS.len() - 1 {
            let (lo, hi) = (YS[w].min(YS[w + 1]), YS[w].max(YS[w + 1]));
            for s in 1..100 {
                let x = XS[w] + s as f64 / 100.0 * (XS[w + 1] - XS[w]);
                let v = eval(&XS, &YS, x).0;
                assert!(
                    v >= lo - 1e-14 && v <= hi + 1e-14,
                    "{x}: {v} outside [{lo}, {hi}]"
                );
            }
        }
    }

    #[test]
    fn the_gradient_in_the_knot_values_matches_differences_and_rebuilds_the_value() {
        let mut g = [0.0; 6];
        for x in [0.02, 0.07, 0.2, 0.44, 0.47, 0.55, 0.61] {
            gradient(&XS, &YS, x, &mut g);
            for k in 0..XS.len() {
                let (mut up, mut down) = (YS, YS);
                up[k] += 1e-7;
                down[k] -= 1e-7;
                let fd = (eval(&XS, &up, x).0 - eval(&XS, &down, x).0) / 2e-7;
                assert!(
                    (g[k] - fd).abs() < 1e-6,
                    "x = {x}, k = {k}: {} against {fd}",
                    g[k]
                );
            }
            // Euler's identity for a function homogeneous of degree one in y.
            let rebuilt: f64 = g.iter().zip(YS).map(|(g, y)| g * y).sum();
            assert!((rebuilt - eval(&XS, &YS, x).0).abs() < 1e-13, "{x}");
        }
    }
}
