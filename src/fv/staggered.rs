//! The staggered (MAC) unknowns of the 2D solver on a [`Mesh`]: which face
//! velocities are free, which are fixed by a wall or a boundary, and the
//! geometry of their control volumes, for planar and axisymmetric metrics.
//!
//! A velocity component `d` (x or z) lives on the faces normal to `d`. Its node
//! (f, c) is face f along axis `d` and cell c across it; its control volume spans
//! the two half cells either side of the face: centre(f−1)..centre(f) along `d`,
//! face(c)..face(c+1) across. The x-nodes are numbered first, `k·(nx+1) + i`,
//! then the z-nodes, `nu + k·nx + i`, the layout of [`crate::fv::fields::Fields`].
//!
//! Both components share one code path: everything that differs between them is
//! which axis is "along" and the area of a surface, [`Staggered::surface`].

use crate::fv::mesh::{Axis, Geometry, Mesh};
use std::f64::consts::PI;

/// A velocity component, or equally the axis it points along.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dir {
    X,
    Z,
}

impl Dir {
    pub fn other(self) -> Dir {
        match self {
            Dir::X => Dir::Z,
            Dir::Z => Dir::X,
        }
    }
    pub fn index(self) -> usize {
        match self {
            Dir::X => 0,
            Dir::Z => 1,
        }
    }
}

/// What a velocity node is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKind {
    /// Between two open cells: solved by the momentum equation.
    Free,
    /// On a domain side that is not periodic: its value comes from the side condition.
    Side,
    /// Between an open and a solid cell: an impermeable wall, zero.
    Wall,
    /// Between two solid cells (or a side face next to a solid cell): no flow, zero.
    Solid,
    /// The last face of a periodic axis, an image of face 0.
    Image,
}

/// The staggered unknowns of a mesh with periodicity per axis `[x, z]`.
#[derive(Clone, Debug)]
pub struct Staggered<'m> {
    pub mesh: &'m Mesh,
    pub periodic: [bool; 2],
}

impl<'m> Staggered<'m> {
    pub fn new(mesh: &'m Mesh, periodic: [bool; 2]) -> Self {
        Self { mesh, periodic }
    }

    pub fn axis(&self, d: Dir) -> &Axis {
        match d {
            Dir::X => &self.mesh.x,
            Dir::Z => &self.mesh.z,
        }
    }
    /// Number of cells along `d`.
    pub fn n(&self, d: Dir) -> usize {
        self.axis(d).cells()
    }
    pub fn is_periodic(&self, d: Dir) -> bool {
        self.periodic[d.index()]
    }
    /// Number of x-nodes.
    pub fn nu(&self) -> usize {
        (self.mesh.nx() + 1) * self.mesh.nz()
    }
    /// Number of velocity unknowns (x-nodes then z-nodes).
    pub fn unknowns(&self) -> usize {
        self.nu() + self.mesh.nx() * (self.mesh.nz() + 1)
    }

    /// Global index of node (f along `d`, c across).
    pub fn node(&self, d: Dir, f: usize, c: usize) -> usize {
        let nx = self.mesh.nx();
        match d {
            Dir::X => c * (nx + 1) + f,
            Dir::Z => self.nu() + f * nx + c,
        }
    }

    /// Mesh cell index of cell (a along `d`, c across).
    pub fn cell(&self, d: Dir, a: usize, c: usize) -> usize {
        match d {
            Dir::X => self.mesh.index(a, c),
            Dir::Z => self.mesh.index(c, a),
        }
    }
    pub fn cell_open(&self, d: Dir, a: usize, c: usize) -> bool {
        self.mesh.mask()[self.cell(d, a, c)]
    }

    /// Cell index `j + step` (step ±1) along `d`, wrapped on a periodic axis,
    /// `None` outside a non-periodic one.
    pub fn neighbour(&self, d: Dir, j: usize, step: isize) -> Option<usize> {
        let n = self.n(d) as isize;
        let q = j as isize + step;
        if (0..n).contains(&q) {
            Some(q as usize)
        } else if self.is_periodic(d) {
            Some(q.rem_euclid(n) as usize)
        } else {
            None
        }
    }

    /// Face index f along `d` as a node index: the last face of a periodic axis is face 0.
    pub fn face_node(&self, d: Dir, f: usize) -> usize {
        if self.is_periodic(d) && f == self.n(d) {
            0
        } else {
            f
        }
    }

    /// What node (f, c) of component `d` is.
    pub fn kind(&self, d: Dir, f: usize, c: usize) -> NodeKind {
        let n = self.n(d);
        let periodic = self.is_periodic(d);
        if periodic && f == n {
            return NodeKind::Image;
        }
        let low = if f == 0 {
            periodic.then(|| n - 1)
        } else {
            Some(f - 1)
        };
        let high = (f < n).then_some(f);
        match (low, high) {
            (Some(l), Some(h)) => match (self.cell_open(d, l, c), self.cell_open(d, h, c)) {
                (true, true) => NodeKind::Free,
                (false, false) => NodeKind::Solid,
                _ => NodeKind::Wall,
            },
            (None, Some(q)) | (Some(q), None) => {
                if self.cell_open(d, q, c) {
                    NodeKind::Side
                } else {
                    NodeKind::Solid
                }
            }
            (None, None) => unreachable!("a face has at least one cell"),
        }
    }

    /// Position of centre j along `d`, for j in −1..=n on a periodic axis (shifted by the length).
    fn centre(&self, d: Dir, j: isize) -> f64 {
        let a = self.axis(d);
        let n = a.cells() as isize;
        if j < 0 {
            a.centre((j + n) as usize) - a.length()
        } else if j >= n {
            a.centre((j - n) as usize) + a.length()
        } else {
            a.centre(j as usize)
        }
    }

    /// Along-`d` extent of the control volume of face f: centre(f−1)..centre(f),
    /// cut at the domain side for a side face.
    pub fn span(&self, d: Dir, f: usize) -> (f64, f64) {
        let a = self.axis(d);
        let n = a.cells();
        let periodic = self.is_periodic(d);
        let lo = if f == 0 && !periodic {
            a.face(0)
        } else {
            self.centre(d, f as isize - 1)
        };
        let hi = if f == n && !periodic {
            a.face(n)
        } else {
            self.centre(d, f as isize)
        };
        (lo, hi)
    }

    /// Distance between the centres either side of face f along `d` (the
    /// centre-to-side distance for a side face).
    pub fn gap(&self, d: Dir, f: usize) -> f64 {
        let (lo, hi) = self.span(d, f);
        hi - lo
    }

    /// Area of a surface normal to `normal` at position `at` on that axis,
    /// spanning `lo..hi` on the other axis: planar per unit depth; axisymmetric
    /// for the full revolution (x = r): 2π r (hi − lo) or π(hi² − lo²).
    pub fn surface(&self, normal: Dir, at: f64, lo: f64, hi: f64) -> f64 {
        match (self.mesh.geometry, normal) {
            (Geometry::Planar, _) => hi - lo,
            (Geometry::Axisymmetric, Dir::X) => 2.0 * PI * at * (hi - lo),
            (Geometry::Axisymmetric, Dir::Z) => PI * (hi * hi - lo * lo),
        }
    }

    /// Control volume of node (f, c) of component `d`.
    pub fn volume(&self, d: Dir, f: usize, c: usize) -> f64 {
        let (lo, hi) = self.span(d, f);
        let o = self.axis(d.other());
        let (clo, chi) = (o.face(c), o.face(c + 1));
        match d {
            Dir::X => self.surface(Dir::Z, 0.0, lo, hi) * (chi - clo),
            Dir::Z => self.surface(Dir::Z, 0.0, clo, chi) * (hi - lo),
        }
    }

    /// Area of face f along `d` in cell row c (the face the node sits on).
    pub fn face_area(&self, d: Dir, f: usize, c: usize) -> f64 {
        let o = self.axis(d.other());
        self.surface(d, self.axis(d).face(f), o.face(c), o.face(c + 1))
    }

    /// Position (x, z) of node (f, c) of component `d`.
    pub fn position(&self, d: Dir, f: usize, c: usize) -> (f64, f64) {
        let along = self.axis(d).face(f);
        let across = self.axis(d.other()).centre(c);
        match d {
            Dir::X => (along, across),
            Dir::Z => (across, along),
        }
    }

    /// Divergence of a face velocity field per cell, (1/V) Σ_faces A u·n
    /// (zero in solid cells).
    pub fn divergence(&self, vel: &[f64], out: &mut [f64]) {
        let m = self.mesh;
        for k in 0..m.nz() {
            for i in 0..m.nx() {
                let p = m.index(i, k);
                if !m.is_open(i, k) {
                    out[p] = 0.0;
                    continue;
                }
                let ue = vel[self.node(Dir::X, i + 1, k)] * m.area_x(i + 1, k);
                let uw = vel[self.node(Dir::X, i, k)] * m.area_x(i, k);
                let wn = vel[self.node(Dir::Z, k + 1, i)] * m.area_z(i);
                let ws = vel[self.node(Dir::Z, k, i)] * m.area_z(i);
                out[p] = (ue - uw + wn - ws) / m.volume(i, k);
            }
        }
    }

    /// The two cells either side of a free node (f, c) along `d`: (low, high) mesh indices.
    pub fn sides(&self, d: Dir, f: usize, c: usize) -> (usize, usize) {
        let low = self
            .neighbour(d, f, -1)
            .expect("a free node has a low cell");
        (self.cell(d, low, c), self.cell(d, f, c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh(geometry: Geometry) -> Mesh {
        Mesh::new(
            Axis::stretched(0.0, 1.0, 5, 1.2).unwrap(),
            Axis::stretched(0.0, 2.0, 4, 0.9).unwrap(),
            geometry,
        )
        .unwrap()
    }

    #[test]
    fn control_volumes_of_each_component_tile_the_domain() {
        // Each component's control volumes (half cells at the sides) partition the
        // domain exactly, in both metrics.
        for g in [Geometry::Planar, Geometry::Axisymmetric] {
            let m = mesh(g);
            let s = Staggered::new(&m, [false, false]);
            for d in [Dir::X, Dir::Z] {
                let mut v = 0.0;
                for f in 0..=s.n(d) {
                    for c in 0..s.n(d.other()) {
                        v += s.volume(d, f, c);
                    }
                }
                approx::assert_relative_eq!(v, m.open_volume(), max_relative = 1e-13);
            }
        }
    }

    #[test]
    fn a_periodic_axis_wraps_its_last_face_and_gaps() {
        let m = mesh(Geometry::Planar);
        let s = Staggered::new(&m, [true, false]);
        assert_eq!(s.kind(Dir::X, 5, 0), NodeKind::Image);
        assert_eq!(s.kind(Dir::X, 0, 0), NodeKind::Free);
        assert_eq!(s.kind(Dir::Z, 0, 0), NodeKind::Side);
        // The gap across the periodic face is the two half cells either side of it.
        approx::assert_relative_eq!(
            s.gap(Dir::X, 0),
            0.5 * (m.x.width(0) + m.x.width(4)),
            max_relative = 1e-14
        );
    }

    #[test]
    fn divergence_of_a_uniform_radial_stream_through_an_annulus_vanishes_for_u_prop_1_over_r() {
        // u_r = 1/r carries the same flux 2π Δz through every radial face (∇·u = 0).
        let m = Mesh::new(
            Axis::uniform(0.5, 1.5, 6).unwrap(),
            Axis::uniform(0.0, 1.0, 3).unwrap(),
            Geometry::Axisymmetric,
        )
        .unwrap();
        let s = Staggered::new(&m, [false, false]);
        let mut vel = vec![0.0; s.unknowns()];
        for k in 0..3 {
            for i in 0..=6 {
                vel[s.node(Dir::X, i, k)] = 1.0 / m.x.face(i);
            }
        }
        let mut div = vec![0.0; m.cells()];
        s.divergence(&vel, &mut div);
        assert!(div.iter().all(|d| d.abs() < 1e-13));
    }
}
