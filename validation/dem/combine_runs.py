#!/usr/bin/env python3
"""Combine independent granflow DEM runs (different seeds) into one comparison file.

For each quantity: the inverse-variance mean of the runs' means and its error, the runs'
chi2 per degree of freedom about that mean (about 1 when the single-run error bars are right),
and the between-runs standard error sd/sqrt(n), which needs no single-run error bar at all.
The layout follows lammps/parse_lammps.py (top-level `k`, `k_err`, `k_runs_chi2_per_dof`,
and `runs`: [{seed, window, results}]), so compare.py treats both codes alike.
Standard library only.  Usage: combine_runs.py OUT.json RUN_SUMMARY.json [...]
"""
import json
import math
import statistics
import sys
from pathlib import Path

KEYS = ["theta", "p", "shear_stress", "stress_ratio", "theta_rot", "z"]


def main():
    out, files = Path(sys.argv[1]), [Path(f) for f in sys.argv[2:]]
    runs = [json.loads(f.read_text()) for f in files]
    combined = {
        "what": "granflow DEM, independent runs of one case combined (combine_runs.py)",
        "runs": [],
        "provenance": runs[0].get("provenance", {}),
    }
    for f, r in zip(files, runs):
        combined["runs"].append({
            "file": f.name,
            "seed": r["inputs"]["seed"],
            "window": {"strain_min": r["strain_window"][0], "strain_max": r["strain_window"][1]},
            "results": {k: r[k] for k in KEYS} | {k + "_err": r[k + "_err"] for k in KEYS},
        })
    for k in KEYS:
        x = [r[k] for r in runs]
        w = [1.0 / r[k + "_err"] ** 2 if r[k + "_err"] > 0 else 0.0 for r in runs]
        if sum(w) == 0:
            continue
        mean = sum(wi * xi for wi, xi in zip(w, x)) / sum(w)
        combined[k] = mean
        combined[k + "_err"] = 1.0 / math.sqrt(sum(w))
        if len(x) > 1:
            chi2 = sum(wi * (xi - mean) ** 2 for wi, xi in zip(w, x))
            combined[k + "_runs_chi2_per_dof"] = chi2 / (len(x) - 1)
            combined[k + "_between_runs_err"] = statistics.stdev(x) / math.sqrt(len(x))
    out.write_text(json.dumps(combined, indent=1) + "\n")
    for k in KEYS:
        if k in combined:
            print(f"{k:14s} {combined[k]:.6g} ± {combined[k + '_err']:.3g}  chi2/dof "
                  f"{combined.get(k + '_runs_chi2_per_dof', float('nan')):.2f}  between-runs ± "
                  f"{combined.get(k + '_between_runs_err', float('nan')):.3g}")


if __name__ == "__main__":
    main()
