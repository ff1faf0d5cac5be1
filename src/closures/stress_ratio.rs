//! Stress-ratio corrections for the dense regime (closures.md §4, seed 000).
//!
//! Kinetic theory of uncorrelated collisions has no yield stress ratio and
//! puts τ/p too low in dense flow. Two corrections are offered:
//! - the seed-000 factor δ = η(I)/η_KT,SS applied to both τ and Γ (δ1 = δ2, so
//!   the steady temperature is kept and only τ/p changes);
//! - the Chialvo & Sundaresan (Phys. Fluids 25, 070603, 2013) published blend of
//!   dilute kinetic theory and a dense inertial law, with algebraic Θ.

use serde::{Deserialize, Serialize};

/// Defaults of the published Chialvo–Sundaresan 2013 model (their Table 2, as
/// coded in the Sundaresan group's twoPhaseEulerFoamPU).
pub mod cs2013 {
    pub const I0: f64 = 0.2;
    pub const ALPHA: f64 = 0.36;
    pub const ALPHA1: f64 = 0.06;
    /// Exponent on (1 − e²) in ψ; one source prints −2/3 (closures.md §4).
    pub const PSI_EXPONENT: f64 = -1.5;
    /// The solver never evaluates Θ_dense closer to φ_c than this gap (the
    /// authors' code caps φ_c − φ at 0.01 for the same reason).
    pub const MIN_GAP: f64 = 0.01;
}

/// Stress-ratio correction, `[stress_ratio] model = "..."`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum StressRatioModel {
    /// No correction.
    None {},
    /// Seed 000: η(I) = η_s + α2/((I0/I)^1.5 + 1), δ = η(I)/η_KT,SS.
    Seed {
        /// Yield stress ratio η_s(μ).
        eta_s: f64,
        /// Rise α2 of the stress ratio above η_s.
        alpha2: f64,
        /// Inertial-number scale I0.
        i0: f64,
    },
    /// Chialvo & Sundaresan 2013, as published: algebraic Θ = max(Θ_dil, Θ_dense),
    /// τ/p = η_s(1 − χ) + [α + (β − α)χ] Î, Î = I/φ, χ = 1/((I0/Î)^1.5 + 1).
    #[serde(rename = "chialvo-sundaresan-2013")]
    ChialvoSundaresan2013 {
        /// Yield stress ratio η_s(μ).
        eta_s: f64,
        #[serde(default = "d_i0")]
        i0: f64,
        #[serde(default = "d_alpha")]
        alpha: f64,
        #[serde(default = "d_alpha1")]
        alpha1: f64,
        /// ψ = 1 + (3/10)(1 − e²)^psi_exponent (1 − e^(−8μ)).
        #[serde(default = "d_psi_exponent")]
        psi_exponent: f64,
    },
}

fn d_i0() -> f64 {
    cs2013::I0
}
fn d_alpha() -> f64 {
    cs2013::ALPHA
}
fn d_alpha1() -> f64 {
    cs2013::ALPHA1
}
fn d_psi_exponent() -> f64 {
    cs2013::PSI_EXPONENT
}

/// Seed-000 stress ratio η(I) = η_s + α2/((I0/I)^1.5 + 1).
pub fn seed_eta(i: f64, eta_s: f64, alpha2: f64, i0: f64) -> f64 {
    if i <= 0.0 {
        return eta_s;
    }
    eta_s + alpha2 / ((i0 / i).powf(1.5) + 1.0)
}

/// Chialvo–Sundaresan 2013 blending function χ(Î) = 1/((I0/Î)^1.5 + 1).
pub fn cs_blend(i_hat: f64, i0: f64) -> f64 {
    if i_hat <= 0.0 {
        return 0.0;
    }
    1.0 / ((i0 / i_hat).powf(1.5) + 1.0)
}

/// Friction factor ψ = 1 + (3/10)(1 − e²)^k (1 − e^(−8μ)) of CS 2013.
pub fn cs_psi(e: f64, mu: f64, exponent: f64) -> f64 {
    1.0 + 0.3 * (1.0 - e * e).powf(exponent) * (1.0 - (-8.0 * mu).exp())
}

/// CS 2013 stress ratio τ/p from Î = I/φ, the dilute slope β and the model constants.
pub fn cs_stress_ratio(i_hat: f64, beta: f64, eta_s: f64, alpha: f64, i0: f64) -> f64 {
    let chi = cs_blend(i_hat, i0);
    eta_s * (1.0 - chi) + (alpha + (beta - alpha) * chi) * i_hat
}

/// CS 2013 dense-regime temperature Θ_dense/(γ̇d)² = α1/√(φ_c − φ), with the
/// gap held at [`cs2013::MIN_GAP`] or more.
pub fn cs_theta_dense_star(phi: f64, phi_c: f64, alpha1: f64) -> f64 {
    alpha1 / (phi_c - phi).max(cs2013::MIN_GAP).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn seed_eta_limits() {
        // I → 0: η → η_s (yield); I = I0: η_s + α2/2; I → ∞: η_s + α2.
        assert_eq!(seed_eta(0.0, 0.3, 0.4, 0.3), 0.3);
        assert_relative_eq!(seed_eta(0.3, 0.3, 0.4, 0.3), 0.5, max_relative = 1e-15);
        assert_relative_eq!(seed_eta(1e12, 0.3, 0.4, 0.3), 0.7, max_relative = 1e-9);
    }

    #[test]
    fn cs_limits() {
        // Quasi-static (Î → 0): τ/p → η_s. Dilute (Î → ∞): τ/p → β Î.
        assert_relative_eq!(
            cs_stress_ratio(1e-12, 2.0, 0.38, 0.36, 0.2),
            0.38,
            max_relative = 1e-6
        );
        let big = 1e6;
        assert_relative_eq!(
            cs_stress_ratio(big, 2.0, 0.38, 0.36, 0.2) / big,
            2.0,
            max_relative = 1e-6
        );
        // Frictionless: ψ = 1 exactly.
        assert_eq!(cs_psi(0.9, 0.0, -1.5), 1.0);
        // Θ_dense capped at the minimum gap.
        assert_relative_eq!(
            cs_theta_dense_star(0.7, 0.6, 0.06),
            0.06 / 0.1,
            max_relative = 1e-14
        );
    }
}
