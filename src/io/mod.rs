//! Output writers: figures, ParaView collections (VTK writers live beside them).

pub mod paths;
pub mod plot;
pub mod pvd;
pub mod vtk_grid;
pub mod vtk_particles;
