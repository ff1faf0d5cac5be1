//! Process cases on the finite-volume solver: the case-file format ([`file`]),
//! the chute ([`chute`]) and plane Couette shear-cell ([`shear_cell`]) set-ups,
//! the run driver ([`runner`]), its output files ([`output`]) and restart
//! checkpoints ([`checkpoint`]).

pub mod checkpoint;
pub mod chute;
pub mod file;
pub mod output;
pub mod runner;
pub mod shear_cell;

use crate::fv::mesh::Axis;

/// Cell masses of a column of total mass `total` in `cells` cells whose masses
/// grow by `ratio` from bottom to top.
pub fn cell_masses(total: f64, cells: usize, ratio: f64) -> Vec<f64> {
    let axis = Axis::stretched(0.0, total, cells, ratio)
        .expect("cell count and ratio are range-checked on load");
    (0..cells).map(|k| axis.width(k)).collect()
}
