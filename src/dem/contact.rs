//! Pair contact law: normal spring-dashpot (linear or Hertz–Tsuji) and the Cundall–Strack
//! tangential spring with history and Coulomb slider (Cundall & Strack, Géotechnique 29, 47
//! (1979)).
//!
//! The stages follow LAMMPS `pair gran/hooke/history` (pair_gran_hooke_history.cpp, LAMMPS
//! 2Aug2023) term by term, so that with [`NormalDamping::PerMass`] and
//! [`HistoryRotation::Project`] the force law is the one the LAMMPS peer runs use:
//! F_n = k_n δ n − m_eff γ_n v_n,  F_t = −k_t s − m_eff γ_t v_t,  |F_t| ≤ μ |F_n|,
//! with the spring s rescaled on slip so that k_t s + m_eff γ_t v_t sits on the Coulomb circle.

use super::lanes::Lane;
use super::spin::{cross, spin_cross};
use nalgebra::{SVector, Vector3};

/// Elastic normal force law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalLaw {
    /// F = k_n δ (spec dem.md, Δ = 1).
    Linear { k_n: f64 },
    /// F = k_n δ^{3/2} (spec dem.md, Δ = 3/2).
    Hertz { k_n: f64 },
}

impl NormalLaw {
    /// The stiffness k_n.
    pub fn k_n(&self) -> f64 {
        match *self {
            NormalLaw::Linear { k_n } | NormalLaw::Hertz { k_n } => k_n,
        }
    }

    /// Exponent Δ of F ∝ δ^Δ.
    pub fn exponent(&self) -> f64 {
        match self {
            NormalLaw::Linear { .. } => 1.0,
            NormalLaw::Hertz { .. } => 1.5,
        }
    }

    /// Overlap δ at which the spring stores energy `e`: ½ k_n δ² (linear) or
    /// (2/5) k_n δ^{5/2} (Hertz, ∫ k_n δ^{3/2} dδ). With e = ½ m_eff v² it is the deepest
    /// overlap of an undamped head-on impact at speed v.
    pub fn overlap_at_energy(&self, e: f64) -> f64 {
        match *self {
            NormalLaw::Linear { k_n } => (2.0 * e / k_n).sqrt(),
            NormalLaw::Hertz { k_n } => (2.5 * e / k_n).powf(0.4),
        }
    }
}

/// Normal dashpot: how the damping coefficient c (force per normal velocity) is formed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalDamping {
    /// LAMMPS convention: c = m_eff γ_n.
    PerMass { gamma_n: f64 },
    /// Linear spring with a fixed restitution coefficient for every pair:
    /// c = β √(m_eff k_n), β = 2(−ln e)/√(π² + ln² e) (spec dem.md).
    Restitution { beta: f64 },
    /// Hertz with Tsuji-type damping c = α √(m_eff k_n) δ^{1/4}, which makes e independent of
    /// the impact velocity (Tsuji, Tanaka & Ishida, Powder Technol. 71, 239 (1992)); α from
    /// [`tsuji_alpha`].
    Tsuji { alpha: f64 },
}

/// How the stored tangential spring is brought into the current tangent plane each step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HistoryRotation {
    /// Project out the normal component (LAMMPS gran/hooke/history; shortens s slightly).
    Project,
    /// Project, then restore the previous length (a rigid rotation to first order; LAMMPS
    /// `pair granular` does the same).
    Rotate,
}

/// All parameters of the pair interaction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    pub normal: NormalLaw,
    pub damping: NormalDamping,
    /// Tangential spring stiffness k_t.
    pub k_t: f64,
    /// Tangential dashpot over normal dashpot, γ_t / γ_n.
    pub gamma_t_ratio: f64,
    /// Coulomb friction coefficient (0: frictionless, tangential force skipped).
    pub mu: f64,
    pub rotation: HistoryRotation,
    /// Time step (the spring integrates the slip velocity over it).
    pub dt: f64,
}

/// Geometry and kinematics of one overlapping pair, i seen from j (`T = f64`), or of several
/// pairs, one per lane (`T = F64s<L>`, see [`super::lanes`]).
#[derive(Clone, Copy, Debug)]
pub struct PairState<T: Lane, const D: usize> {
    /// x_i − x_j (minimum image).
    pub del: SVector<T, D>,
    /// |del|².
    pub rsq: T,
    /// r_i + r_j.
    pub radsum: T,
    /// v_i − v_j (image velocity included).
    pub vr: SVector<T, D>,
    /// r_i ω_i + r_j ω_j.
    pub wsum: Vector3<T>,
    /// m_i m_j / (m_i + m_j).
    pub m_eff: T,
}

/// What a contact returns: the force on i, the lever for the torques and the energy terms.
#[derive(Clone, Copy, Debug)]
pub struct ContactOut<T: Lane, const D: usize> {
    /// Force on i (j receives −f).
    pub f: SVector<T, D>,
    /// n × F_t: torque on i is −r_i n × F_t, on j −r_j n × F_t.
    pub n_cross_ft: Vector3<T>,
    /// Power dissipated by the normal dashpot, c v_n² (≥ 0).
    pub normal_viscous: T,
    /// Elastic energy stored in the normal and tangential springs.
    pub elastic: T,
}

/// `a` in the lanes where `mask` holds, else `b`, component by component.
#[inline(always)]
fn select<T: Lane, const D: usize>(
    mask: T::Mask,
    a: SVector<T, D>,
    b: SVector<T, D>,
) -> SVector<T, D> {
    a.zip_map(&b, |x, y| T::select(mask, x, y))
}

impl ContactLaw {
    /// Force of an overlapping pair (caller guarantees rsq < radsum²), updating the tangential
    /// spring `s` stored for the pair. Generic over [`Lane`]: with `T = F64s<L>` it evaluates
    /// L pairs at once, each lane bit-for-bit the `f64` result.
    #[inline(always)]
    pub fn force<T: Lane, const D: usize>(
        &self,
        p: &PairState<T, D>,
        s: &mut SVector<T, D>,
    ) -> ContactOut<T, D> {
        let r = p.rsq.sqrt();
        let rinv = T::splat(1.0) / r;
        let n = p.del * rinv;
        let delta = p.radsum - r;
        let vn = p.vr.dot(&n);
        // Elastic part, then the dashpot coefficient c (force per velocity).
        let k_n = T::splat(self.normal.k_n());
        let (f_el, e_el) = match self.normal {
            NormalLaw::Linear { .. } => (k_n * delta, T::splat(0.5) * k_n * delta * delta),
            NormalLaw::Hertz { .. } => {
                let sd = delta.sqrt();
                (k_n * delta * sd, T::splat(0.4) * k_n * delta * delta * sd)
            }
        };
        let c = match self.damping {
            NormalDamping::PerMass { gamma_n } => p.m_eff * T::splat(gamma_n),
            NormalDamping::Restitution { beta } => T::splat(beta) * (p.m_eff * k_n).sqrt(),
            NormalDamping::Tsuji { alpha } => {
                T::splat(alpha) * (p.m_eff * k_n).sqrt() * delta.sqrt().sqrt()
            }
        };
        let f_n = f_el - c * vn;
        let mut f = n * f_n;
        let mut out = ContactOut {
            f,
            n_cross_ft: Vector3::zeros(),
            normal_viscous: c * vn * vn,
            elastic: e_el,
        };
        if self.mu == 0.0 {
            return out;
        }
        // Relative velocity of the contact points, tangential part: v_t + (del × ω-sum)/r.
        let vt = p.vr - n * vn;
        let wr = p.wsum * rinv;
        let vtr = vt - spin_cross(&wr, &p.del);
        // Spring update, then bring it into the current tangent plane.
        *s += vtr * T::splat(self.dt);
        let s_pre = *s;
        let rsht = s.dot(&p.del) / p.rsq;
        *s -= p.del * rsht;
        if self.rotation == HistoryRotation::Rotate {
            let m = s.dot(s).sqrt();
            *s = select(m.gt(T::zero()), *s * (s_pre.dot(&s_pre).sqrt() / m), *s);
        }
        let k_t = T::splat(self.k_t);
        let c_t = c * T::splat(self.gamma_t_ratio);
        let mut fs = -(*s * k_t + vtr * c_t);
        let fs2 = fs.dot(&fs);
        let fmax = T::splat(self.mu) * f_n.abs();
        // Sliding: |F_t| over the Coulomb limit (squares compared, as no root is needed to
        // decide). A spring that was not stretched (first step of a contact) gives F_t = 0.
        let slide = fs2.gt(fmax * fmax);
        let mut moving = s_pre[0].nonzero();
        for k in 1..D {
            moving = moving | s_pre[k].nonzero();
        }
        // Slip: put k_t s + c_t v_t on the Coulomb circle (LAMMPS's rescaling).
        let ratio = fmax / fs2.sqrt();
        let damp = vtr * (c_t / k_t);
        *s = select(slide & moving, (*s + damp) * ratio - damp, *s);
        fs = select(slide, select(moving, fs * ratio, SVector::zeros()), fs);
        f += fs;
        out.f = f;
        out.n_cross_ft = cross(&n, &fs);
        out.elastic += T::splat(0.5) * k_t * s.dot(s);
        out
    }
}

/// β of the linear spring-dashpot with restitution e: c = β √(m_eff k_n),
/// β = 2(−ln e)/√(π² + ln² e) (spec dem.md; from e = exp(−c t_c / 2 m_eff)).
pub fn restitution_beta(e: f64) -> f64 {
    let l = e.ln();
    -2.0 * l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Binary collision time of the linear spring-dashpot with dashpot c = m_eff γ (γ per mass):
/// t_c = π / √(k_n/m_eff − γ²/4) (damped oscillator half period).
pub fn linear_collision_time(k_n: f64, m_eff: f64, gamma_per_mass: f64) -> f64 {
    std::f64::consts::PI / (k_n / m_eff - 0.25 * gamma_per_mass * gamma_per_mass).sqrt()
}

/// Restitution coefficient of the linear spring-dashpot: e = exp(−γ t_c / 2).
pub fn linear_restitution(k_n: f64, m_eff: f64, gamma_per_mass: f64) -> f64 {
    (-0.5 * gamma_per_mass * linear_collision_time(k_n, m_eff, gamma_per_mass)).exp()
}

/// Restitution e and reduced contact time τ of the Hertz–Tsuji collision with damping α.
///
/// In units δ = v₀T ξ, t = T τ with T = (m_eff/(k_n √v₀))^{2/5} the head-on collision is
/// ξ'' = −ξ^{3/2} − α ξ^{1/4} ξ', ξ(0) = 0, ξ'(0) = 1, whose only parameter is α; this is
/// integrated (RK4, step 10⁻⁴, error far below 10⁻⁸) to the separation ξ = 0.
pub fn hertz_tsuji_collision(alpha: f64) -> (f64, f64) {
    let rhs = |x: f64, v: f64| -> f64 {
        let xp = x.max(0.0);
        -xp * xp.sqrt() - alpha * xp.sqrt().sqrt() * v
    };
    let h = 1e-4;
    let (mut x, mut v, mut t) = (0.0f64, 1.0f64, 0.0f64);
    loop {
        let (k1x, k1v) = (v, rhs(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, rhs(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, rhs(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, rhs(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn <= 0.0 && t > 0.0 {
            // Linear interpolation to the crossing.
            let frac = x / (x - xn);
            return (-(v + frac * (vn - v)), t + frac * h);
        }
        x = xn;
        v = vn;
        t += h;
        if t > 100.0 {
            // Over-damped: the pair never separates (e = 0).
            return (0.0, t);
        }
    }
}

/// α of the Tsuji dashpot giving restitution e for Hertz contacts (bisection on
/// [`hertz_tsuji_collision`], which is monotone in α).
pub fn tsuji_alpha(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 5.0);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if hertz_tsuji_collision(mid).0 > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Hertz–Tsuji contact time at impact speed v: t_c = τ(α) (m_eff/(k_n √v))^{2/5}.
pub fn hertz_collision_time(k_n: f64, m_eff: f64, alpha: f64, v: f64) -> f64 {
    hertz_tsuji_collision(alpha).1 * (m_eff / (k_n * v.sqrt())).powf(0.4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elastic_hertz_contact_time() {
        // Closed form (Landau & Lifshitz, Theory of Elasticity §9): for F = k δ^{3/2} with
        // m = k = v₀ = 1 the maximum overlap is (5/4)^{2/5} and the contact time
        // τ = 2 (5/4)^{2/5} (2/5) B(2/5, 1/2) = 2 (5/4)^{2/5} (2/5) Γ(2/5)Γ(1/2)/Γ(9/10); e = 1.
        let (g04, g05, g09) = (
            2.218_159_543_757_688,
            1.772_453_850_905_516,
            1.068_628_702_119_319,
        );
        let tau_exact = 2.0 * 1.25f64.powf(0.4) * 0.4 * g04 * g05 / g09;
        let (e, tau) = hertz_tsuji_collision(0.0);
        assert!((e - 1.0).abs() < 1e-6, "e = {e}");
        assert!(
            (tau - tau_exact).abs() < 1e-5,
            "tau = {tau}, exact {tau_exact}"
        );
    }

    #[test]
    fn tsuji_alpha_inverts_restitution() {
        for &e in &[0.3, 0.7, 0.9, 0.99] {
            let a = tsuji_alpha(e);
            assert!((hertz_tsuji_collision(a).0 - e).abs() < 1e-6);
        }
    }

    #[test]
    fn overlap_at_energy_inverts_the_spring_energy() {
        // Exact: ½ k δ² and (2/5) k δ^{5/2} at δ = 0.03 give back δ.
        let d = 0.03f64;
        let lin = NormalLaw::Linear { k_n: 2e5 };
        assert!((lin.overlap_at_energy(0.5 * 2e5 * d * d) - d).abs() < 1e-15);
        let hz = NormalLaw::Hertz { k_n: 3e6 };
        assert!((hz.overlap_at_energy(0.4 * 3e6 * d.powf(2.5)) - d).abs() < 1e-15);
    }

    #[test]
    fn linear_beta_matches_restitution() {
        // e = exp(−γ t_c/2) with c = β √(m k) must give back e (spec formula is its inverse).
        for &e in &[0.1, 0.5, 0.88, 0.9, 0.999] {
            let (k, m) = (2e5f64, 0.5f64);
            let gamma = restitution_beta(e) * (m * k).sqrt() / m;
            assert!((linear_restitution(k, m, gamma) - e).abs() < 1e-12);
        }
    }
}
