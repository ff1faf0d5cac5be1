//! The embedded DEM shear cell (spec: shared/spec/dem.md). Owned by the DEM work (issue 3).
