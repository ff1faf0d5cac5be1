//! Binary collisions against closed forms: restitution and contact time of the linear
//! spring-dashpot, Hertz–Tsuji restitution, and the oblique frictional impact in the sliding
//! and sticking limits. Each uses two particles in an otherwise empty periodic box.

use granflow::dem::cell::{Protocol, ShearCell};
use granflow::dem::contact::{
    linear_collision_time, linear_restitution, restitution_beta, tsuji_alpha, ContactLaw,
    HistoryRotation, NormalDamping, NormalLaw,
};
use granflow::dem::forces::ForceField;
use granflow::dem::lees_edwards::LeesEdwardsBox;
use granflow::dem::particles::Particles;
use nalgebra::SVector;

const RHO: f64 = 6.0 / std::f64::consts::PI; // m = 1 for d = 1 (3D)

fn law(normal: NormalLaw, damping: NormalDamping, mu: f64, dt: f64) -> ContactLaw {
    ContactLaw {
        normal,
        damping,
        k_t: 2.0 / 7.0 * normal.k_n(),
        gamma_t_ratio: 0.0,
        mu,
        rotation: HistoryRotation::Project,
        dt,
    }
}

/// Two unit spheres (disks in 2D) just touching along x, approaching with relative normal
/// speed `vn` and relative tangential (y) speed `vt`; returns the cell after separation, the
/// number of steps in contact and the impulses on particle 1 along and across the
/// instantaneous normal, Σ (f·n) dt and Σ |f − (f·n) n| dt.
fn collide<const D: usize>(law: ContactLaw, vn: f64, vt: f64) -> (ShearCell<D>, u64, f64, f64) {
    let l = SVector::<f64, D>::repeat(10.0);
    let mut x1 = SVector::<f64, D>::repeat(5.0);
    let mut x2 = x1;
    x1[0] -= 0.5;
    x2[0] += 0.5;
    let mut p = Particles::<D>::new(vec![x1, x2], vec![0.5, 0.5], RHO);
    p.v[0][0] = 0.5 * vn;
    p.v[1][0] = -0.5 * vn;
    p.v[0][1] = 0.5 * vt;
    p.v[1][1] = -0.5 * vt;
    let forces = ForceField::new(law, 0.3, 2);
    let mut cell = ShearCell::new(
        p,
        LeesEdwardsBox::new(l),
        forces,
        Protocol::Steady { rate: 0.0 },
        None,
        law.dt,
    )
    .unwrap();
    let mut in_contact = 0;
    let mut started = false;
    let (mut jn, mut jt) = (0.0, 0.0);
    for _ in 0..100_000 {
        cell.advance(false).unwrap();
        let del = cell.bx.min_image(cell.p.x[1] - cell.p.x[0]).0;
        let d = del.norm();
        let n = del / d;
        let f = cell.p.f[1];
        jn += f.dot(&n) * law.dt;
        jt += (f - n * f.dot(&n)).norm() * law.dt;
        if d < 1.0 {
            in_contact += 1;
            started = true;
        } else if started {
            break;
        }
    }
    (cell, in_contact, jn, jt)
}

#[test]
fn linear_head_on_recovers_restitution_and_contact_time() {
    // Closed form for F = k δ − m_eff γ δ̇ (LAMMPS convention): t_c = π/√(k/m_eff − γ²/4),
    // e = exp(−γ t_c/2). The scheme resolves t_c to one step and the kick–drift–kick
    // dashpot is first-order accurate in dt/t_c, so with dt = t_c/500 e is asserted to 1e-2
    // relative and t_c to 2 steps.
    let (k, gamma, m_eff) = (2.0e5, 50.0, 0.5);
    let t_c = linear_collision_time(k, m_eff, gamma);
    let e = linear_restitution(k, m_eff, gamma);
    let dt = t_c / 500.0;
    let l = law(
        NormalLaw::Linear { k_n: k },
        NormalDamping::PerMass { gamma_n: gamma },
        0.0,
        dt,
    );
    let (cell, steps, _, _) = collide::<3>(l, 1.0, 0.0);
    let v_after = (cell.p.v[1][0] - cell.p.v[0][0]).abs();
    assert!(
        (v_after - e).abs() < 1e-2 * e,
        "e = {v_after}, closed form {e}"
    );
    assert!(
        (steps as f64 * dt - t_c).abs() <= 2.0 * dt,
        "t_c = {}, closed form {t_c}",
        steps as f64 * dt
    );
}

#[test]
fn restitution_mode_gives_the_requested_e_in_2d_and_3d() {
    // The spec formula γ = 2√(m_eff k)(−ln e)/√(π² + ln² e) inverts e = exp(−γ t_c/2m_eff);
    // same discretisation bound as above (dt = t_c/500).
    for &e in &[0.5, 0.9] {
        let k = 2.0e5;
        let damping = NormalDamping::Restitution {
            beta: restitution_beta(e),
        };
        let t_c = linear_collision_time(k, 0.5, restitution_beta(e) * (k / 0.5).sqrt());
        let l = law(NormalLaw::Linear { k_n: k }, damping, 0.0, t_c / 500.0);
        let (c3, ..) = collide::<3>(l, 1.0, 0.0);
        let e3 = (c3.p.v[1][0] - c3.p.v[0][0]).abs();
        assert!((e3 - e).abs() < 1e-2 * e, "3D e = {e3}, wanted {e}");
        // 2D disks with ρ = 6/π per area: m_eff differs, e must not (β makes e mass-independent).
        let (c2, ..) = collide::<2>(l, 1.0, 0.0);
        let e2 = (c2.p.v[1][0] - c2.p.v[0][0]).abs();
        assert!((e2 - e).abs() < 1e-2 * e, "2D e = {e2}, wanted {e}");
    }
}

#[test]
fn hertz_tsuji_restitution_is_velocity_independent() {
    // Tsuji damping c = α√(m_eff k) δ^{1/4} makes e independent of the impact speed
    // (Tsuji et al. 1992); α is the root of the reduced collision problem. The Hertz contact
    // time is ≈ 3.2 (m_eff/(k √v))^{2/5}; dt is 1/500 of it at the fastest impact.
    let (k, e) = (1.0e6, 0.8);
    let alpha = tsuji_alpha(e);
    let dt = 3.2 * (0.5 / (k * 4.0f64.sqrt())).powf(0.4) / 500.0;
    for &v in &[0.5, 4.0] {
        let l = law(
            NormalLaw::Hertz { k_n: k },
            NormalDamping::Tsuji { alpha },
            0.0,
            dt,
        );
        let (c, ..) = collide::<3>(l, v, 0.0);
        let eh = (c.p.v[1][0] - c.p.v[0][0]).abs() / v;
        assert!((eh - e).abs() < 1e-2, "v = {v}: e = {eh}, wanted {e}");
    }
}

/// Tangential velocity of the contact point of sphere 0 relative to sphere 1 (y component).
fn contact_slip(c: &ShearCell<3>) -> f64 {
    // Contact at x = x0 + r e_x for 0 and x1 − r e_x for 1; ω × r e_x has y component ω_z r.
    let r = 0.5;
    (c.p.v[0][1] + c.p.w[0][2] * r) - (c.p.v[1][1] - c.p.w[1][2] * r)
}

#[test]
fn oblique_impact_sliding_transfers_mu_times_normal_impulse() {
    // Gross sliding (Walton 1993): with slip throughout the contact, J_t = μ J_n exactly, and
    // each sphere spins up by |Δω| = r J_t / I = 2.5 μ J_n/(m r). Elastic normal law so
    // F_n ≥ 0 and J_n = 2 m_eff v_n up to the integrator's O(dt²) energy error. Slip holds
    // throughout when 7μ v_n < v_t (equal spheres: Δv_slip = 7 J_t/m).
    let (k, mu, vn, vt) = (2.0e5, 0.1, 1.0, 1.0);
    let dt = linear_collision_time(k, 0.5, 0.0) / 500.0;
    let l = law(
        NormalLaw::Linear { k_n: k },
        NormalDamping::PerMass { gamma_n: 0.0 },
        mu,
        dt,
    );
    let (c, _, jn, jt) = collide::<3>(l, vn, vt);
    let m = c.p.mass[0];
    // The discrete force is rescaled onto μ|F_n| at every step, so the ratio is exact up to
    // round-off in the sums.
    assert!((jt / jn - mu).abs() < 1e-9, "J_t/J_n = {}", jt / jn);
    // J_n = 2 m_eff v_n holds for a fixed normal; here the normal turns by ≈ v_t t_c / d
    // ≈ 0.5 % during the contact, which changes the normal approach speed by that order.
    assert!((jn - 2.0 * 0.5 * vn * m).abs() < 1e-2 * jn, "J_n = {jn}");
    let spin = c.p.w[0][2].abs();
    assert!(
        (spin - 2.5 * jt / (m * 0.5)).abs() < 1e-9 * spin,
        "ω = {spin}"
    );
}

#[test]
fn oblique_impact_sticking_reverses_tangential_velocity() {
    // Sticking limit (Schäfer, Dippel & Wolf, J. Phys. I 6, 5 (1996)): for spheres with
    // k_t/k_n = 2/7 the tangential spring's effective mass is 2/7 m_eff, so the tangential
    // and normal frequencies coincide; the linear contact lasts half a normal period, hence
    // the spring completes half an oscillation and the contact-point slip velocity reverses.
    // Elastic normal law, μ large enough never to slide; first order in dt/t_c at the
    // contact's ends, so 1 % at dt = t_c/1000.
    let (k, mu, vn, vt) = (2.0e5, 10.0, 1.0, 0.1);
    let dt = linear_collision_time(k, 0.5, 0.0) / 1000.0;
    let l = law(
        NormalLaw::Linear { k_n: k },
        NormalDamping::PerMass { gamma_n: 0.0 },
        mu,
        dt,
    );
    let (c, ..) = collide::<3>(l, vn, vt);
    let slip = contact_slip(&c);
    assert!(
        (slip + vt).abs() < 1e-2 * vt,
        "slip after = {slip}, before {vt}"
    );
}
