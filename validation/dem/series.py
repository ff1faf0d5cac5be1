#!/usr/bin/env python3
"""Seed-averaged time series of a comparison point for the figures `<point>-series.svg`.

Each run's Θ, p and τ are averaged over bins of one strain unit, then the bins are averaged
over the runs that reach them (e.g. LAMMPS dilute seeds 20261215/17 stop at strain 60). Writes
series/<point>_{granflow,lammps}.csv with granflow's timeseries.csv column names, which
`granflow dem plot` reads (G = target/release/granflow):

  $G dem run cases/dem/dilute-3d.toml --set seed=11 --set run.initial_theta=1 \
      --out out/dilute-cold                      # the cold start the earlier comparison had
  python3 validation/dem/series.py dilute --granflow out/dilute-s*/timeseries.csv \
      --granflow-cold out/dilute-cold/timeseries.csv
  python3 validation/dem/series.py reference --granflow out/ref/timeseries.csv
  cd validation/dem/series
  $G dem plot dilute_lammps.csv dilute_granflow.csv --block 0 --label "LAMMPS (6 runs)" \
      --label "granflow (8 runs)" --out ../dilute-series.svg \
      --title "Dilute point φ = 0.1, e = 0.9, μ = 0, N = 4000, Θ₀ = 6.3: seed means per unit strain"
  $G dem plot dilute_granflow_cold_start.csv dilute_granflow.csv --quantity theta --block 0 \
      --label "granflow, Θ₀ = 1 (seed 11)" --label "granflow, Θ₀ = 6.3 (8 runs)" \
      --title "Dilute point: a cold start needs ~25 strain units" --out ../dilute-cold-start.svg
  $G dem plot reference_lammps.csv reference_granflow.csv --block 5 --label "LAMMPS (2 runs)" \
      --label "granflow (1 run)" --out ../reference-series.svg \
      --title "Reference point φ = 0.58, μ = 0.5, N = 4000: means over 5 strain units"

The LAMMPS series are lammps/raw/<point>_seed*/ave_<point>.dat (fix ave/time over 1000 steps:
step, strain, theta, p, tau, ...). Standard library only.
"""
import argparse
import csv
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
QUANTITIES = ["theta", "p", "shear_stress"]


def binned(rows):
    """{bin: {quantity: mean}} over one-strain bins of (strain, {quantity: value}) rows."""
    acc = {}
    for strain, vals in rows:
        b = math.floor(strain)
        s = acc.setdefault(b, {q: [0.0, 0] for q in QUANTITIES})
        for q in QUANTITIES:
            s[q][0] += vals[q]
            s[q][1] += 1
    # a bin the run only touches (its last sample just past the end) is dropped
    full = max(s[QUANTITIES[0]][1] for s in acc.values())
    return {b: {q: v[0] / v[1] for q, v in s.items()} for b, s in acc.items() if s[QUANTITIES[0]][1] * 2 >= full}


def granflow_rows(path):
    with open(path) as f:
        for r in csv.DictReader(line for line in f if not line.startswith("#")):
            yield float(r["strain"]), {q: float(r[q]) for q in QUANTITIES}


def lammps_rows(path):
    # columns: step strain_sample theta p tau ...; the strain is the window's middle
    for line in open(path):
        if line.strip() and not line.startswith("#"):
            c = line.split()
            yield float(c[1]), {"theta": float(c[2]), "p": float(c[3]), "shear_stress": float(c[4])}


def write_mean(runs, dest):
    """Average the runs' bins (over the runs that have each bin) and write a CSV."""
    bins = sorted(set().union(*runs))
    dest.parent.mkdir(parents=True, exist_ok=True)
    with open(dest, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["strain", "runs"] + QUANTITIES)
        for b in bins:
            have = [r[b] for r in runs if b in r]
            w.writerow([b + 0.5, len(have)] + [f"{sum(h[q] for h in have) / len(have):.6g}" for q in QUANTITIES])
    print(f"wrote {dest} ({len(runs)} runs, strain {bins[0]}–{bins[-1] + 1})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("point", choices=["reference", "dilute"])
    ap.add_argument("--granflow", nargs="+", required=True, help="timeseries.csv of granflow's runs")
    ap.add_argument("--granflow-cold", nargs="*", default=[], help="timeseries.csv of cold-started runs")
    ap.add_argument("--out", default=str(HERE / "series"))
    a = ap.parse_args()
    out = Path(a.out)
    write_mean([binned(granflow_rows(p)) for p in a.granflow], out / f"{a.point}_granflow.csv")
    if a.granflow_cold:
        write_mean([binned(granflow_rows(p)) for p in a.granflow_cold], out / f"{a.point}_granflow_cold_start.csv")
    lam = sorted((HERE / "lammps" / "raw").glob(f"{a.point}_seed*/ave_{a.point}.dat"))
    write_mean([binned(lammps_rows(p)) for p in lam], out / f"{a.point}_lammps.csv")


if __name__ == "__main__":
    main()
