//! What a finished sweep run leaves: `runs/<hash>/run.json`, the record of the run (label,
//! overrides, steady-state check, the DEM summary). It is written last and atomically (a
//! temporary file renamed into place), so a run is finished exactly when its record exists
//! and parses.

use crate::dem::average::{block_average, Estimate};
use crate::dem::case::DemCase;
use crate::dem::timeseries::TimeSeries;
use crate::io::paths::{write_file, WriteError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File name of a finished run's record in its folder.
pub const RECORD_FILE: &str = "run.json";

/// Drift of Θ between the two halves of the averaging window: steady when
/// |Θ₂ − Θ₁| ≤ [`STEADY_SIGMAS`] σ, σ = √(σ₁² + σ₂²) from each half's block error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SteadyCheck {
    pub theta_first_half: f64,
    pub theta_second_half: f64,
    /// (Θ₂ − Θ₁)/Θ of the whole window.
    pub relative_drift: f64,
    /// Its standard error.
    pub relative_drift_err: f64,
    pub steady: bool,
}

/// Two standard errors: a 95 % test, so that one run in twenty of a truly steady sweep is
/// flagged (flagged runs are kept, not dropped).
pub const STEADY_SIGMAS: f64 = 2.0;

impl SteadyCheck {
    /// From the run's time series: the samples at t ≥ transient, halved; each half
    /// block-averaged with half the case's blocks (at least 2).
    pub fn from_series(ts: &TimeSeries, case: &DemCase) -> Result<Self, String> {
        let t = ts.column("t").map_err(|e| e.to_string())?;
        let theta = ts.column("theta").map_err(|e| e.to_string())?;
        let win: Vec<f64> = t
            .iter()
            .zip(theta)
            .filter(|(t, _)| **t >= case.run.transient)
            .map(|(_, th)| *th)
            .collect();
        if win.len() < 8 {
            return Err(format!(
                "{}: {} samples in the averaging window; the steady-state check needs 8",
                ts.path.display(),
                win.len()
            ));
        }
        let blocks = (case.run.blocks / 2).max(2);
        let (a, b) = win.split_at(win.len() / 2);
        let (ea, eb): (Estimate, Estimate) = (block_average(a, blocks), block_average(b, blocks));
        let mean = 0.5 * (ea.mean + eb.mean);
        let drift = (eb.mean - ea.mean) / mean;
        let err = (ea.err.powi(2) + eb.err.powi(2)).sqrt() / mean;
        Ok(Self {
            theta_first_half: ea.mean,
            theta_second_half: eb.mean,
            relative_drift: drift,
            relative_drift_err: err,
            steady: drift.abs() <= STEADY_SIGMAS * err,
        })
    }
}

/// The record of a finished run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunRecord {
    pub label: String,
    pub hash: String,
    pub overrides: Vec<String>,
    pub steady: SteadyCheck,
    /// CPU seconds of the thread that ran it, in the session that finished it (the
    /// summary's `cpu_time_s` is the whole process's, which counts the runs beside it).
    pub cpu_time_s: f64,
    /// The run's `summary.json` (block averages with errors, inputs, timing, provenance).
    pub summary: serde_json::Value,
}

impl RunRecord {
    /// Read `dir/run.json`; `None` when the run has not finished (no record, or one that does
    /// not parse: a record is renamed into place whole, so that means it is not one).
    pub fn read(dir: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(dir.join(RECORD_FILE)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Write `dir/run.json` atomically: a temporary file in the same folder, then a rename.
    pub fn write(&self, dir: &Path) -> Result<PathBuf, WriteError> {
        let path = dir.join(RECORD_FILE);
        let tmp = dir.join(format!("{RECORD_FILE}.tmp"));
        let text = serde_json::to_string_pretty(self).unwrap_or_default();
        write_file(&tmp, text)?;
        std::fs::rename(&tmp, &path).map_err(|reason| WriteError {
            path: path.clone(),
            reason,
        })?;
        Ok(path)
    }
}

/// CPU time (user + system) of the calling thread, from /proc/thread-self/stat (Linux;
/// 0 elsewhere: the record then understates, never invents, the cost).
pub fn thread_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/thread-self/stat") else {
        return 0.0;
    };
    // utime and stime are fields 14 and 15, counted after the parenthesised name.
    let f: Vec<&str> = stat
        .rsplit_once(')')
        .map_or("", |(_, r)| r)
        .split_whitespace()
        .collect();
    let ticks = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // USER_HZ is 100 on every Linux ABI granflow targets.
    (ticks(11) + ticks(12)) / 100.0
}
