//! Process cases on the finite-volume solver: the case-file format ([`file`]),
//! the case kinds as [`setup::Setup`]s — the chute ([`chute`]) and plane Couette
//! shear-cell ([`shear_cell`]) columns, sharing [`column`] — the run driver
//! ([`runner`]: load, a pure solve, the writer), the run folder ([`writer`],
//! [`output`]), its typed summary ([`summary`]) and restart checkpoints
//! ([`checkpoint`]).

pub mod checkpoint;
pub mod chute;
pub mod column;
pub mod file;
pub mod output;
pub mod runner;
pub mod setup;
pub mod shear_cell;
pub mod summary;
pub mod writer;

use crate::fv::mesh::Axis;

/// Cell masses of a column of total mass `total` in `cells` cells whose masses
/// grow by `ratio` from bottom to top.
pub fn cell_masses(total: f64, cells: usize, ratio: f64) -> Vec<f64> {
    let axis = Axis::stretched(0.0, total, cells, ratio)
        .expect("cell count and ratio are range-checked on load");
    (0..cells).map(|k| axis.width(k)).collect()
}
