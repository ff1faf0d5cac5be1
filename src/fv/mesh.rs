//! Structured staggered (MAC) grid: cell-centred scalars (φ, Θ, p), face-normal
//! velocities (u on x-faces, w on z-faces), in 2D planar (x, z) or 2D
//! axisymmetric (r = x, z) geometry, with a cell mask for walls and obstacles
//! (spec: continuum.md "Method").
//!
//! Axisymmetric metrics are for the full revolution (2π), so a cell is an annulus:
//! V = π (r₊² − r₋²) Δz, radial face area 2π r Δz, axial face area π (r₊² − r₋²).

use std::f64::consts::PI;

/// Planar (per unit depth) or axisymmetric (x is the radius r ≥ 0) metrics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Geometry {
    Planar,
    Axisymmetric,
}

/// Face positions along one axis, ascending; cell k spans `faces[k]..faces[k+1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    faces: Vec<f64>,
}

/// Why an axis could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MeshError {
    #[error("an axis needs at least one cell")]
    NoCells,
    #[error("axis faces must be finite and strictly increasing (face {index})")]
    NotIncreasing { index: usize },
    #[error("stretching ratio must be finite and > 0, got {0}")]
    BadRatio(f64),
    #[error("axisymmetric grids need r ≥ 0, got r = {0}")]
    NegativeRadius(f64),
    #[error("cell mask has {got} entries, the grid has {cells} cells")]
    MaskSize { got: usize, cells: usize },
}

impl Axis {
    /// An axis from explicit face positions.
    pub fn from_faces(faces: Vec<f64>) -> Result<Self, MeshError> {
        if faces.len() < 2 {
            return Err(MeshError::NoCells);
        }
        for (index, w) in faces.windows(2).enumerate() {
            if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
                return Err(MeshError::NotIncreasing { index: index + 1 });
            }
        }
        Ok(Self { faces })
    }

    /// `n` equal cells on `[a, b]`.
    pub fn uniform(a: f64, b: f64, n: usize) -> Result<Self, MeshError> {
        Self::stretched(a, b, n, 1.0)
    }

    /// `n` cells on `[a, b]` whose widths grow geometrically by `ratio`
    /// (Δ_{k+1} = ratio·Δ_k; ratio < 1 clusters cells at `b`).
    pub fn stretched(a: f64, b: f64, n: usize, ratio: f64) -> Result<Self, MeshError> {
        if n == 0 {
            return Err(MeshError::NoCells);
        }
        if !(ratio.is_finite() && ratio > 0.0) {
            return Err(MeshError::BadRatio(ratio));
        }
        let weights: Vec<f64> = (0..n).map(|k| ratio.powi(k as i32)).collect();
        let total: f64 = weights.iter().sum();
        let mut faces = Vec::with_capacity(n + 1);
        let mut z = a;
        faces.push(a);
        for w in &weights[..n - 1] {
            z += (b - a) * w / total;
            faces.push(z);
        }
        // The last face is exactly b, so the domain length is not subject to round-off.
        faces.push(b);
        Self::from_faces(faces)
    }

    pub fn cells(&self) -> usize {
        self.faces.len() - 1
    }
    pub fn faces(&self) -> &[f64] {
        &self.faces
    }
    pub fn face(&self, k: usize) -> f64 {
        self.faces[k]
    }
    pub fn width(&self, k: usize) -> f64 {
        self.faces[k + 1] - self.faces[k]
    }
    pub fn centre(&self, k: usize) -> f64 {
        0.5 * (self.faces[k] + self.faces[k + 1])
    }
    pub fn length(&self) -> f64 {
        self.faces[self.cells()] - self.faces[0]
    }
}

/// A 2D structured grid; cell (i, k) has linear index `k·nx + i` (x fastest).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub x: Axis,
    pub z: Axis,
    pub geometry: Geometry,
    /// `true` where the cell holds material; `false` cells are solid (walls,
    /// obstacles) and their faces with open cells are walls.
    mask: Vec<bool>,
}

impl Mesh {
    /// A fully open grid.
    pub fn new(x: Axis, z: Axis, geometry: Geometry) -> Result<Self, MeshError> {
        if geometry == Geometry::Axisymmetric && x.face(0) < 0.0 {
            return Err(MeshError::NegativeRadius(x.face(0)));
        }
        let n = x.cells() * z.cells();
        Ok(Self {
            x,
            z,
            geometry,
            mask: vec![true; n],
        })
    }

    /// The degenerate 2D grid of a 1D column: one planar cell of the given width
    /// in x (periodic in x; the width only sets the picture), the given faces in z.
    pub fn column(z: Axis, width: f64) -> Self {
        let x = Axis {
            faces: vec![0.0, width],
        };
        let n = z.cells();
        Self {
            x,
            z,
            geometry: Geometry::Planar,
            mask: vec![true; n],
        }
    }

    /// Replace the cell mask (`true` = open).
    pub fn with_mask(mut self, mask: Vec<bool>) -> Result<Self, MeshError> {
        if mask.len() != self.cells() {
            return Err(MeshError::MaskSize {
                got: mask.len(),
                cells: self.cells(),
            });
        }
        self.mask = mask;
        Ok(self)
    }

    pub fn nx(&self) -> usize {
        self.x.cells()
    }
    pub fn nz(&self) -> usize {
        self.z.cells()
    }
    pub fn cells(&self) -> usize {
        self.nx() * self.nz()
    }
    pub fn index(&self, i: usize, k: usize) -> usize {
        k * self.nx() + i
    }
    pub fn is_open(&self, i: usize, k: usize) -> bool {
        self.mask[self.index(i, k)]
    }
    pub fn mask(&self) -> &[bool] {
        &self.mask
    }

    /// Volume of cell (i, k): Δx Δz per unit depth, or the annulus π(r₊² − r₋²)Δz.
    pub fn volume(&self, i: usize, k: usize) -> f64 {
        self.area_z(i) * self.z.width(k)
    }

    /// Area of the x-face at index `i` (0..=nx) of row k: Δz, or 2π r_i Δz.
    pub fn area_x(&self, i: usize, k: usize) -> f64 {
        match self.geometry {
            Geometry::Planar => self.z.width(k),
            Geometry::Axisymmetric => 2.0 * PI * self.x.face(i) * self.z.width(k),
        }
    }

    /// Area of any z-face of column i: Δx, or the annulus π(r₊² − r₋²).
    pub fn area_z(&self, i: usize) -> f64 {
        let (a, b) = (self.x.face(i), self.x.face(i + 1));
        match self.geometry {
            Geometry::Planar => b - a,
            Geometry::Axisymmetric => PI * (b * b - a * a),
        }
    }

    /// Total open volume.
    pub fn open_volume(&self) -> f64 {
        let mut v = 0.0;
        for k in 0..self.nz() {
            for i in 0..self.nx() {
                if self.is_open(i, k) {
                    v += self.volume(i, k);
                }
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stretched_axis_hits_both_ends_and_ratio() {
        let a = Axis::stretched(1.0, 3.0, 10, 1.1).unwrap();
        assert_eq!(a.face(0), 1.0);
        assert_eq!(a.face(10), 3.0);
        // Geometric growth by construction: Δ_{k+1}/Δ_k = ratio.
        for k in 0..9 {
            approx::assert_relative_eq!(a.width(k + 1) / a.width(k), 1.1, max_relative = 1e-12);
        }
    }

    #[test]
    fn bad_axes_are_rejected() {
        assert_eq!(Axis::uniform(0.0, 1.0, 0), Err(MeshError::NoCells));
        assert_eq!(
            Axis::stretched(0.0, 1.0, 3, -1.0),
            Err(MeshError::BadRatio(-1.0))
        );
        assert!(matches!(
            Axis::from_faces(vec![0.0, 1.0, 1.0]),
            Err(MeshError::NotIncreasing { index: 2 })
        ));
    }

    #[test]
    fn axisymmetric_metrics_are_exact_annuli() {
        let r = Axis::stretched(0.5, 2.0, 7, 1.3).unwrap();
        let z = Axis::stretched(-1.0, 4.0, 5, 0.8).unwrap();
        let m = Mesh::new(r.clone(), z.clone(), Geometry::Axisymmetric).unwrap();
        for k in 0..5 {
            for i in 0..7 {
                let (r0, r1, dz) = (r.face(i), r.face(i + 1), z.width(k));
                // Annulus volume π(r₁² − r₀²)Δz and its lateral/end surfaces.
                approx::assert_relative_eq!(
                    m.volume(i, k),
                    PI * (r1 * r1 - r0 * r0) * dz,
                    max_relative = 1e-14
                );
                approx::assert_relative_eq!(
                    m.area_x(i, k),
                    2.0 * PI * r0 * dz,
                    max_relative = 1e-14
                );
                approx::assert_relative_eq!(
                    m.area_z(i),
                    PI * (r1 * r1 - r0 * r0),
                    max_relative = 1e-14
                );
            }
        }
        // The cells tile the hollow cylinder π(R₁² − R₀²)H exactly.
        approx::assert_relative_eq!(
            m.open_volume(),
            PI * (4.0 - 0.25) * 5.0,
            max_relative = 1e-13
        );
        // Discrete divergence theorem for a uniform radial field u_r = 1/r (∇·u = 0):
        // outflow minus inflow of each cell vanishes because 2π r Δz · (1/r) is constant.
        for i in 0..7 {
            let flux = m.area_x(i + 1, 0) / r.face(i + 1) - m.area_x(i, 0) / r.face(i);
            assert!(flux.abs() < 1e-13);
        }
    }

    #[test]
    fn mask_removes_volume() {
        let m = Mesh::new(
            Axis::uniform(0.0, 2.0, 2).unwrap(),
            Axis::uniform(0.0, 1.0, 1).unwrap(),
            Geometry::Planar,
        )
        .unwrap()
        .with_mask(vec![true, false])
        .unwrap();
        assert_eq!(m.open_volume(), 1.0);
        assert!(!m.is_open(1, 0));
    }
}
