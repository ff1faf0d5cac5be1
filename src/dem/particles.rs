//! Particle storage, structure of arrays: one flat array per field, indexed by particle.

use super::spin::{inertia_factor, particle_volume, Spin};
use nalgebra::SVector;

/// Positions, velocities, spins, forces and the per-particle constants of a packing.
#[derive(Clone, Debug)]
pub struct Particles<const D: usize> {
    /// Positions, kept inside the primary box.
    pub x: Vec<SVector<f64, D>>,
    /// Lab-frame velocities (streaming + peculiar).
    pub v: Vec<SVector<f64, D>>,
    /// Angular velocities (2D: z component only).
    pub w: Vec<Spin>,
    /// Forces from the last force evaluation.
    pub f: Vec<SVector<f64, D>>,
    /// Torques from the last force evaluation.
    pub t: Vec<Spin>,
    /// Contact radii.
    pub radius: Vec<f64>,
    /// Masses.
    pub mass: Vec<f64>,
    /// 1 / mass.
    pub inv_mass: Vec<f64>,
    /// 1 / moment of inertia.
    pub inv_inertia: Vec<f64>,
}

impl<const D: usize> Particles<D> {
    /// Particles at rest with the given positions, radii and material density ρ_s
    /// (mass per volume in 3D, per area in 2D).
    pub fn new(x: Vec<SVector<f64, D>>, radius: Vec<f64>, density: f64) -> Self {
        let n = x.len();
        let mass: Vec<f64> = radius
            .iter()
            .map(|&r| density * particle_volume(D, r))
            .collect();
        let inv_inertia = mass
            .iter()
            .zip(&radius)
            .map(|(&m, &r)| 1.0 / (inertia_factor(D) * m * r * r))
            .collect();
        Self {
            x,
            v: vec![SVector::zeros(); n],
            w: vec![Spin::zeros(); n],
            f: vec![SVector::zeros(); n],
            t: vec![Spin::zeros(); n],
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            mass,
            inv_inertia,
            radius,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Total momentum Σ m v.
    pub fn momentum(&self) -> SVector<f64, D> {
        self.v
            .iter()
            .zip(&self.mass)
            .fold(SVector::zeros(), |acc, (v, &m)| acc + v * m)
    }

    /// Translational plus rotational kinetic energy (lab frame).
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.mass[i] * self.v[i].norm_squared()
                + 0.5 * self.w[i].norm_squared() / self.inv_inertia[i];
        }
        e
    }

    /// Largest radius.
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    /// Mean diameter (number average).
    pub fn mean_diameter(&self) -> f64 {
        2.0 * self.radius.iter().sum::<f64>() / self.len() as f64
    }

    /// Σ particle volumes (areas in 2D).
    pub fn solid_volume(&self) -> f64 {
        self.radius.iter().map(|&r| particle_volume(D, r)).sum()
    }
}
