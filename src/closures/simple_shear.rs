//! Homogeneous steady simple shear: for a given φ (or p), solve the energy
//! balance Γ = γ̇ τ for Θ and report the state in dimensionless form
//! (closures.md §3; seed 000).
//!
//! Works through the [`Closure`] trait alone, so every closure stack takes the
//! same path: kinetic theory by root-finding the energy balance, algebraic-Θ
//! closures from their Θ(φ, γ̇), and μ(I) through its dilatancy law.

use super::{Closure, ClosureKind, LocalState};
use crate::input::{compact, cut};
use serde::Serialize;

/// The steady homogeneous state. Starred quantities are scaled by ρ_s, d and γ̇:
/// Θ* = Θ/(γ̇d)², p* = p/(ρ_s γ̇² d²), τ* = τ/(ρ_s γ̇² d²).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ShearState {
    pub phi: f64,
    /// Restitution (None for a μ(I) rheology).
    pub e: Option<f64>,
    /// Particle friction (None for a μ(I) rheology).
    pub mu: Option<f64>,
    /// g0 (None for a μ(I) rheology).
    pub g0: Option<f64>,
    /// Θ* (None for a μ(I) rheology, which has no temperature).
    pub theta_star: Option<f64>,
    pub p_star: f64,
    pub tau_star: f64,
    /// τ/p.
    pub stress_ratio: f64,
    /// I = γ̇ d/√(p/ρ_s) = 1/√p*.
    pub inertial_number: f64,
}

/// Why no steady state exists.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ShearError {
    #[error("phi = {} is outside (0, φ_max = {}) for closure `{}` (φ_max: its packing limit)", compact(*phi), compact(*limit), cut(name))]
    PhiOutOfRange { phi: f64, limit: f64, name: String },
    #[error("closure `{}` has no steady homogeneous shear at phi = {}, shear rate {} 1/s: {why}", cut(name), compact(*phi), compact(*shear_rate))]
    NoSteadyState {
        phi: f64,
        shear_rate: f64,
        name: String,
        why: String,
    },
    #[error("inertial number I = {} for closure `{}`: {why}", compact(*inertial_number), cut(name))]
    InertialNumber {
        inertial_number: f64,
        name: String,
        why: String,
    },
    #[error("closure `{}` gives a non-finite {quantity} = {value} at phi = {}, shear rate {} 1/s{detail}", cut(name), compact(*phi), compact(*shear_rate))]
    NonFinite {
        quantity: &'static str,
        value: f64,
        phi: f64,
        shear_rate: f64,
        name: String,
        /// The material state (e, μ) where the closure has one, as ", e = …, μ = …".
        detail: String,
    },
}

/// Bracket for the temperature search, in units of (γ̇d)²: far beyond any
/// physical state (DEM Θ* spans ~1e-4 dense to ~1e2 dilute).
const THETA_STAR_BRACKET: (f64, f64) = (1e-14, 1e14);
/// Bisection steps in ln Θ: the bracket spans 64 e-folds, 2⁻¹⁰⁰ of that is below
/// double-precision resolution.
const BISECTION_STEPS: usize = 100;

/// Steady homogeneous simple shear at solids fraction `phi` and shear rate
/// `shear_rate` [1/s] (1 is the natural choice; only dimensional parts of a
/// closure, such as a frictional pressure in Pa, make the result depend on it).
pub fn at_phi(closure: &dyn Closure, phi: f64, shear_rate: f64) -> Result<ShearState, ShearError> {
    let limit = closure.phi_limit();
    if !(phi > 0.0 && phi < limit) {
        return Err(ShearError::PhiOutOfRange {
            phi,
            limit,
            name: closure.name().to_owned(),
        });
    }
    let m = *closure.material();
    let scale_theta = (shear_rate * m.d).powi(2);
    let scale_stress = m.rho_s * scale_theta;
    let state = |theta: f64| LocalState {
        phi,
        theta,
        shear_rate,
        div_u: 0.0,
        pressure: 0.0,
    };
    let no_steady = |why: &str| ShearError::NoSteadyState {
        phi,
        shear_rate,
        name: closure.name().to_owned(),
        why: why.to_owned(),
    };

    let theta = match closure.kind() {
        ClosureKind::Rheology => {
            let mu_i = RheologyShear::new(closure, phi, shear_rate).ok_or_else(|| {
                no_steady("an incompressible rheology fixes no pressure at given phi: evaluate it at given I (--inertial-number), or give a dilatancy law φ(I)")
            })?;
            return finite(closure, mu_i.state, shear_rate);
        }
        ClosureKind::AlgebraicTemperature => {
            let theta = closure
                .algebraic_theta(phi, shear_rate)
                .ok_or_else(|| no_steady("closure gives no algebraic temperature"))?;
            if !theta.is_finite() {
                return Err(no_steady(&format!(
                    "its algebraic temperature is {theta} (Θ_dil = J/K′ is infinite without dissipation: e_eff = 1?)"
                )));
            }
            theta
        }
        ClosureKind::KineticTheory => {
            // Net source f(Θ) = γ̇ τ_kin − Γ; frictional stress works on the mean flow
            // only (its energy goes straight to heat), so it is not a source of Θ.
            let net = |theta: f64| {
                let r = closure.response(&state(theta));
                (r.shear_viscosity - r.frictional_viscosity) * shear_rate * shear_rate
                    - r.dissipation
            };
            let (mut lo, mut hi) = (
                THETA_STAR_BRACKET.0 * scale_theta,
                THETA_STAR_BRACKET.1 * scale_theta,
            );
            let (flo, fhi) = (net(lo), net(hi));
            let (t_lo, t_hi) = (compact(THETA_STAR_BRACKET.0), compact(THETA_STAR_BRACKET.1));
            if !(flo.is_finite() && fhi.is_finite()) {
                return Err(no_steady(&format!(
                    "the energy balance γ̇τ − Γ is not finite at the ends Θ/(γ̇d)² = {t_lo}, {t_hi} of the search ({}, {})",
                    compact(flo),
                    compact(fhi)
                )));
            }
            if flo <= 0.0 {
                return Err(no_steady(&format!(
                    "dissipation exceeds shear heating even at Θ/(γ̇d)² = {t_lo}: no temperature balances them"
                )));
            }
            if fhi >= 0.0 {
                return Err(no_steady(&format!(
                    "shear heating exceeds dissipation even at Θ/(γ̇d)² = {t_hi}: the grains heat without bound (e = {}, no other dissipation)",
                    compact(m.e)
                )));
            }
            for _ in 0..BISECTION_STEPS {
                let mid = (lo * hi).sqrt();
                if net(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            (lo * hi).sqrt()
        }
    };
    let r = closure.response(&state(theta));
    let p_star = r.pressure / scale_stress;
    let tau_star = r.shear_viscosity * shear_rate / scale_stress;
    let state = ShearState {
        phi,
        e: Some(m.e),
        mu: Some(m.mu),
        g0: Some(r.g0),
        theta_star: Some(theta / scale_theta),
        p_star,
        tau_star,
        stress_ratio: tau_star / p_star,
        inertial_number: 1.0 / p_star.sqrt(),
    };
    finite(closure, state, shear_rate)
}

/// The state, or an error naming the first non-finite quantity: no NaN or ∞ leaves
/// this module (a non-finite value is a closure evaluated outside its range).
fn finite(closure: &dyn Closure, s: ShearState, shear_rate: f64) -> Result<ShearState, ShearError> {
    let quantities = [
        ("g0", s.g0),
        ("Θ/(γ̇d)²", s.theta_star),
        ("p/(ρ_s γ̇² d²)", Some(s.p_star)),
        ("τ/(ρ_s γ̇² d²)", Some(s.tau_star)),
        ("τ/p", Some(s.stress_ratio)),
        ("inertial number I", Some(s.inertial_number)),
    ];
    match quantities
        .into_iter()
        .find(|(_, v)| v.is_some_and(|v| !v.is_finite()))
    {
        None => Ok(s),
        Some((quantity, value)) => Err(ShearError::NonFinite {
            quantity,
            value: value.unwrap_or(f64::NAN),
            phi: s.phi,
            shear_rate,
            name: closure.name().to_owned(),
            detail: match (s.e, s.mu) {
                (Some(e), Some(mu)) => format!(", e = {}, μ = {}", compact(e), compact(mu)),
                _ => String::new(),
            },
        }),
    }
}

/// Largest inertial number accepted by [`at_inertial_number`]: μ(I) fits stop near
/// I ≈ 1 and the law is ill-posed above ~0.5 (Barker et al. 2015); 100 is beyond any flow.
pub const INERTIAL_NUMBER_MAX: f64 = 100.0;

/// Steady simple shear of a μ(I) rheology at inertial number I: p = ρ_s (γ̇d/I)²,
/// τ = μ(I) p, and φ from the dilatancy law (the fixed φ of an incompressible one).
pub fn at_inertial_number(
    closure: &dyn Closure,
    inertial_number: f64,
    shear_rate: f64,
) -> Result<ShearState, ShearError> {
    let i = inertial_number;
    let phi = closure
        .dilatancy_phi(i)
        .or_else(|| closure.incompressible_phi())
        .unwrap_or(f64::NAN);
    let out_of_range = |why: String| ShearError::InertialNumber {
        inertial_number: i,
        name: closure.name().to_owned(),
        why,
    };
    if closure.kind() != ClosureKind::Rheology {
        return Err(out_of_range(
            "only a mu-i rheology is parametrised by I; give --phi for a kinetic closure".into(),
        ));
    }
    if !(i > 0.0 && i <= INERTIAL_NUMBER_MAX) {
        return Err(out_of_range(format!(
            "allowed range is (0, {}]",
            compact(INERTIAL_NUMBER_MAX)
        )));
    }
    if phi.is_nan() || phi <= 0.0 {
        return Err(out_of_range(format!(
            "the dilatancy law gives φ(I) = {} ≤ 0: I is beyond its range",
            compact(phi)
        )));
    }
    finite(
        closure,
        rheology_state(closure, phi, i, shear_rate),
        shear_rate,
    )
}

/// The μ(I) state at (φ, I): p = ρ_s (γ̇d/I)², τ from the closure.
fn rheology_state(closure: &dyn Closure, phi: f64, i: f64, shear_rate: f64) -> ShearState {
    let m = *closure.material();
    let scale = m.rho_s * (shear_rate * m.d).powi(2);
    let p = scale / (i * i);
    let r = closure.response(&LocalState {
        phi,
        shear_rate,
        pressure: p,
        ..Default::default()
    });
    let tau_star = r.shear_viscosity * shear_rate / scale;
    ShearState {
        phi,
        e: None,
        mu: None,
        g0: None,
        theta_star: None,
        p_star: p / scale,
        tau_star,
        stress_ratio: tau_star * scale / p,
        inertial_number: i,
    }
}

/// μ(I) in homogeneous shear at given φ: I from inverting the dilatancy law.
struct RheologyShear {
    state: ShearState,
}

impl RheologyShear {
    fn new(closure: &dyn Closure, phi: f64, shear_rate: f64) -> Option<Self> {
        // Invert φ(I) by bisection on I ∈ [0, I_max]: φ(I) decreases with I.
        let target = |i: f64| closure.dilatancy_phi(i).map(|p| p - phi);
        let (mut lo, mut hi) = (0.0, 1.0);
        if target(lo)? < 0.0 {
            return None;
        }
        while target(hi)? > 0.0 {
            hi *= 2.0;
            if hi > 1e6 {
                return None;
            }
        }
        for _ in 0..BISECTION_STEPS {
            let mid = 0.5 * (lo + hi);
            if target(mid)? > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(Self {
            state: rheology_state(closure, phi, 0.5 * (lo + hi), shear_rate),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::garzo_dufty::{CStar, GdOptions};
    use crate::closures::kinetic_stack::KineticStack;
    use crate::closures::Material;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    fn gd(c_star: CStar, e: f64) -> KineticStack {
        KineticStack {
            gd: GdOptions {
                c_star,
                ..Default::default()
            },
            ..KineticStack::garzo_dufty("gd", Material::scaled(e, 0.0))
        }
    }

    /// Jenkins–Berzi J (closures.md §3), written out independently of GD99.
    fn jenkins_berzi(phi: f64, e: f64) -> (f64, f64, f64) {
        let g = phi * crate::closures::radial::carnahan_starling(phi);
        let f = (1.0 + e) / 2.0 + 1.0 / (4.0 * g);
        let j = (1.0 + e) / 2.0
            + (PI / 32.0)
                * (5.0 + 2.0 * (1.0 + e) * (3.0 * e - 1.0) * g)
                * (5.0 + 4.0 * (1.0 + e) * g)
                / ((24.0 - 6.0 * (1.0 - e).powi(2) - 5.0 * (1.0 - e * e)) * g * g);
        let theta = 2.0 * j / (15.0 * (1.0 - e * e));
        let ratio = 2.0 / (5.0 * PI.sqrt() * f) * (15.0 * j * (1.0 - e * e) / 2.0).sqrt();
        (j, theta, ratio)
    }

    #[test]
    fn seed_reference_point() {
        // closures.md §3: CS g0, e = 0.9, φ = 0.3 → Θ* = 1.23271, τ/p = 0.277586, J = 1.75662.
        let (j, theta, ratio) = jenkins_berzi(0.3, 0.9);
        assert_relative_eq!(j, 1.75662, max_relative = 5e-6);
        assert_relative_eq!(theta, 1.23271, max_relative = 5e-6);
        assert_relative_eq!(ratio, 0.277586, max_relative = 5e-6);
        let s = at_phi(&gd(CStar::Zero, 0.9), 0.3, 1.0).unwrap();
        assert_relative_eq!(s.theta_star.unwrap(), 1.23271, max_relative = 1e-5);
        assert_relative_eq!(s.stress_ratio, 0.277586, max_relative = 1e-5);
    }

    #[test]
    fn two_notations_are_one_identity() {
        // GD99 with c* = 0 in simple shear is the Jenkins–Berzi F, J form, for every φ, e.
        for &e in &[0.5, 0.7, 0.9, 0.99] {
            for &phi in &[0.01, 0.1, 0.3, 0.5, 0.6] {
                let (_, theta, ratio) = jenkins_berzi(phi, e);
                let s = at_phi(&gd(CStar::Zero, e), phi, 1.0).unwrap();
                assert_relative_eq!(s.theta_star.unwrap(), theta, max_relative = 1e-9);
                assert_relative_eq!(s.stress_ratio, ratio, max_relative = 1e-9);
                // p = ρ_s φ [1 + 2(1 + e)G] Θ.
                let g = phi * crate::closures::radial::carnahan_starling(phi);
                assert_relative_eq!(
                    s.p_star,
                    phi * (1.0 + 2.0 * (1.0 + e) * g) * theta,
                    max_relative = 1e-9
                );
            }
        }
    }

    #[test]
    fn root_solve_matches_closed_form_with_full_cumulant() {
        // The bisection on the trait and GD99's closed form must agree.
        let k = gd(CStar::HomogeneousCooling, 0.9);
        let (theta, ratio) = k.base_simple_shear(0.3);
        let s = at_phi(&k, 0.3, 1.0).unwrap();
        assert_relative_eq!(s.theta_star.unwrap(), theta, max_relative = 1e-12);
        assert_relative_eq!(s.stress_ratio, ratio, max_relative = 1e-12);
    }

    #[test]
    fn scale_invariance() {
        // A rate-independent closure gives the same starred state at any γ̇, d, ρ_s.
        let mut k = gd(CStar::HomogeneousCooling, 0.8);
        let a = at_phi(&k, 0.4, 1.0).unwrap();
        k.material.d = 3e-3;
        k.material.rho_s = 2500.0;
        let b = at_phi(&k, 0.4, 37.0).unwrap();
        assert_relative_eq!(
            a.theta_star.unwrap(),
            b.theta_star.unwrap(),
            max_relative = 1e-10
        );
        assert_relative_eq!(a.p_star, b.p_star, max_relative = 1e-10);
    }

    #[test]
    fn elastic_gas_has_no_steady_state_and_phi_range_is_checked() {
        assert!(matches!(
            at_phi(&gd(CStar::Zero, 1.0), 0.3, 1.0),
            Err(ShearError::NoSteadyState { .. })
        ));
        assert!(matches!(
            at_phi(&gd(CStar::Zero, 0.9), 1.0, 1.0),
            Err(ShearError::PhiOutOfRange { .. })
        ));
    }
}
