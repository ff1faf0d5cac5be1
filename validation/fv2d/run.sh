#!/bin/sh
# Regenerates every figure in validation/fv2d/README.md: the 2D solver's
# verification tests, run serially with their measurements printed.
set -e
cd "$(dirname "$0")/../.."
cargo test --release --test fv2d_manufactured --test fv2d_flows --test fv2d_sidewall \
    -- --nocapture --test-threads=1 2>&1 |
    grep -E "orders|errors|cavity|Poiseuille|pile|time order|1D limit|centre surface|n = "
