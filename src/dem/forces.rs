//! The pair-force loop: each listed pair is computed once; rows are split into as many chunks
//! as rayon has threads, each chunk accumulating into its own force buffers, which are then
//! summed in chunk order. The result is therefore bit-for-bit reproducible for a given thread
//! count (and, with one thread, identical to a plain serial loop).

use super::cell::PARTICLES_PER_TASK;
use super::contact::{ContactLaw, PairState};
use super::lees_edwards::LeesEdwardsBox;
use super::neighbour::{NeighbourError, NeighbourList};
use super::particles::Particles;
use super::spin::Spin;
use nalgebra::SVector;
use rayon::prelude::*;
use std::ops::Range;

/// Sums over contacts from one force evaluation (filled only when measuring).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactSums {
    /// Σ_pairs (x_i − x_j) ⊗ f_ij, row-major 3×3 (the D×D block is used).
    pub virial: [f64; 9],
    /// Σ c v_n²: power taken by the normal dashpots.
    pub normal_viscous: f64,
    /// Elastic energy in all springs.
    pub elastic: f64,
    /// Number of overlapping pairs.
    pub contacts: usize,
}

impl ContactSums {
    fn add(&mut self, o: &ContactSums) {
        for k in 0..9 {
            self.virial[k] += o.virial[k];
        }
        self.normal_viscous += o.normal_viscous;
        self.elastic += o.elastic;
        self.contacts += o.contacts;
    }
}

#[derive(Clone, Debug)]
struct Chunk<const D: usize> {
    rows: Range<usize>,
    /// Global index of the chunk's first pair.
    offset: usize,
    hist: Vec<SVector<f64, D>>,
    f: Vec<SVector<f64, D>>,
    t: Vec<Spin>,
    sums: ContactSums,
}

/// Contact law, neighbour list and tangential-spring history of all pairs.
#[derive(Clone, Debug)]
pub struct ForceField<const D: usize> {
    pub law: ContactLaw,
    pub nlist: NeighbourList<D>,
    chunks: Vec<Chunk<D>>,
    scratch: Vec<SVector<f64, D>>,
    carried: Vec<SVector<f64, D>>,
}

impl<const D: usize> ForceField<D> {
    /// A force field for `n` particles with list skin `skin`, one chunk per rayon thread.
    pub fn new(law: ContactLaw, skin: f64, n: usize) -> Self {
        let nchunks = rayon::current_num_threads().max(1);
        let chunks = (0..nchunks)
            .map(|_| Chunk {
                rows: 0..0,
                offset: 0,
                hist: Vec::new(),
                f: vec![SVector::zeros(); n],
                t: vec![Spin::zeros(); n],
                sums: ContactSums::default(),
            })
            .collect();
        Self {
            law,
            nlist: NeighbourList::new(skin),
            chunks,
            scratch: Vec::new(),
            carried: Vec::new(),
        }
    }

    /// The tangential history along the current list (global pair order).
    pub fn history(&self) -> Vec<SVector<f64, D>> {
        let mut h = Vec::with_capacity(self.nlist.pairs());
        for c in &self.chunks {
            h.extend_from_slice(&c.hist);
        }
        h
    }

    /// Rebuild the list if the skin may be used up, carrying the history over.
    pub fn update_list(
        &mut self,
        p: &Particles<D>,
        bx: &LeesEdwardsBox<D>,
    ) -> Result<bool, NeighbourError> {
        if !self.nlist.needs_rebuild(&p.x, bx, p.max_radius()) {
            return Ok(false);
        }
        self.scratch.clear();
        for c in &self.chunks {
            self.scratch.extend_from_slice(&c.hist);
        }
        self.nlist.build(&p.x, &p.radius, bx)?;
        let mut carried = std::mem::take(&mut self.carried);
        self.nlist
            .carry(&self.scratch, &mut carried, SVector::zeros());
        self.distribute(&carried);
        self.carried = carried;
        Ok(true)
    }

    /// Install a list and history (checkpoint restart).
    pub fn restore_history(&mut self, hist: &[SVector<f64, D>]) {
        self.distribute(hist);
    }

    /// Split the rows into chunks of about equal pair counts and hand each its history.
    fn distribute(&mut self, hist: &[SVector<f64, D>]) {
        let start = &self.nlist.start;
        let n = start.len() - 1;
        let npairs = self.nlist.j.len();
        let nchunks = self.chunks.len();
        let mut row = 0;
        for (c, chunk) in self.chunks.iter_mut().enumerate() {
            let target = npairs * (c + 1) / nchunks;
            let first = row;
            while row < n && (start[row + 1] <= target || c + 1 == nchunks) {
                row += 1;
            }
            chunk.rows = first..row;
            chunk.offset = start[first];
            chunk.hist.clear();
            chunk
                .hist
                .extend_from_slice(&hist[start[first]..start[row]]);
        }
    }

    /// Evaluate forces and torques into `p.f`, `p.t`; with `measure`, also the contact sums.
    /// With `kick = Some(h)` the closing half kick v += h f/m, ω += h T/I of velocity Verlet is
    /// applied in the same pass.
    pub fn compute(
        &mut self,
        p: &mut Particles<D>,
        bx: &LeesEdwardsBox<D>,
        measure: bool,
        kick: Option<f64>,
    ) -> ContactSums {
        let inputs = PairInputs {
            law: self.law,
            start: &self.nlist.start,
            nbr: &self.nlist.j,
            x: &p.x,
            v: &p.v,
            w: &p.w,
            radius: &p.radius,
            mass: &p.mass,
            bx,
            measure,
        };
        let wide = wide_vectors();
        self.chunks.par_iter_mut().for_each(|c| {
            if wide {
                // SAFETY: `wide_vectors` checked at run time that the CPU has AVX2 and FMA.
                #[cfg(target_arch = "x86_64")]
                unsafe {
                    chunk_pairs_avx2(c, &inputs)
                }
            } else {
                chunk_pairs(c, &inputs)
            }
        });
        let chunks = &self.chunks;
        let (inv_mass, inv_inertia) = (&p.inv_mass, &p.inv_inertia);
        p.f.par_iter_mut()
            .zip(p.t.par_iter_mut())
            .zip(p.v.par_iter_mut())
            .zip(p.w.par_iter_mut())
            .enumerate()
            .with_min_len(PARTICLES_PER_TASK)
            .for_each(|(i, (((f, t), v), w))| {
                let mut fs = SVector::<f64, D>::zeros();
                let mut ts = Spin::zeros();
                for c in chunks.iter().filter(|c| c.rows.start <= i) {
                    fs += c.f[i];
                    ts += c.t[i];
                }
                *f = fs;
                *t = ts;
                if let Some(h) = kick {
                    *v += fs * (h * inv_mass[i]);
                    *w += ts * (h * inv_inertia[i]);
                }
            });
        let mut total = ContactSums::default();
        for c in chunks {
            total.add(&c.sums);
        }
        total
    }
}

/// What the pair pass reads: the contact law, the list and the particle arrays.
struct PairInputs<'a, const D: usize> {
    law: ContactLaw,
    start: &'a [usize],
    nbr: &'a [u32],
    x: &'a [SVector<f64, D>],
    v: &'a [SVector<f64, D>],
    w: &'a [Spin],
    radius: &'a [f64],
    mass: &'a [f64],
    bx: &'a LeesEdwardsBox<D>,
    measure: bool,
}

/// True when the CPU can run [`chunk_pairs_avx2`].
fn wide_vectors() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`chunk_pairs`] compiled for AVX2 (the default x86-64 target is SSE2 only): the
/// three-operand encodings and 16 vector registers remove most register copies and spills
/// of the contact law. Rust never fuses a multiply and an add on its own, so the result is
/// bit-for-bit that of the SSE2 build.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn chunk_pairs_avx2<const D: usize>(c: &mut Chunk<D>, inp: &PairInputs<'_, D>) {
    chunk_pairs(c, inp)
}

/// Forces, torques and contact sums of the rows of one chunk into its own buffers.
#[inline(always)]
fn chunk_pairs<const D: usize>(c: &mut Chunk<D>, inp: &PairInputs<'_, D>) {
    let PairInputs {
        law,
        start,
        nbr,
        x,
        v,
        w,
        radius,
        mass,
        bx,
        measure,
    } = *inp;
    let lo = c.rows.start;
    c.f[lo..].fill(SVector::zeros());
    c.t[lo..].fill(Spin::zeros());
    let mut sums = ContactSums::default();
    for i in c.rows.clone() {
        let (xi, vi, wi, ri, mi) = (x[i], v[i], w[i], radius[i], mass[i]);
        let mut fi = SVector::<f64, D>::zeros();
        let mut ti = Spin::zeros();
        let row = start[i]..start[i + 1];
        let hist = &mut c.hist[row.start - c.offset..row.end - c.offset];
        for (&jj, s) in nbr[row].iter().zip(hist.iter_mut()) {
            let j = jj as usize;
            let (del, ny) = bx.min_image(xi - x[j]);
            let rsq = del.norm_squared();
            let radsum = ri + radius[j];
            if rsq >= radsum * radsum {
                *s = SVector::zeros();
                continue;
            }
            let mut vr = vi - v[j];
            vr[0] -= bx.image_velocity(ny);
            let rj = radius[j];
            let mj = mass[j];
            let pair = PairState {
                del,
                rsq,
                radsum,
                vr,
                wsum: wi * ri + w[j] * rj,
                m_eff: mi * mj / (mi + mj),
            };
            let out = law.force(&pair, s);
            fi += out.f;
            c.f[j] -= out.f;
            ti -= out.n_cross_ft * ri;
            c.t[j] -= out.n_cross_ft * rj;
            if measure {
                for a in 0..D {
                    for b in 0..D {
                        sums.virial[3 * a + b] += del[a] * out.f[b];
                    }
                }
                sums.normal_viscous += out.normal_viscous;
                sums.elastic += out.elastic;
                sums.contacts += 1;
            }
        }
        c.f[i] += fi;
        c.t[i] += ti;
    }
    c.sums = sums;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::contact::{HistoryRotation, NormalDamping, NormalLaw};
    use crate::dem::rng::Rng;
    use nalgebra::Vector3;

    #[test]
    fn wide_pair_pass_is_bit_identical() {
        // Reference: the same pass compiled for the default target. The AVX2 build may change
        // only the instructions, never the rounding (no contraction into FMA), so every force,
        // torque, spring and sum must agree to the bit, for a sheared frictional packing with
        // overlaps, sliding and sticking contacts and Lees–Edwards images.
        if !wide_vectors() {
            return;
        }
        let mut rng = Rng::new(11);
        let n = 400;
        let mut bx = LeesEdwardsBox::new(Vector3::new(6.0, 6.0, 6.0));
        bx.offset = 1.7;
        bx.rate = 1.0;
        let x = (0..n)
            .map(|_| Vector3::from_fn(|k, _| rng.uniform() * bx.l[k]))
            .collect();
        let mut p = Particles::new(x, vec![0.5; n], 1.9);
        for i in 0..n {
            p.v[i] = Vector3::from_fn(|_, _| rng.normal());
            p.w[i] = Vector3::from_fn(|_, _| rng.normal());
        }
        let law = ContactLaw {
            normal: NormalLaw::Linear { k_n: 2e5 },
            damping: NormalDamping::PerMass { gamma_n: 50.0 },
            k_t: 2e5 * 2.0 / 7.0,
            gamma_t_ratio: 0.5,
            mu: 0.5,
            rotation: HistoryRotation::Project,
            dt: 2e-4,
        };
        let mut ff = ForceField::<3>::new(law, 0.3, n);
        ff.update_list(&p, &bx).unwrap();
        let inp = PairInputs {
            law,
            start: &ff.nlist.start,
            nbr: &ff.nlist.j,
            x: &p.x,
            v: &p.v,
            w: &p.w,
            radius: &p.radius,
            mass: &p.mass,
            bx: &bx,
            measure: true,
        };
        let mut narrow = ff.chunks[0].clone();
        let mut wide = ff.chunks[0].clone();
        // Three passes, so that the springs carried between steps are compared too.
        for _ in 0..3 {
            chunk_pairs(&mut narrow, &inp);
            // SAFETY: wide_vectors() above checked AVX2 and FMA.
            unsafe { chunk_pairs_avx2(&mut wide, &inp) };
        }
        assert!(narrow.sums.contacts > 0);
        let bits = |c: &Chunk<3>| -> Vec<u64> {
            let mut b: Vec<u64> = c.sums.virial.iter().map(|v| v.to_bits()).collect();
            b.push(c.sums.normal_viscous.to_bits());
            b.push(c.sums.elastic.to_bits());
            for v in c.f.iter().chain(&c.hist).chain(&c.t) {
                b.extend(v.iter().map(|a| a.to_bits()));
            }
            b
        };
        assert_eq!(bits(&narrow), bits(&wide));
    }
}
