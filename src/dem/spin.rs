//! Rotational kinematics shared by disks (2D) and spheres (3D).
//!
//! The spin is stored as a 3-vector in both dimensions. In 2D the torque r × f of two in-plane
//! vectors has only a z component, so the in-plane spin components start at zero and stay exactly
//! zero; one storage type then serves both dimensions without a trait bound on every function.

use super::lanes::Lane;
use nalgebra::{SVector, Vector3};

/// Angular velocity or torque (3 components in both dimensions, see the module note).
pub type Spin = Vector3<f64>;

/// Compile-time guard: the shear cell exists for disks and spheres only.
pub(crate) const fn assert_dimension(d: usize) {
    assert!(
        d == 2 || d == 3,
        "the DEM shear cell supports D = 2 (disks) and D = 3 (spheres)"
    );
}

/// ω × r for an in-dimension vector r (2D: ω = ω_z e_z).
#[inline(always)]
pub fn spin_cross<T: Lane, const D: usize>(w: &Vector3<T>, r: &SVector<T, D>) -> SVector<T, D> {
    let mut out = SVector::<T, D>::zeros();
    if D == 3 {
        out[0] = w[1] * r[2] - w[2] * r[1];
        out[1] = w[2] * r[0] - w[0] * r[2];
        out[2] = w[0] * r[1] - w[1] * r[0];
    } else {
        out[0] = -w[2] * r[1];
        out[1] = w[2] * r[0];
    }
    out
}

/// a × b for in-dimension vectors (2D: the z component only).
#[inline(always)]
pub fn cross<T: Lane, const D: usize>(a: &SVector<T, D>, b: &SVector<T, D>) -> Vector3<T> {
    if D == 3 {
        Vector3::new(
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        )
    } else {
        Vector3::new(T::zero(), T::zero(), a[0] * b[1] - a[1] * b[0])
    }
}

/// Rotational degrees of freedom per particle: 3 for a sphere, 1 for a disk.
pub const fn rotational_dof(d: usize) -> usize {
    if d == 3 {
        3
    } else {
        1
    }
}

/// Moment of inertia over m r²: 2/5 for a solid sphere, 1/2 for a solid disk.
pub const fn inertia_factor(d: usize) -> f64 {
    if d == 3 {
        0.4
    } else {
        0.5
    }
}

/// Volume (3D) or area (2D) of a particle of radius r.
pub fn particle_volume(d: usize, r: f64) -> f64 {
    if d == 3 {
        4.0 / 3.0 * std::f64::consts::PI * r * r * r
    } else {
        std::f64::consts::PI * r * r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3 as V3};

    #[test]
    fn two_d_cross_is_the_z_part_of_three_d() {
        // Exact identity: embedding the 2D vectors in z = 0 must give the same z component.
        let a = Vector2::new(0.3, -1.2);
        let b = Vector2::new(2.0, 0.7);
        let c2 = cross(&a, &b);
        let c3 = cross(&V3::new(a[0], a[1], 0.0), &V3::new(b[0], b[1], 0.0));
        assert_eq!(c2, c3);
        let w = Spin::new(0.0, 0.0, 1.5);
        let r3 = spin_cross(&w, &V3::new(a[0], a[1], 0.0));
        let r2 = spin_cross(&w, &a);
        assert_eq!((r2[0], r2[1]), (r3[0], r3[1]));
    }
}
