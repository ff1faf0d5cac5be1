//! The Lees–Edwards periodic box (Lees & Edwards, J. Phys. C 5, 1921 (1972)).
//!
//! Flow u = γ̇ (y − L_y/2) e_x. The periodic image one box up (y + L_y) is displaced by the
//! offset δ = γ L_y in x and moves with the extra velocity γ̇ L_y; a particle leaving through the
//! top re-enters at the bottom shifted by −δ in x with its x velocity lowered by γ̇ L_y.
//! Velocities are stored in the lab frame (as LAMMPS `fix deform ... remap v` does).

use nalgebra::SVector;

/// Box lengths and the shear state (offset, rate) at the current time.
#[derive(Clone, Debug, PartialEq)]
pub struct LeesEdwardsBox<const D: usize> {
    /// Box edge lengths (x: flow, y: gradient, z: vorticity).
    pub l: SVector<f64, D>,
    /// Image offset δ of the box above, wrapped to [−L_x/2, L_x/2).
    pub offset: f64,
    /// Current shear rate γ̇ (the velocity jump across y is γ̇ L_y).
    pub rate: f64,
}

impl<const D: usize> LeesEdwardsBox<D> {
    /// An unsheared box.
    pub fn new(l: SVector<f64, D>) -> Self {
        Self {
            l,
            offset: 0.0,
            rate: 0.0,
        }
    }

    /// Volume (area in 2D).
    pub fn volume(&self) -> f64 {
        self.l.iter().product()
    }

    /// Wrap an offset into [−L_x/2, L_x/2).
    pub fn wrap_offset(&self, offset: f64) -> f64 {
        let lx = self.l[0];
        (offset + 0.5 * lx).rem_euclid(lx) - 0.5 * lx
    }

    /// The tilt ε = δ / L_y of the equivalent sheared cell.
    pub fn tilt(&self) -> f64 {
        self.offset / self.l[1]
    }

    /// Minimum-image separation x_i − x_j for two particles inside the box, and the y image
    /// index n_y of j (−1, 0, 1) it used: j's image sits at x_j + n_y (δ, L_y, 0).
    #[inline(always)]
    pub fn min_image(&self, d: SVector<f64, D>) -> (SVector<f64, D>, f64) {
        self.images().min_image(d)
    }

    /// The box as the pair loop needs it for minimum images, with the reciprocal lengths
    /// computed once (a local copy the compiler can keep in registers).
    #[inline(always)]
    pub fn images(&self) -> Images<D> {
        Images {
            l: self.l,
            inv_l: self.l.map(|l| 1.0 / l),
            offset: self.offset,
        }
    }

    /// Velocity jump carried by the image with y index n_y: n_y γ̇ L_y in x.
    #[inline(always)]
    pub fn image_velocity(&self, ny: f64) -> f64 {
        ny * self.rate * self.l[1]
    }

    /// Put a particle that left the box back in, applying the Lees–Edwards shift and velocity
    /// jump when it crossed a y face.
    #[inline(always)]
    pub fn wrap(&self, x: &mut SVector<f64, D>, v: &mut SVector<f64, D>) {
        // The common case (still inside) is a few compares; the rest stays out of the
        // drift loop.
        if (0..D).any(|k| x[k] < 0.0 || x[k] >= self.l[k]) {
            self.wrap_outside(x, v);
        }
    }

    #[cold]
    #[inline(never)]
    fn wrap_outside(&self, x: &mut SVector<f64, D>, v: &mut SVector<f64, D>) {
        let ly = self.l[1];
        if x[1] >= ly || x[1] < 0.0 {
            let n = (x[1] / ly).floor();
            x[1] -= n * ly;
            if x[1] >= ly {
                // floor of a value just below an integer can round up: keep y in [0, L_y)
                x[1] -= ly;
            }
            x[0] -= n * self.offset;
            v[0] -= n * self.rate * ly;
        }
        for k in 0..D {
            if k == 1 {
                continue;
            }
            let lk = self.l[k];
            if x[k] >= lk || x[k] < 0.0 {
                x[k] = x[k].rem_euclid(lk);
                if x[k] >= lk {
                    x[k] = 0.0;
                }
            }
        }
    }

    /// Streaming velocity u_x(y) = γ̇ (y − L_y/2).
    #[inline(always)]
    pub fn streaming(&self, y: f64) -> f64 {
        self.rate * (y - 0.5 * self.l[1])
    }
}

/// The integer nearest to `a` (ties to even) for |a| < 2⁵¹, without branches or a libm
/// call: adding 1.5·2⁵² leaves no bits below the units, subtracting it is exact.
#[inline(always)]
pub fn round_nearest(a: f64) -> f64 {
    const ROUND: f64 = 6_755_399_441_055_744.0;
    (a + ROUND) - ROUND
}

/// Minimum images in a Lees–Edwards box: lengths, their reciprocals and the offset.
#[derive(Clone, Copy, Debug)]
pub struct Images<const D: usize> {
    l: SVector<f64, D>,
    inv_l: SVector<f64, D>,
    offset: f64,
}

impl<const D: usize> Images<D> {
    /// Minimum-image separation and y image index, as [`LeesEdwardsBox::min_image`].
    ///
    /// Without branches (the pair loop calls it for every listed pair, where a branch on the
    /// image would be mispredicted): each correction is n L with n = round(d / L) ∈ {−1, 0, 1}
    /// ([`round_nearest`]). n L is exact, so the result is the same, to the bit, as
    /// subtracting or adding L when |d| > L/2 (pairs within an ulp of L/2 excepted, which are
    /// never within contact or list range: the list requires L > 2 r_list).
    #[inline(always)]
    pub fn min_image(&self, mut d: SVector<f64, D>) -> (SVector<f64, D>, f64) {
        let image = |a: f64, k: usize| round_nearest(a * self.inv_l[k]);
        let ny = image(d[1], 1);
        d[1] -= ny * self.l[1];
        d[0] -= ny * self.offset;
        // |offset| ≤ L_x/2 and both x in [0, L_x): |d_x| < 1.5 L_x, one correction suffices.
        d[0] -= image(d[0], 0) * self.l[0];
        for k in 2..D {
            d[k] -= image(d[k], k) * self.l[k];
        }
        (d, ny)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn image_and_velocity_jump_are_exact() {
        // Exact by construction: a particle just below the top face and one just above the
        // bottom face are neighbours through the image, whose position is shifted by δ and whose
        // velocity by γ̇ L_y. All values are dyadic so the comparisons are exact.
        let mut b = LeesEdwardsBox::new(Vector3::new(8.0, 4.0, 8.0));
        b.offset = b.wrap_offset(2.5 * 4.0); // strain 2.5 → δ = 10 → wrapped to 2
        b.rate = 0.5;
        assert_eq!(b.offset, 2.0);
        let xi = Vector3::new(3.0, 3.75, 1.0);
        let xj = Vector3::new(1.25, 0.25, 1.0);
        let (d, ny) = b.min_image(xi - xj);
        // i is near the top, j near the bottom: j's image one box up, at (1.25 + δ, 0.25 + L_y).
        assert_eq!(ny, 1.0);
        assert_eq!(d, Vector3::new(3.0 - 3.25, 3.75 - 4.25, 0.0));
        // That image moves faster by γ̇ L_y = 2.
        assert_eq!(b.image_velocity(ny), 0.5 * 4.0);

        // Crossing the top face: shift −δ in x, velocity −γ̇ L_y.
        let mut x = Vector3::new(1.0, 4.125, 2.0);
        let mut v = Vector3::new(1.0, 0.5, 0.0);
        b.wrap(&mut x, &mut v);
        assert_eq!(x, Vector3::new(7.0, 0.125, 2.0));
        assert_eq!(v, Vector3::new(1.0 - 2.0, 0.5, 0.0));
        // And the streaming velocity is continuous through the crossing: u(4.125) − γ̇ L_y = u(0.125).
        assert_eq!(b.streaming(4.125) - 2.0, b.streaming(0.125));
    }
}
