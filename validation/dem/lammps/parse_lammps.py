#!/usr/bin/env python3
"""Block-average the LAMMPS shear-cell output into results_<point>.json.

Reads the fix ave/time files written by in.reference / in.dilute (ave_<point>.dat: one row per
output interval, each the mean of the samples in that interval; contacts_<point>.dat: Z) and the
log (LAMMPS version, loop times). Each quantity's mean is the mean over the steady window
[strain_min, strain_max]. Two standard errors are computed and the larger is reported as *_err:
  - block: the window split into n_blocks contiguous blocks, sd(block means)/sqrt(n_blocks)
    (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989));
  - autocorrelation: sqrt(2 tau_int var/n) with the integrated autocorrelation time tau_int
    summed up to Sokal's self-consistent window k >= 6 tau_int (Sokal, "Monte Carlo methods in
    statistical mechanics", 1996, sec. 3), capped at n/4 lags.
The block error for other block counts is stored too: where it still grows with the block length
the samples are correlated over a large part of the window and the error is a lower bound.
The stress ratio is the ratio of window means, its error from the block ratios.

Sign convention: LAMMPS reports the pressure tensor P = sum m c c/V + sum r f/V (positive in
compression); the shear stress is tau = -P_xy, positive for a positive shear rate.

Standard library only.
Usage: parse_lammps.py POINT RUN_DIR [RUN_DIR ...] --strain-min A [--strain-max B] [--n-blocks 10]
(several RUN_DIRs: independent runs with different seeds, combined by inverse-variance weights)
"""
import argparse
import json
import math
import re
import statistics
import sys
from pathlib import Path

RHO_S = 6.0 / math.pi  # solid density: m = 1, d = 1
D = 1.0
GDOT = 1.0
N_ATOMS = 4000

# point -> parameters that produced the run (mirrors the input scripts; provenance)
PARAMS = {
    "reference": {
        "input": "in.reference", "N": 4000, "d": 1.0, "m": 1.0, "rho_s": RHO_S, "phi": 0.58,
        "mu": 0.5, "k_n": 2.0e5, "k_t": 2.0e5 * 2.0 / 7.0,
        "gamma_n_lammps": 50.0, "gamma_t_lammps": 25.0,
        "damping_convention": "F_damp = m_eff*gamma*v (LAMMPS); force-per-velocity gamma = m_eff*gamma_lammps = 25 (normal), 12.5 (tangential) for m_eff = 1/2",
        "e": 0.883132984295725, "t_c": 0.0049711793850625635, "dt": 2.0e-4, "shear_rate": 1.0,
        "normal_force_clamped_nonnegative": False,
    },
    "dilute": {
        "input": "in.dilute", "N": 4000, "d": 1.0, "m": 1.0, "rho_s": RHO_S, "phi": 0.1,
        "mu": 0.0, "k_n": 2.0e5, "k_t": 2.0e5 * 2.0 / 7.0,
        "gamma_n_lammps": 42.39785712414847, "gamma_t_lammps": 21.198928562074236,
        "damping_convention": "F_damp = m_eff*gamma*v (LAMMPS); force-per-velocity gamma_n = m_eff*gamma_n_lammps = 21.19892856",
        "e": 0.9, "t_c": 0.004970086830063696, "dt": 9.940173660127392e-05, "shear_rate": 1.0,
        "normal_force_clamped_nonnegative": False,
    },
}

COLUMNS = ["step", "strain", "theta", "p", "tau", "pxx", "pyy", "pzz", "pxy", "pxz", "pyz"]


def read_rows(path):
    rows = []
    for line in Path(path).read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        rows.append([float(v) for v in line.split()])
    return rows


def block_stats(values, n_blocks):
    """Window mean and the standard error of n_blocks contiguous block means."""
    n = len(values) // n_blocks
    if n < 1:
        raise SystemExit(f"only {len(values)} samples in the window, cannot make {n_blocks} blocks")
    blocks = [statistics.fmean(values[i * n:(i + 1) * n]) for i in range(n_blocks)]
    return statistics.fmean(values[: n * n_blocks]), statistics.stdev(blocks) / math.sqrt(n_blocks), blocks


def autocorr_stats(values):
    """(standard error, tau_int in samples) from the integrated autocorrelation time."""
    n = len(values)
    mean = statistics.fmean(values)
    var = statistics.pvariance(values, mean)
    if var == 0.0:
        return 0.0, 0.5
    dev = [v - mean for v in values]
    tau = 0.5
    for k in range(1, n // 4):
        tau += sum(dev[i] * dev[i + k] for i in range(n - k)) / ((n - k) * var)
        if k >= 6 * tau:
            break
    tau = max(tau, 0.5)
    return math.sqrt(2.0 * tau * var / n), tau


def analyse_run(point, run_dir, strain_min, strain_max, n_blocks):
    """Window means and errors of one LAMMPS run directory."""
    rows = read_rows(run_dir / f"ave_{point}.dat")
    ncol = len(rows[0])
    names = COLUMNS + (["theta_rot"] if ncol == len(COLUMNS) + 1 else [])
    data = {k: [r[i] for r in rows if strain_min <= r[1] <= strain_max] for i, k in enumerate(names)}
    if not data["step"]:
        sys.exit(f"{run_dir}: no rows in the strain window")

    # Z rows are keyed by step and written at the same interval; keep the same step range
    s0, s1 = min(data["step"]), max(data["step"])
    data["Z"] = [r[1] for r in read_rows(run_dir / f"contacts_{point}.dat") if s0 <= r[0] <= s1]

    res = {}
    other_blocks = [5, 10, 20, 40]
    row_strain = data["strain"][1] - data["strain"][0]
    for k in names[2:] + ["Z"]:
        mean, err, _ = block_stats(data[k], n_blocks)
        err_acf, tau = autocorr_stats(data[k])
        res[k] = mean
        res[k + "_err"] = max(err, err_acf)
        res[k + "_err_block"] = err
        res[k + "_err_autocorr"] = err_acf
        res[k + "_tau_int_strain"] = tau * row_strain
        res[k + "_err_by_n_blocks"] = {str(nb): block_stats(data[k], nb)[1] for nb in other_blocks if len(data[k]) >= 2 * nb}

    # shear stress tau = -P_xy; the stress ratio's error from the block ratios
    _, _, tb = block_stats(data["tau"], n_blocks)
    _, _, pb = block_stats(data["p"], n_blocks)
    ratios = [t / p for t, p in zip(tb, pb)]
    for suffix in ["", "_err", "_err_block", "_err_autocorr", "_tau_int_strain", "_err_by_n_blocks"]:
        res["shear_stress" + suffix] = res.pop("tau" + suffix)
    res["stress_ratio"] = res["shear_stress"] / res["p"]
    res["stress_ratio_err"] = statistics.stdev(ratios) / math.sqrt(n_blocks)

    log = (run_dir / f"log.{point}").read_text()
    # the log echoes commands after variable substitution, so the seed actually used is here
    seed = re.search(r"^displace_atoms\s+all random \S+ \S+ \S+ (\d+)", log, re.M)
    loops = [(float(t), int(st), int(n)) for t, st, n in
             re.findall(r"Loop time of ([\d.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", log)]
    shear_loop = loops[-1]
    return {
        "run_dir": run_dir.name,
        "seed": int(seed.group(1)) if seed else None,
        "lammps_version": re.search(r"^LAMMPS \((.*)\)", log, re.M).group(1),
        "window": {"strain_min": min(data["strain"]), "strain_max": max(data["strain"]),
                   "n_rows": len(data["step"]), "n_blocks": n_blocks,
                   "row_interval_steps": int(data["step"][1] - data["step"][0])},
        "shear_run_loop_seconds": shear_loop[0], "shear_run_steps": shear_loop[1],
        "particle_steps_per_second_shear_run_with_averaging": shear_loop[1] * shear_loop[2] / shear_loop[0],
        "results": res,
    }


def combine(runs):
    """Inverse-variance mean of independent runs, and chi^2/dof of the runs about it."""
    res = {}
    first = runs[0]["results"]
    for k in first:
        if k.endswith("_err") or k + "_err" not in first:
            continue
        xs = [r["results"][k] for r in runs]
        ws = [1.0 / r["results"][k + "_err"] ** 2 for r in runs]
        mean = sum(w * x for w, x in zip(ws, xs)) / sum(ws)
        res[k] = mean
        res[k + "_err"] = 1.0 / math.sqrt(sum(ws))
        if len(runs) > 1:
            res[k + "_runs_chi2_per_dof"] = sum(w * (x - mean) ** 2 for w, x in zip(ws, xs)) / (len(runs) - 1)
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("point", choices=sorted(PARAMS))
    ap.add_argument("run_dirs", type=Path, nargs="+", help="one directory per independent run (seed)")
    ap.add_argument("--strain-min", type=float, required=True)
    ap.add_argument("--strain-max", type=float, default=math.inf)
    ap.add_argument("--n-blocks", type=int, default=10)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()

    runs = [analyse_run(a.point, d, a.strain_min, a.strain_max, a.n_blocks) for d in a.run_dirs]
    res = combine(runs)
    # normal stress differences in the pressure-tensor convention: sigma_xx - sigma_yy = P_yy - P_xx
    # and sigma_yy - sigma_zz = P_zz - P_yy
    res["N1"] = res["pyy"] - res["pxx"]
    res["N2"] = res["pzz"] - res["pyy"]
    scale = RHO_S * D**2 * GDOT**2
    res["p_star"], res["p_star_err"] = res["p"] / scale, res["p_err"] / scale
    res["tau_star"], res["tau_star_err"] = res["shear_stress"] / scale, res["shear_stress_err"] / scale
    res["theta_star"], res["theta_star_err"] = res["theta"] / (GDOT * D) ** 2, res["theta_err"] / (GDOT * D) ** 2
    res["inertial_number"] = GDOT * D / math.sqrt(res["p"] / RHO_S)
    res["k_star"] = PARAMS[a.point]["k_n"] / (RHO_S * D**3 * GDOT**2)

    out = {
        "point": a.point,
        "code": "LAMMPS",
        "lammps_version": runs[0]["lammps_version"],
        "lammps_binary": "/usr/bin/lmp (Debian bookworm package lammps 20220106.git7586adbb6a+ds1-2+b2)",
        "parameters": PARAMS[a.point],
        "error_method": "per run: *_err = max(block standard error with n_blocks blocks, integrated-autocorrelation standard error), both kept as *_err_block, *_err_autocorr, and *_err_by_n_blocks for other block counts; stress_ratio_err from block ratios. results: inverse-variance mean of the independent runs (different seeds), *_runs_chi2_per_dof their scatter about it (about 1 if the error bars are right)",
        "stress_sign": "tau = -P_xy (LAMMPS pressure tensor), > 0 for positive shear rate",
        "theta_definition": "sum m|c|^2/(3 N m), c = v - gdot*(y - ylo) e_x (compute temp/deform, extra/dof 0)",
        "theta_rot_definition": "sum I|omega|^2/(3 N m), I = m d^2/10",
        "Z_definition": "contacts per particle (compute contact/atom: pairs with r < d), rattlers included",
        "results": res,
        "runs": runs,
    }
    dest = a.out or Path(__file__).resolve().parent / f"results_{a.point}.json"
    dest.write_text(json.dumps(out, indent=2) + "\n")
    print(f"{a.point}: {len(runs)} run(s) -> {dest}")
    for r in runs + [{"run_dir": "combined", "results": res, "window": None}]:
        w = r["window"]
        print(f" {r['run_dir']}" + (f": strain {w['strain_min']:.2f}-{w['strain_max']:.2f}" if w else ""))
        for k in ["p", "shear_stress", "stress_ratio", "theta", "theta_rot", "Z"]:
            q = r["results"]
            if k in q:
                extra = ""
                if k + "_err_block" in q:
                    extra = (f"  (block {q[k + '_err_block']:.3g}, autocorr {q[k + '_err_autocorr']:.3g},"
                             f" tau_int {q[k + '_tau_int_strain']:.2f} strain)")
                elif k + "_runs_chi2_per_dof" in q:
                    extra = f"  (runs chi2/dof {q[k + '_runs_chi2_per_dof']:.2f})"
                print(f"   {k:14s} {q[k]:.6g} +- {q[k + '_err']:.3g}{extra}")


if __name__ == "__main__":
    main()
