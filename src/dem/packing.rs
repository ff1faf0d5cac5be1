//! Seeded random packings up to jammed densities.
//!
//! Random sequential addition (RSA) at a low fraction φ₀ = min(φ, 0.25) (far below the RSA
//! limits 0.38 in 3D and 0.547 in 2D, so it never stalls), then the radii are grown
//! geometrically to the target φ while frictionless, strongly damped dynamics (no shear)
//! relaxes the overlaps, then a short relaxation at the final size. Masses are those of the
//! final radii throughout, so the contact law and the time step stay valid.

use super::cell::{Protocol, ShearCell, StepError};
use super::contact::{restitution_beta, ContactLaw, NormalDamping};
use super::forces::ForceField;
use super::lees_edwards::LeesEdwardsBox;
use super::neighbour::cell_grid;
use super::particles::Particles;
use super::rng::Rng;
use super::spin::Spin;
use nalgebra::SVector;

/// Restitution used while packing: strongly inelastic so kinetic energy leaves fast.
const PACKING_RESTITUTION: f64 = 0.1;
/// Fraction of the velocity removed each packing step (a drag with a 100-step decay time).
const PACKING_DRAG: f64 = 0.01;
/// Fraction reached by RSA before growing.
const RSA_FRACTION: f64 = 0.25;

/// Why a packing could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PackingError {
    #[error(transparent)]
    Step(#[from] StepError),
    /// Ctrl-C while packing: there is no sheared state yet, so no checkpoint.
    #[error("interrupted at packing step {step} of {of}: nothing to restart from")]
    Interrupted { step: u64, of: u64 },
}

/// What to pack.
#[derive(Clone, Debug)]
pub struct PackingParams {
    /// Final radii, one per particle.
    pub radius: Vec<f64>,
    /// Target solid fraction.
    pub phi: f64,
    /// Material density ρ_s.
    pub density: f64,
    /// Growth steps and relaxation steps.
    pub growth_steps: u64,
    pub relax_steps: u64,
    pub seed: u64,
    /// Neighbour skin.
    pub skin: f64,
}

/// Radii of a bidisperse (or, for ratio 1, monodisperse) mixture: round(f N) large particles of
/// diameter `ratio · d`, the rest of diameter d, in random order.
pub fn bidisperse_radii(
    n: usize,
    d: f64,
    ratio: f64,
    fraction_large: f64,
    rng: &mut Rng,
) -> Vec<f64> {
    let n_large = (fraction_large * n as f64).round() as usize;
    let mut r: Vec<f64> = (0..n)
        .map(|i| {
            if i < n_large {
                0.5 * d * ratio
            } else {
                0.5 * d
            }
        })
        .collect();
    for i in (1..n).rev() {
        let j = rng.index(i + 1);
        r.swap(i, j);
    }
    r
}

/// Cubic (square) box edge for the given solid volume and fraction.
pub fn box_edge(dimension: usize, solid_volume: f64, phi: f64) -> f64 {
    (solid_volume / phi).powf(1.0 / dimension as f64)
}

/// Pack at φ with the normal law of `law` (its friction and damping are replaced while packing).
/// Returns particles at rest (zero velocity and spin) and the box.
pub fn pack<const D: usize>(
    params: &PackingParams,
    law: &ContactLaw,
) -> Result<(Particles<D>, LeesEdwardsBox<D>), PackingError> {
    let n = params.radius.len();
    let mut rng = Rng::new(params.seed);
    let p0 = Particles::<D>::new(
        vec![SVector::zeros(); n],
        params.radius.clone(),
        params.density,
    );
    let edge = box_edge(D, p0.solid_volume(), params.phi);
    let bx = LeesEdwardsBox::new(SVector::<f64, D>::repeat(edge));
    let phi0 = params.phi.min(RSA_FRACTION);
    let s0 = (phi0 / params.phi).powf(1.0 / D as f64);
    let x = rsa::<D>(&params.radius, s0, &bx, &mut rng);

    let mut p = Particles::<D>::new(x, params.radius.clone(), params.density);
    for (r, &rf) in p.radius.iter_mut().zip(&params.radius) {
        *r = rf * s0;
    }
    let mut pack_law = *law;
    pack_law.mu = 0.0;
    pack_law.damping = NormalDamping::Restitution {
        beta: restitution_beta(PACKING_RESTITUTION),
    };
    let forces = ForceField::new(pack_law, params.skin, n);
    let mut cell = ShearCell::new(p, bx, forces, Protocol::Steady { rate: 0.0 }, None, law.dt)?;
    let g = params.growth_steps.max(1);
    for step in 0..g + params.relax_steps {
        if step < g {
            let s = s0.powf(1.0 - (step + 1) as f64 / g as f64);
            for (r, &rf) in cell.p.radius.iter_mut().zip(&params.radius) {
                *r = rf * s;
            }
        }
        cell.advance(false)?;
        if crate::interrupt::requested() {
            return Err(PackingError::Interrupted {
                step: step + 1,
                of: g + params.relax_steps,
            });
        }
        for v in cell.p.v.iter_mut() {
            *v *= 1.0 - PACKING_DRAG;
        }
        for w in cell.p.w.iter_mut() {
            *w *= 1.0 - PACKING_DRAG;
        }
    }
    let mut p = cell.p;
    p.radius.clone_from(&params.radius);
    for i in 0..n {
        p.v[i] = SVector::zeros();
        p.w[i] = Spin::zeros();
        p.f[i] = SVector::zeros();
        p.t[i] = Spin::zeros();
    }
    let mut bx = cell.bx;
    bx.offset = 0.0;
    Ok((p, bx))
}

/// Random sequential addition of spheres with radii `s · radius` (largest first), using a
/// coarse grid for the overlap test.
fn rsa<const D: usize>(
    radius: &[f64],
    s: f64,
    bx: &LeesEdwardsBox<D>,
    rng: &mut Rng,
) -> Vec<SVector<f64, D>> {
    let n = radius.len();
    let rmax = radius.iter().cloned().fold(0.0, f64::max) * s;
    let nc = cell_grid(&bx.l, 2.0 * rmax, n);
    let ncell: usize = nc.iter().product();
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); ncell];
    let cell_of = |x: &SVector<f64, D>| -> [isize; 3] {
        let mut c = [0isize; 3];
        for k in 0..D {
            c[k] = ((x[k] / bx.l[k] * nc[k] as f64) as isize).min(nc[k] as isize - 1);
        }
        c
    };
    let index = |c: [isize; 3]| -> usize {
        let mut id = 0;
        for k in (0..D).rev() {
            id = id * nc[k] + c[k].rem_euclid(nc[k] as isize) as usize;
        }
        id
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| radius[b].total_cmp(&radius[a]));
    let mut x = vec![SVector::<f64, D>::zeros(); n];
    for &i in &order {
        'attempt: loop {
            let mut xi = SVector::<f64, D>::zeros();
            for k in 0..D {
                xi[k] = rng.uniform() * bx.l[k];
            }
            let c = cell_of(&xi);
            let reach = [1isize, 1, if D == 3 { 1 } else { 0 }];
            for dz in -reach[2]..=reach[2] {
                for dy in -reach[1]..=reach[1] {
                    for dx in -reach[0]..=reach[0] {
                        let id = index([c[0] + dx, c[1] + dy, c[2] + dz]);
                        for &j in &grid[id] {
                            let d = bx.min_image(xi - x[j]).0;
                            let rs = s * (radius[i] + radius[j]);
                            if d.norm_squared() < rs * rs {
                                continue 'attempt;
                            }
                        }
                    }
                }
            }
            x[i] = xi;
            grid[index(c)].push(i);
            break;
        }
    }
    x
}
