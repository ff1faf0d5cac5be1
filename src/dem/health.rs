//! Has a run blown up? A test of each sample (and of the state before each checkpoint) from
//! numbers the sample already holds — no pass over the pairs — so that a run whose time step
//! or contacts cannot resolve its flow stops with the cause instead of averaging nonsense
//! (issue 8: `shear.rate = 1e5` at the reference point ran to Θ = 5e47 and exited 0).
//!
//! Two overlaps are estimated, in diameters d of the small particles: the deepest overlap of
//! a typical impact, from the approach speed v = √(2Θ) + |γ̇| d (rms normal relative speed of
//! two particles of temperature Θ, plus the shear velocity across one diameter) through
//! ½ m_eff v² = spring energy at the overlap; and the mean overlap of the contacts, in mean
//! diameters, from the elastic energy they store (the tangential springs included, so an
//! upper bound).

use super::contact::NormalLaw;
use super::measure::Sample;

/// Largest overlap, in small diameters, of a state still taken for a granular flow. Soft-sphere
/// DEM assumes δ ≪ d (the bundled cases stay below 1 %); at a quarter diameter particles half
/// pass through each other and the contact law no longer describes anything physical.
pub const MAX_OVERLAP: f64 = 0.25;

/// The fixed scales of a run the test needs.
#[derive(Clone, Copy, Debug)]
pub struct Scales {
    pub normal: NormalLaw,
    /// Reduced mass of two small particles.
    pub m_eff: f64,
    /// Small diameter (the impacts of two small particles overlap the most for their size).
    pub d: f64,
    /// Mean diameter (the scale of the mean contact overlap in a polydisperse packing).
    pub d_mean: f64,
    pub n: usize,
    /// Σ particle volumes (areas), to turn the sampled per-volume energy into a total.
    pub solid_volume: f64,
}

/// Why a state is taken as blown up.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Diverged {
    #[error("{quantity} is not finite")]
    NonFinite { quantity: &'static str },
    #[error(
        "impacts at the sampled Θ = {theta:.3e} overlap by ≈ {} d (limit {MAX_OVERLAP} d)",
        readable(*overlap)
    )]
    FastImpacts { theta: f64, overlap: f64 },
    #[error(
        "the contacts' elastic energy means overlaps of ≈ {} mean diameters (limit {MAX_OVERLAP})",
        readable(*overlap)
    )]
    DeepContacts { overlap: f64 },
}

/// Four significant digits, in exponent form outside [10⁻³, 10⁴).
pub fn readable(x: f64) -> String {
    if (1e-3..1e4).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

/// Test one sample (module note).
pub fn check(s: &Sample, sc: &Scales) -> Result<(), Diverged> {
    for (quantity, v) in [
        ("the pressure", s.p),
        ("the shear stress", s.shear_stress),
        ("the temperature Θ", s.theta),
        ("the rotational temperature", s.theta_rot),
        ("the elastic energy", s.elastic),
        ("the solid fraction", s.phi),
    ] {
        if !v.is_finite() {
            return Err(Diverged::NonFinite { quantity });
        }
    }
    let v = (2.0 * s.theta).sqrt() + s.rate.abs() * sc.d;
    let impact = sc.normal.overlap_at_energy(0.5 * sc.m_eff * v * v) / sc.d;
    // Finite: Θ, γ̇ and φ were tested above.
    if impact > MAX_OVERLAP {
        return Err(Diverged::FastImpacts {
            theta: s.theta,
            overlap: impact,
        });
    }
    let contacts = 0.5 * s.z * sc.n as f64;
    if contacts >= 1.0 && s.phi > 0.0 {
        let per_contact = s.elastic * (sc.solid_volume / s.phi) / contacts;
        let mean = sc.normal.overlap_at_energy(per_contact) / sc.d_mean;
        if mean > MAX_OVERLAP {
            return Err(Diverged::DeepContacts { overlap: mean });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scales() -> Scales {
        Scales {
            normal: NormalLaw::Linear { k_n: 2e5 },
            m_eff: 0.5,
            d: 1.0,
            d_mean: 1.0,
            n: 1000,
            solid_volume: 500.0,
        }
    }

    fn sample(theta: f64, rate: f64) -> Sample {
        Sample {
            p: 1.0,
            theta,
            rate,
            phi: 0.5,
            ..Default::default()
        }
    }

    #[test]
    fn a_state_of_the_reference_point_passes() {
        // Reference point (cases/dem/reference-3d.toml): γ̇ = 1, Θ ≈ 0.05 (γ̇ d)²; the impact
        // overlap (1 + √0.1) √(m_eff/k_n) = 2.1e-3 d.
        assert_eq!(check(&sample(0.05, 1.0), &scales()), Ok(()));
    }

    #[test]
    fn a_shear_rate_the_contacts_cannot_resolve_is_caught() {
        // γ̇ = 1e5 with k_n = 2e5, m_eff = 1/2: impacts at γ̇ d overlap 1e5 √(0.5/2e5) = 158 d.
        let e = check(&sample(0.0, 1e5), &scales()).unwrap_err();
        assert!(
            matches!(e, Diverged::FastImpacts { overlap, .. } if (overlap - 158.1).abs() < 0.1),
            "{e}"
        );
    }

    #[test]
    fn a_non_finite_sample_names_the_quantity() {
        let e = check(&sample(f64::NAN, 1.0), &scales()).unwrap_err();
        assert_eq!(e.to_string(), "the temperature Θ is not finite");
    }

    #[test]
    fn contacts_storing_the_energy_of_deep_overlaps_are_caught() {
        // 1000 contacts (z = 2, N = 1000) in V = 1000 storing ½ k (0.3 d)² each: 0.3 d.
        let mut s = sample(0.0, 0.0);
        s.z = 2.0;
        s.elastic = 0.5 * 2e5 * 0.09 * 1000.0 / 1000.0;
        let e = check(&s, &scales()).unwrap_err();
        assert!(
            matches!(e, Diverged::DeepContacts { overlap } if (overlap - 0.3).abs() < 1e-12),
            "{e}"
        );
    }
}
