//! Jamming sweep files: grids of DEM shear-cell runs from one base case, TOML → validated
//! [`SweepPoint`]s for the shared sweep runner (`crate::sweep`). Every error names the sweep
//! file, the key and what is allowed.
//!
//! Every file has the keys of [`Common`]: the base case, the φ list, optionally several
//! packings (`seeds`) and `[set]` overrides of the base case. Steady flow (`granflow jamming
//! flow`, and `jamming hysteresis`, which chains the same grid up and down in rate) adds
//! [`FlowGrid`]:
//! ```toml
//! base = "../../cases/dem/jamming-flow-2d.toml"  # relative to this file
//! phi = [0.82, 0.84, 0.86]          # particles.phi
//! seeds = [15, 16, 17]              # packings: the base case's `seed` (optional)
//! rate = [1e-4, 1e-3, 1e-2]         # shear.rate
//! strain = 5.0                      # run.duration = strain / rate
//! transient_strain = 2.0            # run.transient = transient_strain / rate
//! samples = 200                     # samples per run (run.sample_every from it)
//! [set]                             # overrides of the base case for every run (optional)
//! particles.n = 256
//! ```
//! Oscillatory shear (`granflow jamming oscillate`) adds [`OscillationGrid`]: `amplitude`,
//! `omega` lists, `cycles` (run length in periods), `transient_cycles` (discarded, whole
//! periods) and `samples_per_cycle`.

use crate::dem::case::DemCase;
use crate::input::{apply_overrides, check_range, from_table, read_toml, InputError};
use crate::sweep::{overrides_of, SweepPoint};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The keys every jamming sweep file has.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Common {
    /// Base DEM case, relative to the sweep file.
    pub base: PathBuf,
    /// Runs at once (0: one per core).
    #[serde(default)]
    pub threads: usize,
    pub phi: Vec<f64>,
    /// Packings: every grid point is run once per seed (the base case's `seed`, which makes
    /// the initial packing); empty: the base case's seed alone.
    #[serde(default)]
    pub seeds: Vec<u64>,
    #[serde(default)]
    pub set: toml::Table,
}

/// The keys of [`Common`], taken out of the file's table before the grid's keys are read.
const COMMON_KEYS: [&str; 5] = ["base", "threads", "phi", "seeds", "set"];

/// A steady-shear grid φ × γ̇.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowGrid {
    pub rate: Vec<f64>,
    pub strain: f64,
    pub transient_strain: f64,
    #[serde(default = "default_samples")]
    pub samples: u64,
}

/// An oscillatory grid φ × γ0 × ω.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OscillationGrid {
    pub amplitude: Vec<f64>,
    pub omega: Vec<f64>,
    pub cycles: u32,
    pub transient_cycles: u32,
    #[serde(default = "default_samples_per_cycle")]
    pub samples_per_cycle: u64,
}

fn default_samples() -> u64 {
    200
}
fn default_samples_per_cycle() -> u64 {
    64
}

/// A loaded sweep: its points and the base case they vary.
#[derive(Clone, Debug)]
pub struct Grid {
    pub path: PathBuf,
    pub base: DemCase,
    pub threads: usize,
    pub points: Vec<SweepPoint>,
}

/// Fewest samples a run may average: the block error bars need blocks of several samples.
const MIN_SAMPLES: u64 = 16;

fn range(path: &Path, key: &str, value: impl ToString, allowed: &str) -> InputError {
    InputError::Range {
        path: path.to_owned(),
        key: key.to_owned(),
        value: value.to_string(),
        allowed: allowed.to_owned(),
    }
}

fn nonempty(path: &Path, key: &str, v: &[f64]) -> Result<(), InputError> {
    if v.is_empty() {
        return Err(range(
            path,
            key,
            "[]",
            "empty list: give at least one value",
        ));
    }
    for (k, &x) in v.iter().enumerate() {
        check_range(
            path,
            &format!("{key}[{k}]"),
            x,
            0.0,
            true,
            f64::INFINITY,
            true,
        )?;
    }
    Ok(())
}

/// The sweep file (with `--set` overrides `sets` of its keys) as its [`Common`] keys and
/// its grid's keys `G`; each part refuses keys it does not know.
fn read_file<G: DeserializeOwned>(path: &Path, sets: &[String]) -> Result<(Common, G), InputError> {
    let mut table: toml::Table = read_toml(path)?;
    apply_overrides(path, &mut table, sets)?;
    let mut common = toml::Table::new();
    for key in COMMON_KEYS {
        if let Some(v) = table.remove(key) {
            common.insert(key.to_owned(), v);
        }
    }
    let c: Common = from_table(path, common)?;
    nonempty(path, "phi", &c.phi)?;
    Ok((c, from_table(path, table)?))
}

/// What every point of a grid shares: the base case's table with its `[shear]` replaced by
/// the grid's protocol (at its first point: a steady base can make an oscillatory grid and
/// back), the case it makes with the file's `[set]`, and those `[set]` overrides.
struct Base {
    path: PathBuf,
    table: toml::Table,
    case: DemCase,
    sets: Vec<String>,
    /// The packings: `None` for the base case's own seed.
    seeds: Vec<Option<u64>>,
}

impl Base {
    fn new(path: &Path, c: &Common, shear: toml::Table) -> Result<Self, InputError> {
        let dir = path.parent().unwrap_or(Path::new(""));
        let base_path = dir.join(&c.base);
        let mut table: toml::Table = read_toml(&base_path)?;
        table.insert("shear".into(), toml::Value::Table(shear));
        let sets = overrides_of(&c.set);
        let mut t = table.clone();
        apply_overrides(path, &mut t, &sets)?;
        let case: DemCase = from_table(&base_path, t)?;
        case.validate(&base_path)?;
        // A repeated seed is the same packing twice: one run, but two rows counted as
        // independent by the bootstrap over runs.
        for (k, s) in c.seeds.iter().enumerate() {
            if c.seeds[..k].contains(s) {
                return Err(InputError::Range {
                    path: path.to_owned(),
                    key: format!("seeds[{k}]"),
                    value: s.to_string(),
                    allowed: "each seed once (a repeated seed is the same packing)".to_owned(),
                });
            }
        }
        let seeds = if c.seeds.is_empty() {
            vec![None]
        } else {
            c.seeds.iter().copied().map(Some).collect()
        };
        Ok(Self {
            path: path.to_owned(),
            table,
            case,
            sets,
            seeds,
        })
    }

    /// The point of packing `seed` with the grid's overrides `over`; its label is `label`,
    /// then the seed when the file lists seeds, then `tag`. Without a seed override the
    /// point's hash is the one it had before `seeds` existed.
    fn point(
        &self,
        seed: Option<u64>,
        over: Vec<String>,
        label: &str,
        tag: &str,
    ) -> Result<SweepPoint, InputError> {
        let mut all = self.sets.clone();
        let mut label = label.to_owned();
        if let Some(s) = seed {
            all.push(format!("seed={s}"));
            label += &format!(" seed={s}");
        }
        all.extend(over);
        SweepPoint::new(&self.table, &self.path, label + tag, all)
    }

    fn grid(self, threads: usize, points: Vec<SweepPoint>) -> Grid {
        Grid {
            path: self.path,
            base: self.case,
            threads,
            points,
        }
    }
}

fn steady_shear(rate: f64) -> toml::Table {
    let mut t = toml::Table::new();
    t.insert("mode".into(), "steady".into());
    t.insert("rate".into(), rate.into());
    t
}

/// `run.*` overrides for a run of `duration` time units with `transient` discarded and about
/// `samples` samples, a checkpoint every fifth of the run (so that an interrupted sweep
/// resumes mid-run).
fn run_length(base: &DemCase, duration: f64, transient: f64, samples: u64) -> Vec<String> {
    let steps = (duration / base.run.dt).round().max(1.0) as u64;
    let every = (steps / samples).max(1);
    vec![
        format!("run.duration={duration:e}"),
        format!("run.transient={transient:e}"),
        format!("run.sample_every={every}"),
        format!("output.checkpoint_every={}", (steps / 5).max(every)),
        "output.vtk_every=0".to_owned(),
    ]
}

/// A flow or hysteresis file: its keys (rates in increasing order, duplicates dropped) and
/// its base.
fn flow_file(path: &Path, sets: &[String]) -> Result<(Common, FlowGrid, Base), InputError> {
    let (c, mut f): (Common, FlowGrid) = read_file(path, sets)?;
    nonempty(path, "rate", &f.rate)?;
    check_range(path, "strain", f.strain, 0.0, true, 1e6, false)?;
    check_range(
        path,
        "transient_strain",
        f.transient_strain,
        0.0,
        false,
        f.strain,
        true,
    )?;
    if f.samples < MIN_SAMPLES {
        return Err(range(
            path,
            "samples",
            f.samples,
            &format!("at least {MIN_SAMPLES}"),
        ));
    }
    f.rate.sort_by(f64::total_cmp);
    f.rate.dedup();
    let base = Base::new(path, &c, steady_shear(f.rate[0]))?;
    Ok((c, f, base))
}

/// The steady point at (φ, γ̇) of packing `seed`; `tag` ends its label.
fn flow_point(
    b: &Base,
    f: &FlowGrid,
    phi: f64,
    rate: f64,
    seed: Option<u64>,
    tag: &str,
) -> Result<SweepPoint, InputError> {
    let mut over = vec![
        format!("particles.phi={phi}"),
        "shear.mode=\"steady\"".to_owned(),
        format!("shear.rate={rate:e}"),
    ];
    over.extend(run_length(
        &b.case,
        f.strain / rate,
        f.transient_strain / rate,
        f.samples,
    ));
    b.point(seed, over, &format!("phi={phi} rate={rate:e}"), tag)
}

/// A steady-flow grid: every (φ, γ̇, packing), each run from its own fresh packing, in
/// decreasing γ̇. `sets` are `--set` overrides of the sweep file's keys.
pub fn load_flow(path: &Path, sets: &[String]) -> Result<Grid, InputError> {
    let (c, f, b) = flow_file(path, sets)?;
    // Fastest runs first (the cost of a run is ∝ 1/γ̇): a sweep stopped part-way has every φ
    // at the higher rates rather than a few φ at all rates.
    let mut points = Vec::new();
    for &rate in f.rate.iter().rev() {
        for &phi in &c.phi {
            for &seed in &b.seeds {
                points.push(flow_point(&b, &f, phi, rate, seed, "")?);
            }
        }
    }
    Ok(b.grid(c.threads, points))
}

/// A hysteresis loop per φ and packing: the rates in increasing order from a fresh packing
/// at the lowest, each run starting from the last one's final state, then back down to the
/// lowest ([`crate::sweep::chain`]). Labels end in ` up` or ` down`; the top rate is run
/// once.
pub fn load_hysteresis(path: &Path, sets: &[String]) -> Result<Grid, InputError> {
    let (c, f, b) = flow_file(path, sets)?;
    if f.rate.len() < 2 {
        return Err(range(
            path,
            "rate",
            format!("{:?}", f.rate),
            "a loop needs at least two rates",
        ));
    }
    let n = f.rate.len();
    let mut points = Vec::new();
    for &phi in &c.phi {
        for &seed in &b.seeds {
            let up = f.rate.iter().map(|&r| (r, " up"));
            let down = f.rate[..n - 1].iter().rev().map(|&r| (r, " down"));
            let mut prev: Option<SweepPoint> = None;
            for (rate, tag) in up.chain(down) {
                let mut p = flow_point(&b, &f, phi, rate, seed, tag)?;
                if let Some(q) = &prev {
                    p = p.following(q);
                }
                prev = Some(p.clone());
                points.push(p);
            }
        }
    }
    Ok(b.grid(c.threads, points))
}

/// An oscillatory grid: every (φ, γ0, ω, packing), whole periods, the first
/// `transient_cycles` discarded; in decreasing ω (the cost of a run is ∝ 1/ω).
pub fn load_oscillation(path: &Path, sets: &[String]) -> Result<Grid, InputError> {
    let (c, f): (Common, OscillationGrid) = read_file(path, sets)?;
    nonempty(path, "amplitude", &f.amplitude)?;
    nonempty(path, "omega", &f.omega)?;
    // G′, G″ are averaged over the measured periods and their errors come from the
    // period-to-period scatter: one measured period gives no error and no table row.
    if f.cycles < f.transient_cycles.saturating_add(2) {
        return Err(range(
            path,
            "cycles",
            f.cycles,
            &format!(
                "at least transient_cycles + 2 = {} (two measured periods)",
                u64::from(f.transient_cycles) + 2
            ),
        ));
    }
    if f.samples_per_cycle < MIN_SAMPLES {
        return Err(range(
            path,
            "samples_per_cycle",
            f.samples_per_cycle,
            &format!("at least {MIN_SAMPLES}"),
        ));
    }
    let mut shear = toml::Table::new();
    shear.insert("mode".into(), "oscillatory".into());
    shear.insert("amplitude".into(), f.amplitude[0].into());
    shear.insert("omega".into(), f.omega[0].into());
    let b = Base::new(path, &c, shear)?;
    let mut omegas = f.omega.clone();
    omegas.sort_by(|x, y| y.total_cmp(x));
    let mut points = Vec::new();
    for &omega in &omegas {
        let period = 2.0 * std::f64::consts::PI / omega;
        // Whole periods of whole steps, `samples_per_cycle` equally spaced samples in
        // each: dt is shortened to fit (never lengthened).
        let spc = f.samples_per_cycle;
        let every = (period / b.case.run.dt / spc as f64).ceil().max(1.0) as u64;
        let per = every * spc;
        let dt = period / per as f64;
        let steps = per * u64::from(f.cycles);
        for &phi in &c.phi {
            for &amplitude in &f.amplitude {
                let over = vec![
                    format!("particles.phi={phi}"),
                    "shear.mode=\"oscillatory\"".to_owned(),
                    format!("shear.amplitude={amplitude:e}"),
                    format!("shear.omega={omega:e}"),
                    format!("run.dt={dt:e}"),
                    format!("run.duration={:e}", period * f64::from(f.cycles)),
                    // Half a sample before the boundary, so the first kept sample is the
                    // first of a whole period whatever the rounding of t.
                    format!(
                        "run.transient={:e}",
                        period * f64::from(f.transient_cycles) - 0.5 * every as f64 * dt
                    ),
                    format!("run.sample_every={every}"),
                    format!("output.checkpoint_every={}", (steps / 5).max(every)),
                    "output.vtk_every=0".to_owned(),
                ];
                let label = format!("phi={phi} amplitude={amplitude:e} omega={omega:e}");
                for &seed in &b.seeds {
                    points.push(b.point(seed, over.clone(), &label, "")?);
                }
            }
        }
    }
    Ok(b.grid(c.threads, points))
}
