//! Conservation laws of the integrator and the pair forces, and the Lees–Edwards bookkeeping
//! over a long sheared run.

use granflow::dem::cell::{Protocol, ShearCell};
use granflow::dem::contact::{
    linear_collision_time, ContactLaw, HistoryRotation, NormalDamping, NormalLaw,
};
use granflow::dem::forces::ForceField;
use granflow::dem::lees_edwards::LeesEdwardsBox;
use granflow::dem::measure::Measurer;
use granflow::dem::packing::{bidisperse_radii, pack, PackingParams};
use granflow::dem::particles::Particles;
use granflow::dem::rng::Rng;
use nalgebra::SVector;

const RHO: f64 = 6.0 / std::f64::consts::PI;
const K: f64 = 2.0e5;

fn law(mu: f64, gamma_n: f64, dt: f64) -> ContactLaw {
    ContactLaw {
        normal: NormalLaw::Linear { k_n: K },
        damping: NormalDamping::PerMass { gamma_n },
        k_t: 2.0 / 7.0 * K,
        gamma_t_ratio: 0.5,
        mu,
        rotation: HistoryRotation::Project,
        dt,
    }
}

/// A packing of `n` spheres (bidisperse 1:1.4 in 2D) at φ, with Gaussian velocities of
/// standard deviation `sd` per component.
fn gas<const D: usize>(
    n: usize,
    phi: f64,
    sd: f64,
    l: &ContactLaw,
) -> (Particles<D>, LeesEdwardsBox<D>) {
    let mut rng = Rng::new(11);
    let ratio = if D == 2 { 1.4 } else { 1.0 };
    let params = PackingParams {
        radius: bidisperse_radii(n, 1.0, ratio, 0.5, &mut rng),
        phi,
        density: RHO,
        growth_steps: 2000,
        relax_steps: 200,
        seed: 5,
        skin: 0.3,
    };
    let (mut p, bx) = pack::<D>(&params, l).unwrap();
    for v in p.v.iter_mut() {
        for k in 0..D {
            v[k] = sd * rng.normal();
        }
    }
    (p, bx)
}

fn cell<const D: usize>(
    p: Particles<D>,
    bx: LeesEdwardsBox<D>,
    l: ContactLaw,
    rate: f64,
) -> ShearCell<D> {
    let n = p.len();
    let mut c = ShearCell::new(
        p,
        bx,
        ForceField::new(l, 0.3, n),
        Protocol::Steady { rate },
        None,
        l.dt,
    )
    .unwrap();
    c.add_streaming_profile();
    c
}

/// Largest |E(t) − E(0)| / E(0) of an elastic frictionless gas over `time`.
fn energy_error(dt: f64, time: f64) -> f64 {
    let l0 = law(0.0, 0.0, dt);
    let (p, bx) = gas::<3>(300, 0.3, 1.0, &l0);
    let mut c = cell(p, bx, l0, 0.0);
    let e0 = c.p.kinetic_energy() + c.sums.elastic;
    let mut worst: f64 = 0.0;
    let steps = (time / dt).round() as u64;
    for _ in 0..steps {
        c.advance(true).unwrap();
        let e = c.p.kinetic_energy() + c.sums.elastic;
        worst = worst.max((e - e0).abs() / e0);
    }
    worst
}

#[test]
fn elastic_frictionless_gas_conserves_energy_to_second_order() {
    // Velocity Verlet is symplectic and second order: for the piecewise-quadratic linear
    // spring potential the energy error stays bounded (no drift) with amplitude ∝ dt².
    // Halving dt must cut the largest error by ≈ 4 (asserted > 3, allowing for the
    // non-smooth contact onset); the absolute bound 1e-3 at dt = t_c/50 is the observed
    // level with a 3× margin.
    let t_c = linear_collision_time(K, 0.5, 0.0);
    let time = 40.0 * t_c;
    let e1 = energy_error(t_c / 50.0, time);
    let e2 = energy_error(t_c / 100.0, time);
    assert!(e1 < 1e-3, "relative energy error {e1}");
    assert!(e1 / e2 > 3.0, "error ratio {} (errors {e1}, {e2})", e1 / e2);
}

#[test]
fn momentum_is_conserved_to_round_off() {
    // Newton's third law holds pair by pair (f_j = −f_i exactly, summed in a fixed order), so
    // Σ m v changes only by round-off: 1e-12 of Σ m |v| over 2000 steps of a frictional,
    // damped gas in a periodic (unsheared) box, 2D and 3D.
    fn check<const D: usize>() {
        let t_c = linear_collision_time(K, 0.5, 50.0);
        let l = law(0.5, 50.0, t_c / 50.0);
        let (p, bx) = gas::<D>(300, 0.4, 1.0, &l);
        let mut c = cell(p, bx, l, 0.0);
        let p0 = c.p.momentum();
        let scale: f64 = c.p.v.iter().zip(&c.p.mass).map(|(v, m)| m * v.norm()).sum();
        for _ in 0..2000 {
            c.advance(false).unwrap();
        }
        let dp = (c.p.momentum() - p0).norm();
        assert!(dp < 1e-12 * scale, "D = {D}: |ΔP| = {dp}, scale {scale}");
    }
    check::<2>();
    check::<3>();
}

#[test]
fn no_particle_is_lost_and_the_list_stays_complete_under_long_shear() {
    // 30 strain units (15 offset wraps) of a dense frictional 3D system at γ̇ = 1: every
    // particle stays in the primary box, and at the end every overlapping pair found by brute
    // force over all minimum images is in the Verlet list (the list is what the forces see).
    // A softer spring (k = 2e3, k* ≈ 1e3) keeps the step count small.
    let k = 2.0e3;
    let t_c = linear_collision_time(k, 0.5, 5.0);
    let dt = t_c / 20.0;
    let mut l = law(0.5, 5.0, dt);
    l.normal = NormalLaw::Linear { k_n: k };
    l.k_t = 2.0 / 7.0 * k;
    let (mut p, bx) = gas::<3>(250, 0.55, 0.1, &l);
    let mean = p.momentum() / p.mass.iter().sum::<f64>();
    for v in p.v.iter_mut() {
        *v -= mean;
    }
    let n = p.len();
    let mut c = cell(p, bx, l, 1.0);
    // Peculiar momentum Σ m (v − u(y)): Lees–Edwards re-imaging keeps each particle's
    // peculiar velocity, pair forces cancel, and d/dt Σ m c_x = −γ̇ Σ m c_y with Σ m c_y
    // conserved; so with zero initial peculiar momentum it stays zero to round-off.
    let peculiar = |c: &ShearCell<3>| -> SVector<f64, 3> {
        let mut s = SVector::zeros();
        for i in 0..c.p.len() {
            let mut v = c.p.v[i];
            v[0] -= c.bx.streaming(c.p.x[i][1]);
            s += v * c.p.mass[i];
        }
        s
    };
    let p0 = peculiar(&c);
    let steps = (30.0 / dt).round() as u64;
    for _ in 0..steps {
        c.advance(false).unwrap();
    }
    assert_eq!(c.p.len(), n);
    assert!((c.strain - steps as f64 * dt).abs() < 1e-9);
    let scale: f64 = c.p.mass.iter().sum::<f64>() * c.bx.l[1];
    let dp = (peculiar(&c) - p0).norm();
    assert!(
        dp < 1e-9 * scale,
        "peculiar momentum drifted by {dp} (scale {scale})"
    );
    for x in &c.p.x {
        for k in 0..3 {
            assert!(
                x[k] >= 0.0 && x[k] < c.bx.l[k],
                "particle outside the box: {x:?}"
            );
        }
    }
    let nl = &c.forces.nlist;
    for i in 0..n {
        for j in i + 1..n {
            let d = c.bx.min_image(c.p.x[i] - c.p.x[j]).0.norm();
            if d < c.p.radius[i] + c.p.radius[j] {
                assert!(
                    nl.j[nl.start[i]..nl.start[i + 1]].contains(&(j as u32)),
                    "pair {i} {j} missing"
                );
            }
        }
    }
}

#[test]
fn stress_is_symmetric_without_friction_and_isotropic_under_compression() {
    // μ = 0: every contact force is parallel to its branch vector, so Σ r ⊗ f is symmetric
    // exactly (up to round-off), and Σ m c ⊗ c is symmetric by construction.
    let t_c = linear_collision_time(K, 0.5, 50.0);
    let dt = t_c / 50.0;
    let l = law(0.0, 50.0, dt);
    let (p, bx) = gas::<3>(400, 0.55, 0.1, &l);
    let mut c = cell(p, bx, l, 1.0);
    let mut m = Measurer::new(0.3);
    for _ in 0..2000 {
        c.advance(false).unwrap();
    }
    c.advance(true).unwrap();
    let s = m.sample(&c, false);
    let t = s.pressure_tensor;
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        assert!(
            (t[3 * a + b] - t[3 * b + a]).abs() < 1e-12 * s.p,
            "P[{a}{b}] = {} vs P[{b}{a}] = {}",
            t[3 * a + b],
            t[3 * b + a]
        );
    }
    // Isotropic compression above jamming (frictionless φ_J ≈ 0.64): the packing is grown
    // isotropically and relaxed, so P is isotropic up to the finite-size fluctuation of a
    // ~2000-contact network, O(1/√N_c) ≈ 2 %; asserted at 10 % for the diagonal and 5 % of p
    // for the off-diagonal.
    let l = law(0.0, 50.0, dt);
    let (mut p, bx) = gas::<3>(1000, 0.68, 0.0, &l);
    for v in p.v.iter_mut() {
        *v = SVector::zeros();
    }
    let mut c = cell(p, bx, l, 0.0);
    for _ in 0..500 {
        c.advance(false).unwrap();
    }
    c.advance(true).unwrap();
    let s = m.sample(&c, false);
    let t = s.pressure_tensor;
    assert!(s.p > 0.0);
    for a in 0..3 {
        assert!(
            (t[4 * a] - s.p).abs() < 0.1 * s.p,
            "P[{a}{a}] = {} vs p = {}",
            t[4 * a],
            s.p
        );
        for b in 0..3 {
            if a != b {
                assert!(
                    t[3 * a + b].abs() < 0.05 * s.p,
                    "P[{a}{b}] = {}",
                    t[3 * a + b]
                );
            }
        }
    }
}

#[test]
fn pressure_servo_reaches_the_target() {
    // Stress-controlled shear: L̇_y/L_y = g (p − p_t)/p_t drives the box height until the
    // time-averaged pressure equals the target; with g = 5 the box relaxes in ~0.2 time units,
    // and the mean over the second half of 20 strain units must sit within the ~5 %
    // fluctuation of a 300-particle cell.
    use granflow::dem::cell::Servo;
    let k = 2.0e3;
    let t_c = linear_collision_time(k, 0.5, 5.0);
    let dt = t_c / 25.0;
    let mut l = law(0.5, 5.0, dt);
    l.normal = NormalLaw::Linear { k_n: k };
    l.k_t = 2.0 / 7.0 * k;
    let (p, bx) = gas::<3>(300, 0.5, 0.1, &l);
    let n = p.len();
    let target = 20.0;
    let mut c = ShearCell::new(
        p,
        bx,
        ForceField::new(l, 0.3, n),
        Protocol::Steady { rate: 1.0 },
        Some(Servo {
            pressure: target,
            gain: 5.0,
        }),
        dt,
    )
    .unwrap();
    c.add_streaming_profile();
    let mut m = Measurer::new(0.3);
    let steps = (20.0 / dt).round() as u64;
    let (mut sum, mut count) = (0.0, 0);
    for step in 0..steps {
        let sample = step % 20 == 0;
        c.advance(sample).unwrap();
        if sample && step > steps / 2 {
            sum += m.sample(&c, false).p;
            count += 1;
        }
    }
    let mean = sum / count as f64;
    assert!(
        (mean - target).abs() < 0.05 * target,
        "⟨p⟩ = {mean}, target {target}"
    );
}

#[test]
fn sheared_energy_balance_closes() {
    // Steady homogeneous shear: the work of the Lees–Edwards boundaries, γ̇ τ V, is the
    // collisional dissipation Γ V on average (spec dem.md). Frictional, damped, soft (k = 2e3)
    // 3D cell, 4 strain units of transient, then 16 averaged; the difference of the two
    // means is a time-discretisation error O(dt/t_c) plus the statistical error of ~1 %.
    let k = 2.0e3;
    let t_c = linear_collision_time(k, 0.5, 5.0);
    let dt = t_c / 25.0;
    let mut l = law(0.5, 5.0, dt);
    l.normal = NormalLaw::Linear { k_n: k };
    l.k_t = 2.0 / 7.0 * k;
    let (p, bx) = gas::<3>(300, 0.55, 0.1, &l);
    let mut c = cell(p, bx, l, 1.0);
    let mut m = Measurer::new(0.3);
    let steps = (20.0 / dt).round() as u64;
    let (mut diss, mut input, mut count) = (0.0, 0.0, 0);
    // (t, elastic energy) of the first and last samples: the elastic-energy change over the
    // window is subtracted from the sampled contact power once.
    let mut first: Option<(f64, f64)> = None;
    let mut last = (0.0, 0.0);
    for step in 0..steps {
        let sample = step % 10 == 0;
        c.advance(sample).unwrap();
        if sample && step as f64 * dt > 4.0 {
            let s = m.sample(&c, false);
            diss += s.dissipation;
            input += s.rate * s.shear_stress;
            count += 1;
            first.get_or_insert((s.t, s.elastic));
            last = (s.t, s.elastic);
        }
    }
    let (t0, e0) = first.unwrap();
    let gamma = diss / count as f64 - (last.1 - e0) / (last.0 - t0);
    let work = input / count as f64;
    assert!(
        (gamma / work - 1.0).abs() < 0.03,
        "Γ = {gamma}, γ̇τ = {work}"
    );
}

#[test]
fn every_overlapping_pair_is_found_at_every_step() {
    // The pair pass tests only the near pairs (list pairs within a tenth of the skin, re-picked
    // when a particle may have closed the gap) and checks the list only then: a missed contact
    // would be a silent error. Reference: the O(N²) minimum-image count of overlapping pairs,
    // at every step of a hot, fast-sheared gas (γ̇ = 3, so the Lees–Edwards offset wraps and
    // the lists are rebuilt and re-picked many times), 2D and 3D.
    fn check<const D: usize>() {
        let t_c = linear_collision_time(K, 0.5, 50.0);
        let l = law(0.5, 50.0, t_c / 25.0);
        let (p, bx) = gas::<D>(300, 0.35, 3.0, &l);
        let mut c = cell(p, bx, l, 3.0);
        let mut total = 0;
        for step in 0..3000 {
            c.advance(true).unwrap();
            let (x, r) = (&c.p.x, &c.p.radius);
            let mut brute = 0;
            for i in 0..x.len() {
                for j in i + 1..x.len() {
                    let rs = r[i] + r[j];
                    if c.bx.min_image(x[i] - x[j]).0.norm_squared() < rs * rs {
                        brute += 1;
                    }
                }
            }
            assert_eq!(c.sums.contacts, brute, "D = {D}, step {step}");
            total += brute;
        }
        assert!(total > 3000, "D = {D}: only {total} contacts seen");
        assert!(
            c.forces.nlist.builds > 5,
            "D = {D}: the list was never rebuilt"
        );
    }
    check::<2>();
    check::<3>();
}

#[test]
fn threaded_and_serial_passes_give_the_same_bits() {
    // A step runs its passes on the threads only when it has enough near pairs
    // (forces::MIN_PARALLEL_NEAR_PAIRS); both paths must do the same arithmetic on the same
    // chunks, so a dense sheared frictional packing (thousands of near pairs) advanced with the
    // threads always on and always off must agree to the bit. Two threads, two chunks.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        let l = law(0.5, 50.0, 2e-4);
        let (p, bx) = gas::<3>(1500, 0.58, 0.3, &l);
        let run = |min_near: usize| {
            let n = p.len();
            let mut c = ShearCell::new(
                p.clone(),
                bx.clone(),
                ForceField::new(l, 0.3, n).with_min_parallel_near_pairs(min_near),
                Protocol::Steady { rate: 1.0 },
                None,
                l.dt,
            )
            .unwrap();
            c.add_streaming_profile();
            for s in 0..300 {
                c.advance(s % 10 == 0).unwrap();
            }
            assert_eq!(c.forces.parallel(), min_near == 0);
            let bits = |v: &[SVector<f64, 3>]| -> Vec<u64> {
                v.iter()
                    .flat_map(|a| a.iter().map(|x| x.to_bits()))
                    .collect()
            };
            (bits(&c.p.x), bits(&c.p.v), bits(&c.p.w))
        };
        assert!(
            run(0) == run(usize::MAX),
            "threaded and serial trajectories differ"
        );
    });
}
