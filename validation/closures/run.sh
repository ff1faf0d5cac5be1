#!/usr/bin/env bash
# Regenerates the closure-comparison figure and the reference table in this folder.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
g=target/release/granflow
$g closure plot --out validation/closures/shear-comparison.png \
  --closure closures/garzo-dufty.toml --closure closures/garzo-dufty-c0.toml \
  --closure closures/jenkins-berzi.toml --closure closures/chialvo-sundaresan.toml \
  --closure closures/chialvo-sundaresan-2013.toml
{
  echo "# granflow closure shear, e = 0.9 ($(date -u +%F), $($g --version))"
  for c in garzo-dufty garzo-dufty-c0 jenkins-berzi chialvo-sundaresan chialvo-sundaresan-2013; do
    echo; echo "## closures/$c.toml"; echo '```'
    $g closure shear --closure closures/$c.toml --phi 0.05:0.55:0.05 --format table
    echo '```'
  done
} > validation/closures/shear-table.md
