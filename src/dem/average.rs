//! Block averages: the steady window is cut into B contiguous blocks; the error bar is the
//! standard error of the block means, s_B/√B (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461
//! (1989)), valid when a block is longer than the correlation time.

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

/// Mean and standard error of `x` over `blocks` blocks.
pub fn block_average(x: &[f64], blocks: usize) -> Estimate {
    let bm = block_means(x, blocks);
    Estimate {
        mean: bm.iter().sum::<f64>() / bm.len().max(1) as f64,
        err: sem(&bm),
    }
}

/// Ratio of means ⟨a⟩/⟨b⟩ with the error from the per-block ratios.
pub fn block_ratio(a: &[f64], b: &[f64], blocks: usize) -> Estimate {
    let (ma, mb) = (block_means(a, blocks), block_means(b, blocks));
    let ratios: Vec<f64> = ma.iter().zip(&mb).map(|(x, y)| x / y).collect();
    let sa: f64 = ma.iter().sum();
    let sb: f64 = mb.iter().sum();
    Estimate {
        mean: sa / sb,
        err: sem(&ratios),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_error_of_independent_data() {
        // Exact: for blocks of equal size the SEM of block means of iid data with variance
        // σ² is σ/√n_total in expectation; here a deterministic alternating sequence
        // ±1 in blocks of 2 has every block mean 0, so the error is exactly 0.
        let x: Vec<f64> = (0..100)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let e = block_average(&x, 10);
        assert_eq!(e.mean, 0.0);
        assert_eq!(e.err, 0.0);
        // Block means 0..9 (each block constant): mean 4.5, SEM = sqrt(var/10), var = 55/6.
        let y: Vec<f64> = (0..100).map(|k| (k / 10) as f64).collect();
        let e = block_average(&y, 10);
        assert_eq!(e.mean, 4.5);
        assert!((e.err - (55.0f64 / 6.0 / 10.0).sqrt()).abs() < 1e-14);
    }
}
