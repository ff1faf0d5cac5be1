//! Output writers (CSV, JSON, VTK, plots).
