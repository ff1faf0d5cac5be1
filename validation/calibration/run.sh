#!/usr/bin/env bash
# Regenerates the calibration results of issue 12 from the committed dataset:
#   1. fit (form.toml) → closures/calibrated/granflow-dem.toml, with its report: figures per e
#      (Θ*, p*, τ/p against φ and τ/p against I; DEM ±1σ, calibrated lines, GD99 dashed),
#      report.md (every point), acceptance.md/.csv (the 5 %/3 % criterion per μ and overall,
#      also printed), parameters.md (φ_c(μ) beside Chialvo, Sun & Sundaresan 2012, f(μ)
#      beside the seed's 1.5 μ e^(−3μ));
#   2. cross-validation (fit without the left-out points, predict them; each acceptance table
#      has the "left out" row): form-cross-validation.toml (φ = 0.4 on every line and six
#      interior points) → cross-validation/; each interior μ line in turn, predicted by the
#      interpolation through its neighbours → cross-validation-mu-<μ>/ and between-lines.md;
#      the midpoint runs between the lines (midpoints.toml), left out of the shipped fit and
#      predicted → cross-validation-midpoints/;
#   3. the chute and Couette cases with the calibrated closure beside GD99 (`granflow compare`)
#      → compare/<case>/compare.{csv,json,svg};
#   4. the dilute finding (dilute-usf.py: DEM beside GD99 and the Grad solution of USF), and
#      the N-check table (n-check.py → n-check.md) when n-check/ holds its runs.
# A partial dataset works: the closure covers the (e, μ) lines with dense points and says so
# in its header. Seconds for 1–2, about a minute for 3 on 2 cores.
#   validation/calibration/run.sh [DATASET]     (default validation/calibration/dem-data.csv)
set -euo pipefail
cd "$(dirname "$0")/../.."
here=validation/calibration
data=${1:-$here/dem-data.csv}
cargo build --release --quiet
g=target/release/granflow
closure=closures/calibrated/granflow-dem.toml

"$g" calibrate fit "$data" --form $here/form.toml --out $closure --report $here
# The cross-validated closures are by-products (not shipped; out/ is not committed): only
# their reports are kept, which name them by this fixed path.
cv=out/calibration
mkdir -p $cv
"$g" calibrate fit "$data" --form $here/form-cross-validation.toml --out $cv/cross-validation.toml \
    --report $here/cross-validation
# Between μ lines: every interior μ line of the sweep (both e, every φ) left out in turn and
# predicted by the closure's interpolation through its neighbours (form.toml otherwise; the
# generated forms live in out/, their reports here), then the "left out" rows side by side.
between=$here/between-lines.md
{
    echo "Each interior μ line left out of the fit (form.toml otherwise) and predicted by the"
    echo "interpolation through its neighbours: largest |relative error| in % over its points"
    echo "with φ ≤ φ_c(μ) − 0.02 (criterion Θ*, p* ≤ 5, τ/p ≤ 3). Written by run.sh."
    echo
    echo "| μ left out | neighbours | points | Θ* | p* | τ/p | passes |"
    echo "|---|---|---|---|---|---|---|"
} > $between
mus=(0 0.05 0.1 0.15 0.2 0.3 0.4 0.5 0.7 1)
for k in $(seq 1 $((${#mus[@]} - 2))); do
    mu=${mus[$k]}
    form=$cv/form-cross-validation-mu-$mu.toml
    printf 'extends = "../../%s/form.toml"\nname = "granflow DEM calibration, cross-validation (μ = %s left out)"\n\n[data]\nleave_out_mu = [%s]\n' \
        "$here" "$mu" "$mu" > $form
    "$g" calibrate fit "$data" --form $form --out $cv/cross-validation-mu-$mu.toml \
        --report $here/cross-validation-mu-$mu
    grep '^| left out' $here/cross-validation-mu-$mu/acceptance.md |
        sed "s/^| left out (cross-validation) /| $mu | ${mus[$((k - 1))]}, ${mus[$((k + 1))]} /" >> $between
done
cat $between
# Between the lines at the shipped spacing: DEM runs at μ = 0.075, 0.25, 0.6 (midpoints.toml)
# joined to the dataset and left out of the same fit (form-midpoints.toml), so that its ten
# lines are the shipped closure's and the midpoints are predicted by its interpolation.
if [ -f $here/midpoints/dem-data.csv ]; then
    joined=$cv/with-midpoints.csv
    { cat "$data"; grep -v '^#' $here/midpoints/dem-data.csv | tail -n +2; } > $joined
    "$g" calibrate fit $joined --form $here/form-midpoints.toml --out $cv/midpoints.toml \
        --report $here/cross-validation-midpoints
    grep '^| left out' $here/cross-validation-midpoints/acceptance.md
fi

# The cases with the calibrated closure beside the closure they ship with (GD99 with the
# friction the case needs) and plain GD99, at the case's restitution (e = 0.9) and μ = 0
# (closure_overrides.material moves the calibrated closure along its tables; GD99 has
# e = 0.9, μ = 0 already).
# A closure without a steady state is a result, not a failure of this script.
run() { "$g" compare "$@" || echo "compare $1: no closure reached a steady state"; }
run cases/chute/garzo-dufty.toml --closure $closure --closure closures/garzo-dufty-frictional.toml \
    --closure closures/garzo-dufty.toml --set closure_overrides.material.e=0.9 \
    --set closure_overrides.material.mu=0 --out $here/compare/chute-garzo-dufty
run cases/shear-cell/couette-gravity.toml --closure $closure --closure closures/garzo-dufty-c0.toml \
    --closure closures/garzo-dufty.toml --set closure_overrides.material.e=0.9 \
    --set closure_overrides.material.mu=0 --out $here/compare/couette-gravity

# The N-check (N = 4000 against the sweep's 2000), once its runs are there (n-check.toml).
if [ -f $here/n-check/dem-data.csv ]; then python3 $here/n-check.py > $here/n-check.md; fi
if [ -f $here/n-check-long/dem-data.csv ]; then
    python3 $here/n-check.py n-check-long > $here/n-check-long.md
fi
python3 $here/dilute-usf.py $here/runs "$g" > $here/dilute-usf.md
cat $here/dilute-usf.md
