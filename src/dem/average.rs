//! Averages over the steady window with error bars. Two estimates of the standard error are
//! formed and the larger is reported: the standard error of B contiguous block means, s_B/√B
//! (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989)), which is too small when a block is
//! not much longer than the correlation time, and √(2 τ_int s²/n) from the integrated
//! autocorrelation time with Sokal's automatic window M ≥ 5 τ_int (Sokal, in Functional
//! Integration, Plenum 1997, §3).

use serde::Serialize;

/// A mean and its standard error.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Estimate {
    pub mean: f64,
    pub err: f64,
}

fn blocks_of(n: usize, blocks: usize) -> (usize, usize) {
    let b = blocks.min(n).max(1);
    (b, n / b)
}

fn sem(values: &[f64]) -> f64 {
    let b = values.len();
    if b < 2 {
        return f64::NAN;
    }
    let m = values.iter().sum::<f64>() / b as f64;
    let var = values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (b - 1) as f64;
    (var / b as f64).sqrt()
}

/// Block means of `x` (the samples that do not fill a whole block are dropped at the end).
pub fn block_means(x: &[f64], blocks: usize) -> Vec<f64> {
    let (b, len) = blocks_of(x.len(), blocks);
    if len == 0 {
        return Vec::new();
    }
    (0..b)
        .map(|k| x[k * len..(k + 1) * len].iter().sum::<f64>() / len as f64)
        .collect()
}

/// Integrated autocorrelation time of `x` in samples, τ = 1/2 + Σ_{t=1}^{M} ρ(t), with the
/// smallest window M ≥ 5 τ(M).
pub fn autocorrelation_time(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 4 {
        return 0.5;
    }
    let m = x.iter().sum::<f64>() / n as f64;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64;
    if var == 0.0 {
        return 0.5;
    }
    let mut tau = 0.5;
    for lag in 1..n / 2 {
        let c: f64 = (0..n - lag)
            .map(|i| (x[i] - m) * (x[i + lag] - m))
            .sum::<f64>()
            / ((n - lag) as f64 * var);
        tau += c;
        if lag as f64 >= 5.0 * tau {
            break;
        }
    }
    tau.max(0.5)
}

/// Standard error of the mean of correlated samples, √(2 τ_int s² / n).
fn autocorrelation_sem(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 4 {
        return f64::NAN;
    }
    let m = x.iter().sum::<f64>() / n as f64;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64;
    (2.0 * autocorrelation_time(x) * var / n as f64).sqrt()
}

/// Mean of `x` (over the samples that fill the blocks) and the larger of the block and the
/// autocorrelation standard errors.
pub fn block_average(x: &[f64], blocks: usize) -> Estimate {
    let bm = block_means(x, blocks);
    let used = bm.len() * (x.len() / bm.len().max(1));
    Estimate {
        mean: bm.iter().sum::<f64>() / bm.len().max(1) as f64,
        err: sem(&bm).max(autocorrelation_sem(&x[..used])),
    }
}

/// Ratio of means R = ⟨a⟩/⟨b⟩; error: the larger of the spread of the per-block ratios and
/// the autocorrelation error of the linearised series (a − R b)/⟨b⟩ (delta method).
pub fn block_ratio(a: &[f64], b: &[f64], blocks: usize) -> Estimate {
    let (ma, mb) = (block_means(a, blocks), block_means(b, blocks));
    let ratios: Vec<f64> = ma.iter().zip(&mb).map(|(x, y)| x / y).collect();
    let sa: f64 = ma.iter().sum();
    let sb: f64 = mb.iter().sum();
    let r = sa / sb;
    let mean_b = sb / mb.len().max(1) as f64;
    let used = mb.len() * (b.len() / mb.len().max(1));
    let lin: Vec<f64> = a[..used]
        .iter()
        .zip(&b[..used])
        .map(|(x, y)| (x - r * y) / mean_b)
        .collect();
    Estimate {
        mean: r,
        err: sem(&ratios).max(autocorrelation_sem(&lin)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::rng::Rng;

    #[test]
    fn autocorrelation_time_of_an_ar1_process() {
        // Exact: x_{k+1} = a x_k + noise has ρ(t) = a^t, τ_int = 1/2 + a/(1 − a) = 9.5 for
        // a = 0.9; with 2e5 samples the estimate's statistical error is ≈ 3 %.
        let mut rng = Rng::new(1);
        let a = 0.9;
        let mut x = vec![0.0; 200_000];
        for k in 1..x.len() {
            x[k] = a * x[k - 1] + rng.normal();
        }
        let tau = autocorrelation_time(&x);
        assert!((tau - 9.5).abs() < 0.1 * 9.5, "tau = {tau}");
    }

    #[test]
    fn error_bars_of_known_series() {
        // An alternating series is anticorrelated (τ_int < 1/2 is floored at 1/2), so the
        // error is the naive s/√n although every block mean is exactly 0.
        let x: Vec<f64> = (0..100)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let e = block_average(&x, 10);
        assert_eq!(e.mean, 0.0);
        assert!(
            (e.err - (100.0f64 / 99.0 / 100.0).sqrt()).abs() < 1e-14,
            "{e:?}"
        );
        // Block means 0..9 (each block constant): mean 4.5, block SEM = sqrt(var/10) with
        // var = 55/6; a slow ramp is more correlated than 10 blocks resolve, so the
        // autocorrelation error is at least as large.
        let y: Vec<f64> = (0..100).map(|k| (k / 10) as f64).collect();
        let e = block_average(&y, 10);
        assert_eq!(e.mean, 4.5);
        assert!(e.err >= (55.0f64 / 6.0 / 10.0).sqrt() - 1e-14);
    }
}
