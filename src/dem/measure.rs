//! Instantaneous observables of the shear cell (spec dem.md, "What it measures").
//!
//! Sign convention: P is the pressure tensor (positive in compression),
//! P = (Σ m c ⊗ c + Σ_pairs r_ij ⊗ f_ij)/V with c the velocity relative to the streaming
//! profile and r_ij = x_i − x_j, f_ij the force on i from j; p = tr P / D, the shear stress is
//! τ = −P_xy, and the energy balance of homogeneous shear reads γ̇ τ = Γ in the steady state
//! (Γ the collisional dissipation per volume).

use super::cell::ShearCell;
use super::spin::{rotational_dof, Spin};
use serde::{Deserialize, Serialize};

/// One sample of the time series.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub t: f64,
    pub strain: f64,
    pub rate: f64,
    /// Box height (changes under the pressure servo).
    pub ly: f64,
    pub phi: f64,
    /// Total pressure tensor, row-major 3×3 (D×D block used).
    pub pressure_tensor: [f64; 9],
    /// Kinetic part of the pressure tensor.
    pub kinetic_tensor: [f64; 9],
    pub p: f64,
    pub shear_stress: f64,
    /// Translational temperature Θ = Σ m |c|² / (D Σ m).
    pub theta: f64,
    /// Rotational temperature Σ I |ω − Ω|² / (n_rot Σ m), Ω = −γ̇/2 e_z the flow's spin.
    pub theta_rot: f64,
    /// Power the contacts take from the particles' motion, per volume (−Σ F·v_contact / V);
    /// its mean minus the mean elastic-energy rate is the dissipation Γ.
    pub dissipation: f64,
    /// Part of it taken by the normal dashpots.
    pub dissipation_normal_viscous: f64,
    /// Elastic energy per volume stored in the springs.
    pub elastic: f64,
    /// Coordination number 2 N_c / N.
    pub z: f64,
    /// Coordination number without rattlers (removed iteratively; see [`min_contacts`]).
    pub z_no_rattlers: f64,
    pub rattler_fraction: f64,
}

/// Histogram of pair distances scaled by r_i + r_j, from the neighbour list (so it reaches
/// 1 + skin/d only).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PairHistogram {
    pub h_min: f64,
    pub dh: f64,
    pub counts: Vec<u64>,
    /// Pairs with 1 ≤ h < 1 + CONTACT_SHELL (just outside contact).
    pub near_contact: u64,
    /// Overlapping pairs (h < 1).
    pub overlapping: u64,
    /// Σ over samples of N² / (2V) (normalisation).
    pub norm: f64,
}

/// Width of the shell [1, 1 + w) over which the contact value g0 is averaged. Overlapping
/// pairs (h < 1) are pairs in collision or in enduring contact; the hard-sphere contact value
/// that kinetic theory uses is the density just outside, so g0 excludes them (they are
/// reported separately, as the overlap-inclusive value).
pub const CONTACT_SHELL: f64 = 0.02;

impl PairHistogram {
    /// Bins of width `dh` from `h_min` to `h_max`.
    pub fn new(h_min: f64, h_max: f64, dh: f64) -> Self {
        Self {
            h_min,
            dh,
            counts: vec![0; ((h_max - h_min) / dh).ceil() as usize],
            near_contact: 0,
            overlapping: 0,
            norm: 0.0,
        }
    }

    /// Ideal-gas pair count in the shell [h, h + dh) per unit `norm`, for mean diameter d.
    fn shell(dimension: usize, d: f64, h: f64, dh: f64) -> f64 {
        let (a, b) = (h * d, (h + dh) * d);
        if dimension == 3 {
            4.0 / 3.0 * std::f64::consts::PI * (b * b * b - a * a * a)
        } else {
            std::f64::consts::PI * (b * b - a * a)
        }
    }

    /// g(h) at the bin centres (for polydisperse packings this is the size-scaled g, with the
    /// ideal count taken at the mean diameter).
    pub fn g(&self, dimension: usize, d: f64) -> Vec<(f64, f64)> {
        self.counts
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                let h = self.h_min + k as f64 * self.dh;
                let ideal = self.norm * Self::shell(dimension, d, h, self.dh);
                (
                    h + 0.5 * self.dh,
                    if ideal > 0.0 { c as f64 / ideal } else { 0.0 },
                )
            })
            .collect()
    }

    /// Contact value g0: mean g over [1, 1 + CONTACT_SHELL), overlapping pairs excluded.
    pub fn g0(&self, dimension: usize, d: f64) -> f64 {
        let ideal = self.norm * Self::shell(dimension, d, 1.0, CONTACT_SHELL);
        self.near_contact as f64 / ideal
    }

    /// As [`PairHistogram::g0`] with the overlapping pairs counted in the shell.
    pub fn g0_with_overlaps(&self, dimension: usize, d: f64) -> f64 {
        let ideal = self.norm * Self::shell(dimension, d, 1.0, CONTACT_SHELL);
        (self.near_contact + self.overlapping) as f64 / ideal
    }
}

/// Scratch for the per-sample contact analysis (kept to avoid allocating each sample).
#[derive(Clone, Debug, Default)]
pub struct Measurer {
    contacts: Vec<(u32, u32)>,
    count: Vec<u32>,
    active: Vec<bool>,
    pub gr: PairHistogram,
}

impl Measurer {
    /// A measurer with g(h) bins of width 0.005 over [0.9, 1 + skin / d).
    pub fn new(skin_over_d: f64) -> Self {
        Self {
            gr: PairHistogram::new(0.9, 1.0 + skin_over_d, 0.005),
            ..Default::default()
        }
    }

    /// Sample the cell; the contact sums must come from the force evaluation of this step.
    pub fn sample<const D: usize>(&mut self, cell: &ShearCell<D>, with_gr: bool) -> Sample {
        let p = &cell.p;
        let bx = &cell.bx;
        let n = p.len();
        let vol = bx.volume();
        let mut kin = [0.0; 9];
        let mut msum = 0.0;
        let mut rot = 0.0;
        let omega_flow = Spin::new(0.0, 0.0, -0.5 * bx.rate);
        for i in 0..n {
            let mut c = p.v[i];
            c[0] -= bx.streaming(p.x[i][1]);
            for a in 0..D {
                for b in 0..D {
                    kin[3 * a + b] += p.mass[i] * c[a] * c[b];
                }
            }
            msum += p.mass[i];
            rot += (p.w[i] - omega_flow).norm_squared() / p.inv_inertia[i];
        }
        // Contact power Σ_pairs F·v_contact with the full-step velocities (leapfrog energy
        // accounting: the kinetic energy between half steps changes by F(t)·v(t) dt; the
        // half-step velocities the dashpots use would add Σ |F|² dt / 2m_eff, ≈ 9 % of Γ at
        // the reference point). Regrouped per particle with peculiar velocities c:
        // Σ_pairs F·v_c = Σ_i (f_i·c_i + t_i·ω_i) + γ̇ Σ_pairs F_x Δy (the image shift of the
        // streaming velocity across a pair is γ̇ Δy).
        let mut power = bx.rate * cell.sums.virial[3];
        for i in 0..n {
            let mut c = p.v[i];
            c[0] -= bx.streaming(p.x[i][1]);
            power += p.f[i].dot(&c) + p.t[i].dot(&p.w[i]);
        }
        let mut total = [0.0; 9];
        for k in 0..9 {
            kin[k] /= vol;
            total[k] = kin[k] + cell.sums.virial[k] / vol;
        }
        let tr: f64 = (0..D).map(|a| total[4 * a]).sum();
        let ktr: f64 = (0..D).map(|a| kin[4 * a]).sum();
        let (z, z_nr, rattlers) = self.coordination(cell, with_gr);
        Sample {
            t: cell.time(),
            strain: cell.strain,
            rate: bx.rate,
            ly: bx.l[1],
            phi: p.solid_volume() / vol,
            pressure_tensor: total,
            kinetic_tensor: kin,
            p: tr / D as f64,
            shear_stress: -total[1],
            theta: ktr * vol / (D as f64 * msum),
            theta_rot: rot / (rotational_dof(D) as f64 * msum),
            dissipation: -power / vol,
            dissipation_normal_viscous: cell.sums.normal_viscous / vol,
            elastic: cell.sums.elastic / vol,
            z,
            z_no_rattlers: z_nr,
            rattler_fraction: rattlers,
        }
    }

    /// Z, Z without rattlers, rattler fraction; optionally accumulate the pair histogram.
    fn coordination<const D: usize>(
        &mut self,
        cell: &ShearCell<D>,
        with_gr: bool,
    ) -> (f64, f64, f64) {
        let p = &cell.p;
        let nl = &cell.forces.nlist;
        let n = p.len();
        self.contacts.clear();
        let dh_inv = 1.0 / self.gr.dh;
        for i in 0..n {
            for &jj in &nl.j[nl.start[i]..nl.start[i + 1]] {
                let j = jj as usize;
                let r = cell.bx.min_image(p.x[i] - p.x[j]).0.norm();
                let h = r / (p.radius[i] + p.radius[j]);
                if h < 1.0 {
                    self.contacts.push((i as u32, jj));
                }
                if with_gr {
                    if h < 1.0 {
                        self.gr.overlapping += 1;
                    } else if h < 1.0 + CONTACT_SHELL {
                        self.gr.near_contact += 1;
                    }
                    let k = ((h - self.gr.h_min) * dh_inv).floor();
                    if k >= 0.0 && (k as usize) < self.gr.counts.len() {
                        self.gr.counts[k as usize] += 1;
                    }
                }
            }
        }
        if with_gr {
            self.gr.norm += (n * n) as f64 / (2.0 * cell.bx.volume());
        }
        let z = 2.0 * self.contacts.len() as f64 / n as f64;
        // Removing a rattler can destabilise its neighbours, so iterate to a fixed point.
        let need = min_contacts(D, cell.forces.law.mu);
        self.active.clear();
        self.active.resize(n, true);
        loop {
            self.count.clear();
            self.count.resize(n, 0);
            for &(i, j) in &self.contacts {
                let (i, j) = (i as usize, j as usize);
                if self.active[i] && self.active[j] {
                    self.count[i] += 1;
                    self.count[j] += 1;
                }
            }
            let mut changed = false;
            for i in 0..n {
                if self.active[i] && (self.count[i] as usize) < need {
                    self.active[i] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let n_active = self.active.iter().filter(|&&a| a).count();
        let c_active: u64 = self.count.iter().map(|&c| c as u64).sum();
        let z_nr = if n_active > 0 {
            c_active as f64 / n_active as f64
        } else {
            0.0
        };
        (z, z_nr, 1.0 - n_active as f64 / n as f64)
    }
}

/// Fewest contacts of a mechanically stable particle: D + 1 without friction, 2 with it
/// (Silbert et al., Phys. Rev. E 65, 031304 (2002) count particles with 0 or 1 contact as
/// rattlers in frictional packings).
pub fn min_contacts(dimension: usize, mu: f64) -> usize {
    if mu > 0.0 {
        2
    } else {
        dimension + 1
    }
}

/// Contacts per particle (for the VTK output).
pub fn contact_counts<const D: usize>(cell: &ShearCell<D>) -> Vec<u32> {
    let p = &cell.p;
    let nl = &cell.forces.nlist;
    let mut count = vec![0u32; p.len()];
    for i in 0..p.len() {
        for &jj in &nl.j[nl.start[i]..nl.start[i + 1]] {
            let j = jj as usize;
            let r2 = cell.bx.min_image(p.x[i] - p.x[j]).0.norm_squared();
            let rs = p.radius[i] + p.radius[j];
            if r2 < rs * rs {
                count[i] += 1;
                count[j] += 1;
            }
        }
    }
    count
}
