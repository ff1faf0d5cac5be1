//! The finite-volume solver (spec: shared/spec/continuum.md). Owned by the FV work (issue 4).
