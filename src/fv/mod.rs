//! The finite-volume solver (spec: shared/spec/continuum.md).
//!
//! - [`mesh`]: structured staggered grid, planar or axisymmetric, with a cell mask.
//! - [`fields`]: φ, u, Θ, p and the derived τ, I, μ_eff.
//! - [`boundary`]: side conditions, walls (no-slip, free-slip, Johnson–Jackson), free surface.
//! - [`discretise`]: conservative two-point diffusion, upwind/TVD convection, implicit time terms.
//! - [`linear`]: sparse LU through faer.
//! - [`column`]: the fully developed 1D column (chute, Couette cell) — momentum, energy and
//!   equation of state on a mass coordinate — as a residual, and its steady solver
//!   ([`column::solver`]: pseudo-time Newton with a coloured finite-difference Jacobian).
//!   It is the 1D reference solver; the 2D solver lives beside it, sharing the mesh, the
//!   scalar assembler and the closures, not the column's state layout.

pub mod boundary;
pub mod column;
pub mod discretise;
pub mod fields;
pub mod linear;
pub mod mesh;
