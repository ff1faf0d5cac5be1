#!/usr/bin/env bash
# Regenerates validation/fv/: every closure stack on every bundled continuum case
# (`granflow compare`, the table "Each closure stack on each case" of README.md) and the
# column-solver benchmark. Only compare.csv, compare.json, compare.svg and each run's
# summary.json are committed; the VTK series, checkpoints and profiles it also writes are
# ignored (validation/fv/.gitignore). About 2 minutes on 2 cores, plus the benchmark.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
g=target/release/granflow
kt="--closure closures/garzo-dufty-frictional.toml --closure closures/garzo-dufty.toml --closure closures/garzo-dufty-c0.toml \
    --closure closures/jenkins-berzi.toml --closure closures/chialvo-sundaresan.toml \
    --closure closures/chialvo-sundaresan-2013.toml"
# A closure without a steady state on a case is a result of the table, not a failure of
# this script: compare exits non-zero only when no closure reached one.
run() { "$g" compare "$@" || echo "compare $1: no closure reached a steady state"; }
run cases/chute/garzo-dufty.toml $kt --closure closures/mu-i-glass-beads.toml \
    --out validation/fv/compare/garzo-dufty
run cases/chute/chialvo-sundaresan.toml $kt --closure closures/mu-i-glass-beads.toml \
    --out validation/fv/compare/chialvo-sundaresan
run cases/shear-cell/couette-adiabatic.toml $kt --out validation/fv/compare/couette-adiabatic
run cases/shear-cell/couette-gravity.toml $kt --out validation/fv/compare/couette-gravity
if [ "${1:-}" = "--bench" ]; then
  cargo bench --bench fv_column
fi
