//! The measured state points of a jamming sweep, one row per finished run, from the runs'
//! records (`runs/<hash>/run.json`): the steady-flow table `flow.csv` and the oscillatory
//! table `moduli.csv`, each after `#` provenance lines. The analysis reads these tables, so
//! it needs neither the sweep file nor the runs.

use crate::dem::case::{DemCase, NormalModel, ShearSpec};
use crate::sweep::RunRecord;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One steady-shear run: S = −P_xy, P = tr P/D and the kinetic temperature T = Θ (the
/// translational granular temperature), each a time average over the steady window with
/// its block-average error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlowRow {
    pub phi: f64,
    pub rate: f64,
    pub shear_stress: f64,
    pub shear_stress_err: f64,
    pub pressure: f64,
    pub pressure_err: f64,
    pub temperature: f64,
    pub temperature_err: f64,
    pub z: f64,
    /// Θ drift between the window's halves within 2σ (`sweep::SteadyCheck`).
    pub steady: bool,
    /// `up` / `down` in a hysteresis loop, else empty.
    pub branch: String,
    /// The case's `seed` (its packing); tables written before the column existed read 0.
    #[serde(default)]
    pub seed: u64,
    pub mu: f64,
    /// Exponent Δ of the normal force k δ^Δ (1 linear, 3/2 Hertz).
    pub delta: f64,
    pub dimension: usize,
    pub n: usize,
    pub cpu_time_s: f64,
}

/// One oscillatory run: G′, G″ (whole cycles of the window) and the mean S, P, T.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModuliRow {
    pub phi: f64,
    pub amplitude: f64,
    pub omega: f64,
    pub g_storage: f64,
    pub g_storage_err: f64,
    pub g_loss: f64,
    pub g_loss_err: f64,
    pub cycles: usize,
    pub pressure: f64,
    pub pressure_err: f64,
    /// The case's `seed` (its packing); tables written before the column existed read 0.
    #[serde(default)]
    pub seed: u64,
    pub mu: f64,
    pub delta: f64,
    pub dimension: usize,
    pub n: usize,
    pub cpu_time_s: f64,
}

/// The distinct values, in increasing order (the φ, γ0 or ω of a table).
pub fn distinct(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// A panel with logarithmic axes, the shape of every jamming figure but the loops.
pub fn log_panel(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: Vec<crate::io::plot::Series>,
) -> crate::io::plot::Panel {
    crate::io::plot::Panel {
        title: title.to_owned(),
        x_label: x_label.to_owned(),
        y_label: y_label.to_owned(),
        series,
        log_x: true,
        log_y: true,
        window: None,
    }
}

fn num(s: &serde_json::Value, key: &str) -> Option<f64> {
    s.get(key).and_then(serde_json::Value::as_f64)
}

fn delta_of(case: &DemCase) -> f64 {
    match case.contact.normal {
        NormalModel::Linear => 1.0,
        NormalModel::Hertz => 1.5,
    }
}

/// The flow row of a steady run's record; `None` for a record without averages.
pub fn flow_row(case: &DemCase, rec: &RunRecord) -> Option<FlowRow> {
    let ShearSpec::Steady { rate } = case.shear else {
        return None;
    };
    let s = &rec.summary;
    let branch = rec.label.rsplit_once(' ').map_or("", |(_, b)| b);
    Some(FlowRow {
        phi: case.particles.phi,
        rate,
        shear_stress: num(s, "shear_stress")?,
        shear_stress_err: num(s, "shear_stress_err")?,
        pressure: num(s, "p")?,
        pressure_err: num(s, "p_err")?,
        temperature: num(s, "theta")?,
        temperature_err: num(s, "theta_err")?,
        z: num(s, "z")?,
        steady: rec.steady.steady,
        branch: if matches!(branch, "up" | "down") {
            branch.to_owned()
        } else {
            String::new()
        },
        seed: case.seed,
        mu: case.contact.mu,
        delta: delta_of(case),
        dimension: case.dimension,
        n: case.particles.n,
        cpu_time_s: rec.cpu_time_s,
    })
}

/// The moduli row of an oscillatory run's record.
pub fn moduli_row(case: &DemCase, rec: &RunRecord) -> Option<ModuliRow> {
    let ShearSpec::Oscillatory { amplitude, omega } = case.shear else {
        return None;
    };
    let s = &rec.summary;
    Some(ModuliRow {
        phi: case.particles.phi,
        amplitude,
        omega,
        g_storage: num(s, "g_storage")?,
        g_storage_err: num(s, "g_storage_err")?,
        g_loss: num(s, "g_loss")?,
        g_loss_err: num(s, "g_loss_err")?,
        cycles: s.get("cycles_averaged")?.as_u64()? as usize,
        pressure: num(s, "p")?,
        pressure_err: num(s, "p_err")?,
        seed: case.seed,
        mu: case.contact.mu,
        delta: delta_of(case),
        dimension: case.dimension,
        n: case.particles.n,
        cpu_time_s: rec.cpu_time_s,
    })
}

/// Write rows as CSV after `#` lines (`header`: provenance, one line each); the columns
/// are the rows' fields (numbers, booleans and strings without commas).
pub fn write_csv<T: Serialize>(path: &Path, header: &[String], rows: &[T]) -> anyhow::Result<()> {
    let mut text: String = header.iter().map(|h| format!("# {h}\n")).collect();
    let objects: Vec<serde_json::Map<String, serde_json::Value>> = rows
        .iter()
        .filter_map(|r| match serde_json::to_value(r) {
            Ok(serde_json::Value::Object(m)) => Some(m),
            _ => None,
        })
        .collect();
    if let Some(first) = objects.first() {
        let keys: Vec<&String> = first.keys().collect();
        text += &keys
            .iter()
            .map(|k| k.as_str())
            .collect::<Vec<_>>()
            .join(",");
        text.push('\n');
        for o in &objects {
            let cells: Vec<String> = keys
                .iter()
                .map(|k| match &o[k.as_str()] {
                    serde_json::Value::String(s) => s.clone(),
                    v => v.to_string(),
                })
                .collect();
            text += &cells.join(",");
            text.push('\n');
        }
    }
    Ok(crate::io::paths::write_file(path, text)?)
}

/// Read rows written by [`write_csv`] (the `#` lines skipped).
pub fn read_csv<T: serde::de::DeserializeOwned>(path: &Path) -> anyhow::Result<Vec<T>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let Some(head) = lines.next() else {
        return Ok(Vec::new());
    };
    let keys: Vec<&str> = head.split(',').collect();
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != keys.len() {
            anyhow::bail!(
                "{}: row {}: {} columns, the header has {}",
                path.display(),
                k + 1,
                cells.len(),
                keys.len()
            );
        }
        let obj: serde_json::Map<String, serde_json::Value> = keys
            .iter()
            .zip(cells)
            .map(|(key, c)| {
                let v = match c {
                    "true" => serde_json::Value::Bool(true),
                    "false" => serde_json::Value::Bool(false),
                    _ => serde_json::from_str::<serde_json::Number>(c)
                        .map_or_else(|_| serde_json::Value::String(c.to_owned()), Into::into),
                };
                ((*key).to_owned(), v)
            })
            .collect();
        rows.push(
            serde_json::from_value(serde_json::Value::Object(obj))
                .map_err(|e| anyhow::anyhow!("{}: row {}: {e}", path.display(), k + 1))?,
        );
    }
    Ok(rows)
}
