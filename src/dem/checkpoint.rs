//! Checkpoints: the complete state of a run (particles, forces, box and Lees–Edwards offset,
//! neighbour list with its rebuild reference, tangential history, samples so far), written as
//! JSON with shortest round-trip floats and read back with correctly rounded parsing
//! (serde_json `float_roundtrip`), so a restart continues bit-for-bit.

use super::cell::ShearCell;
use super::measure::{PairHistogram, Sample};
use super::neighbour::{BuildReference, ListState};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Serialized state.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The case that produced the state (as JSON), to refuse a restart with another case.
    pub case: serde_json::Value,
    pub dimension: usize,
    pub step: u64,
    pub strain: f64,
    pub l: Vec<f64>,
    pub offset: f64,
    pub rate: f64,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub w: Vec<f64>,
    pub f: Vec<f64>,
    pub t: Vec<f64>,
    pub radius: Vec<f64>,
    pub virial: [f64; 9],
    pub sums_scalars: [f64; 2],
    pub contacts: usize,
    pub list_start: Vec<usize>,
    pub list_j: Vec<u32>,
    pub sigma_ref: Vec<f64>,
    pub tilt_ref: f64,
    pub ly_ref: f64,
    pub rmax_ref: f64,
    pub builds: u64,
    /// Reference of the near-pair selection (forces.rs), so that a restart checks the list at
    /// the same steps; older checkpoints lack it and select at the first step.
    #[serde(default)]
    pub near_sigma: Vec<f64>,
    #[serde(default)]
    pub near_tilt: f64,
    #[serde(default)]
    pub near_ly: f64,
    #[serde(default)]
    pub near_rmax: f64,
    pub history: Vec<f64>,
    pub samples: Vec<Sample>,
    pub gr: PairHistogram,
    /// Shear steps, wall and CPU seconds of the run so far (across restarts), for the
    /// throughput in the summary.
    #[serde(default)]
    pub timing: Timing,
}

/// Accumulated cost of the shear stepping.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    pub steps: u64,
    pub wall_s: f64,
    pub cpu_s: f64,
}

/// A checkpoint whose arrays do not fit together: one line naming the file and the field.
#[derive(Debug, thiserror::Error)]
#[error("{}: not a usable checkpoint: field `{field}` {problem}", path.display())]
pub struct CheckpointError {
    pub path: std::path::PathBuf,
    pub field: &'static str,
    pub problem: String,
}

fn flat<const R: usize>(v: &[SVector<f64, R>]) -> Vec<f64> {
    v.iter().flat_map(|x| x.iter().cloned()).collect()
}

fn unflat<const R: usize>(v: &[f64]) -> Vec<SVector<f64, R>> {
    v.chunks_exact(R)
        .map(SVector::<f64, R>::from_column_slice)
        .collect()
}

impl Checkpoint {
    /// Capture a cell and the run's measurement state.
    pub fn capture<const D: usize>(
        case: serde_json::Value,
        cell: &ShearCell<D>,
        samples: &[Sample],
        gr: &PairHistogram,
        timing: Timing,
    ) -> Self {
        let nl = cell.forces.nlist.state();
        let near = cell.forces.near_reference();
        Self {
            case,
            dimension: D,
            step: cell.step,
            strain: cell.strain,
            l: cell.bx.l.iter().cloned().collect(),
            offset: cell.bx.offset,
            rate: cell.bx.rate,
            x: flat(&cell.p.x),
            v: flat(&cell.p.v),
            w: flat(&cell.p.w),
            f: flat(&cell.p.f),
            t: flat(&cell.p.t),
            radius: cell.p.radius.clone(),
            virial: cell.sums.virial,
            sums_scalars: [cell.sums.normal_viscous, cell.sums.elastic],
            contacts: cell.sums.contacts,
            sigma_ref: flat(&nl.sigma_ref),
            list_start: nl.start,
            list_j: nl.j,
            tilt_ref: nl.tilt_ref,
            ly_ref: nl.ly_ref,
            rmax_ref: nl.rmax_ref,
            builds: nl.builds,
            near_sigma: flat(&near.sigma),
            near_tilt: near.tilt,
            near_ly: near.ly,
            near_rmax: near.rmax,
            history: flat(&cell.forces.history()),
            samples: samples.to_vec(),
            gr: gr.clone(),
            timing,
        }
    }

    /// Check that every array has the length `n` particles in `D` dimensions need and that
    /// every index is in range, so that [`Checkpoint::restore`] and the steps after it cannot
    /// index out of bounds (a checkpoint edited or cut by hand, or written by another build).
    /// Values must be finite, radii positive and positions inside the box.
    pub fn check<const D: usize>(&self, path: &Path, n: usize) -> Result<(), CheckpointError> {
        let err = |field: &'static str, problem: String| CheckpointError {
            path: path.to_owned(),
            field,
            problem,
        };
        let len = |field: &'static str, v: &[f64], want: usize, what: &str| {
            if v.len() != want {
                return Err(err(
                    field,
                    format!("has {} numbers, expected {want} ({what})", v.len()),
                ));
            }
            match v.iter().position(|x| !x.is_finite()) {
                Some(k) => Err(err(field, format!("entry {k} is not finite"))),
                None => Ok(()),
            }
        };
        if self.dimension != D {
            return Err(err(
                "dimension",
                format!("is {}, the case has {D}", self.dimension),
            ));
        }
        let dn = format!("{n} particles × {D}");
        let spins = format!("{n} particles × 3");
        len("l", &self.l, D, "one edge per axis")?;
        if let Some(k) = self.l.iter().position(|&l| l <= 0.0) {
            return Err(err("l", format!("edge {k} is not positive")));
        }
        len("x", &self.x, n * D, &dn)?;
        len("v", &self.v, n * D, &dn)?;
        len("f", &self.f, n * D, &dn)?;
        len("w", &self.w, n * 3, &spins)?;
        len("t", &self.t, n * 3, &spins)?;
        len("radius", &self.radius, n, "one per particle")?;
        if let Some(k) = self.radius.iter().position(|&r| r <= 0.0) {
            return Err(err("radius", format!("entry {k} is not positive")));
        }
        for (k, xk) in self.x.iter().enumerate() {
            let edge = self.l[k % D];
            if !(0.0..=edge).contains(xk) {
                return Err(err(
                    "x",
                    format!("entry {k} = {xk} is outside the box [0, {edge}]"),
                ));
            }
        }
        for (field, v) in [
            ("offset", self.offset),
            ("rate", self.rate),
            ("strain", self.strain),
        ] {
            if !v.is_finite() {
                return Err(err(field, "is not finite".into()));
            }
        }
        let s = &self.list_start;
        if s.len() != n + 1 {
            return Err(err(
                "list_start",
                format!(
                    "has {} entries, expected {} (particles + 1)",
                    s.len(),
                    n + 1
                ),
            ));
        }
        if s[0] != 0 || s[n] != self.list_j.len() {
            return Err(err(
                "list_start",
                format!(
                    "runs from {} to {}, expected 0 to {} (the length of list_j)",
                    s[0],
                    s[n],
                    self.list_j.len()
                ),
            ));
        }
        for i in 0..n {
            if s[i + 1] < s[i] {
                return Err(err("list_start", format!("decreases at entry {}", i + 1)));
            }
            let row = &self.list_j[s[i]..s[i + 1]];
            // The half list holds, for each i, neighbours j > i in increasing order.
            if let Some(&j) = row.iter().find(|&&j| j as usize <= i || j as usize >= n) {
                return Err(err(
                    "list_j",
                    format!("row {i} holds {j}, outside ({i}, {n})"),
                ));
            }
            if row.windows(2).any(|w| w[0] >= w[1]) {
                return Err(err("list_j", format!("row {i} is not increasing")));
            }
        }
        len(
            "history",
            &self.history,
            self.list_j.len() * D,
            &format!("{} list pairs × {D}", self.list_j.len()),
        )?;
        // A reference is either recorded for every particle or not at all (rebuilt at once).
        for (field, v) in [
            ("sigma_ref", &self.sigma_ref),
            ("near_sigma", &self.near_sigma),
        ] {
            let want = if v.is_empty() { 0 } else { n * D };
            len(field, v, want, &dn)?;
        }
        for (field, v) in [
            ("tilt_ref", self.tilt_ref),
            ("ly_ref", self.ly_ref),
            ("rmax_ref", self.rmax_ref),
            ("near_tilt", self.near_tilt),
            ("near_ly", self.near_ly),
            ("near_rmax", self.near_rmax),
        ] {
            if !v.is_finite() {
                return Err(err(field, "is not finite".into()));
            }
        }
        Ok(())
    }

    /// Overwrite the dynamic state of `cell` (built from the same case) with this checkpoint.
    pub fn restore<const D: usize>(&self, cell: &mut ShearCell<D>) {
        cell.step = self.step;
        cell.strain = self.strain;
        cell.bx.l = SVector::<f64, D>::from_column_slice(&self.l);
        cell.bx.offset = self.offset;
        cell.bx.rate = self.rate;
        cell.p.x = unflat(&self.x);
        cell.p.v = unflat(&self.v);
        cell.p.w = unflat(&self.w);
        cell.p.f = unflat(&self.f);
        cell.p.t = unflat(&self.t);
        cell.p.radius.clone_from(&self.radius);
        cell.sums.virial = self.virial;
        cell.sums.normal_viscous = self.sums_scalars[0];
        cell.sums.elastic = self.sums_scalars[1];
        cell.sums.contacts = self.contacts;
        cell.forces.nlist.restore(ListState {
            start: self.list_start.clone(),
            j: self.list_j.clone(),
            sigma_ref: unflat(&self.sigma_ref),
            tilt_ref: self.tilt_ref,
            ly_ref: self.ly_ref,
            rmax_ref: self.rmax_ref,
            builds: self.builds,
        });
        cell.forces.restore_history(&unflat::<D>(&self.history));
        let near = BuildReference {
            sigma: unflat(&self.near_sigma),
            tilt: self.near_tilt,
            ly: self.near_ly,
            rmax: self.near_rmax,
        };
        cell.forces.restore_near(&cell.p, &cell.bx, near);
    }

    /// Write atomically (temporary file, then rename).
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let tmp = path.with_extension("tmp");
        let file = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        serde_json::to_writer(file, self)?;
        std::fs::rename(&tmp, path)?;
        Ok(())
    }

    /// Read a checkpoint file.
    pub fn read(path: &Path) -> anyhow::Result<Self> {
        let file = std::io::BufReader::new(
            std::fs::File::open(path)
                .map_err(|e| anyhow::anyhow!("{}: cannot read checkpoint: {e}", path.display()))?,
        );
        serde_json::from_reader(file)
            .map_err(|e| anyhow::anyhow!("{}: not a granflow DEM checkpoint: {e}", path.display()))
    }
}
