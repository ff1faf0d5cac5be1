//! Output writers (CSV, JSON, VTK, plots).

pub mod pvd;
pub mod vtk_particles;
