#!/usr/bin/env python3
"""granflow DEM vs LAMMPS (and, at the dilute point, vs Garzo-Dufty): issue 3, item 4.

Inputs (all relative to this directory):
  lammps/results_{reference,dilute}.json   LAMMPS runs, parsed by lammps/parse_lammps.py
  granflow_{reference,dilute}-3d.json      granflow DEM summaries with keys p, p_err,
                                           shear_stress, shear_stress_err, stress_ratio,
                                           stress_ratio_err, theta, theta_err (the dilute one
                                           combines granflow_dilute_runs/ by combine_runs.py)
Garzo-Dufty: `target/release/granflow closure shear --closure closures/garzo-dufty.toml
  --phi 0.1 --e 0.9 --format json`, run from the repository root (--granflow and --closure
  point elsewhere, e.g. at another build).

For each quantity: the difference in units of the combined error sigma = sqrt(err_g^2 + err_l^2)
and pass if |difference| <= 3 sigma. Against Garzo-Dufty the relative differences of Theta*,
p* and the stress ratio are reported as measured (nothing tuned); the issue expects the stress
ratio within a few per cent and allows Theta*, p* of both DEM codes to sit below the
Navier-Stokes-order theory. Writes the markdown to compare_output.md and prints it.
Standard library only.
"""
import argparse
import datetime
import json
import math
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RHO_S = 6.0 / math.pi  # m = 1, d = 1
GDOT = 1.0
D = 1.0
N_SIGMA = 3.0
QUANTITIES = [  # (label, granflow key, LAMMPS key): the four the issue asks to agree
    ("p", "p", "p"),
    ("shear stress -σ_xy", "shear_stress", "shear_stress"),
    ("stress ratio τ/p", "stress_ratio", "stress_ratio"),
    ("Θ", "theta", "theta"),
]
EXTRA = [  # compared and judged the same way when both codes report them; not in the summary count
    ("Θ_rot = Σ I ω²/(3Nm) (LAMMPS's; granflow's + I Ω²/3m)", "theta_rot", "theta_rot"),
    ("Z (contacts/particle, rattlers incl.)", "z", "Z"),
]
POINTS = [
    ("reference", "reference (φ = 0.58, μ = 0.5, e = 0.883)", "granflow_reference-3d.json"),
    ("dilute", "dilute (φ = 0.1, μ = 0, e = 0.9)", "granflow_dilute-3d.json"),
]
# granflow's Θ_rot = Σ I|ω − Ω|²/(3Nm) subtracts the spin Ω = γ̇/2 of the mean flow, LAMMPS's
# does not: with a mean spin Ω (friction couples spins to the flow) the two differ by
# I Ω²/(3m) = (d²/10)(γ̇/2)²/3 for spheres. Only compared where LAMMPS reports it (μ > 0; at
# μ = 0 spins never change and the dilute point has no rotational temperature to compare).
THETA_ROT_SHIFT = 0.1 * D**2 * (GDOT / 2) ** 2 / 3
GD_EXE = "target/release/granflow"
GD_CLOSURE = "closures/garzo-dufty.toml"
GD_ARGS = ["--phi", "0.1", "--e", "0.9", "--format", "json"]


def load(path):
    """JSON file or (None, reason)."""
    if not path.exists():
        return None, f"missing `{path.relative_to(ROOT)}`"
    try:
        return json.loads(path.read_text()), None
    except json.JSONDecodeError as err:
        return None, f"`{path.relative_to(ROOT)}` is not valid JSON ({err})"


def value(summary, key):
    """(mean, err) from a summary: keys at the top level or in a `results` object. For several
    runs combined, the error is scaled by sqrt(chi2/dof) of the runs about their mean when that
    exceeds 1 (the Particle Data Group's scale factor: single-run error bars that are too small
    for the observed scatter are widened, never narrowed)."""
    for d in (summary, summary.get("results", {})):
        if key in d and key + "_err" in d:
            scale = math.sqrt(max(1.0, float(d.get(key + "_runs_chi2_per_dof", 1.0))))
            return float(d[key]), float(d[key + "_err"]) * scale
    return None


def between_runs(summary, key):
    """(mean, sd/sqrt(n)) of the independent runs' means, or None for fewer than two runs: an
    error bar that uses no single-run error estimate at all."""
    xs = [r["results"][key] for r in (summary or {}).get("runs", []) if key in r.get("results", {})]
    if len(xs) < 2:
        return None
    return statistics.mean(xs), statistics.stdev(xs) / math.sqrt(len(xs))


def fmt(v):
    return "—" if v is None else f"{v[0]:.5g} ± {v[1]:.2g}"


def dem_table(lines, point, title, gfile):
    lam, lam_why = load(HERE / "lammps" / f"results_{point}.json")
    gra, gra_why = load(HERE / gfile)
    lines += [f"### {title}", ""]
    for why in (lam_why, gra_why):
        if why:
            lines.append(f"- {why}: those columns are empty.")
    if lam:
        wins = ", ".join(f"seed {r['seed']}: strain {r['window']['strain_min']:.1f}–{r['window']['strain_max']:.1f}"
                         for r in lam.get("runs", []))
        lines.append(f"- LAMMPS {lam['lammps_version']}, {len(lam.get('runs', []))} independent run(s) combined ({wins}).")
    if gra:
        prov = gra.get("provenance", {})
        if gra.get("runs"):
            wins = ", ".join(f"seed {r['seed']}: strain {r['window']['strain_min']:.1f}–{r['window']['strain_max']:.1f}"
                             for r in sorted(gra["runs"], key=lambda r: r["seed"]))
            first = " ".join(prov.get("command", [])) if isinstance(prov, dict) else ""
            lines.append(f"- {prov.get('program', 'granflow')}, {len(gra['runs'])} independent run(s) combined ({wins}); "
                         f"one of them: `{first}`.")
        elif isinstance(prov, dict) and prov.get("program"):
            lines.append(f"- {prov['program']}" + (f", `{' '.join(prov['command'])}`" if prov.get("command") else "") + ".")
        lacking = [k for _, k, _ in QUANTITIES if value(gra, k) is None]
        if lacking:
            lines.append(f"- `{gfile}` lacks {', '.join(f'`{k}`/`{k}_err`' for k in lacking)}.")
    lines += ["", "| quantity | granflow ± err | LAMMPS ± err | rel. diff | diff / σ | within 3σ | diff / σ between runs |",
              "|---|---|---|---|---|---|---|"]
    verdicts = []
    for label, gkey, lkey in QUANTITIES + EXTRA:
        g = value(gra, gkey) if gra else None
        l = value(lam, lkey) if lam else None
        if (gkey, lkey) in [(k, q) for _, k, q in EXTRA] and g is None and l is None:
            continue
        if gkey == "theta_rot":
            if l is None:
                continue
            g = g and (g[0] + THETA_ROT_SHIFT, g[1])
        if g and l:
            sigma = math.hypot(g[1], l[1])
            z = (g[0] - l[0]) / sigma if sigma > 0 else math.inf
            ok = abs(z) <= N_SIGMA
            if (label, gkey, lkey) in QUANTITIES:
                verdicts.append(ok)
            rel = f"{100 * (g[0] - l[0]) / l[0]:+.2f} %"
            gb, lb = between_runs(gra, gkey), between_runs(lam, lkey)
            zb = "—"
            if gb and lb and math.hypot(gb[1], lb[1]) > 0:
                zb = f"{(gb[0] - lb[0]) / math.hypot(gb[1], lb[1]):+.2f} ({len(gra['runs'])} + {len(lam['runs'])} runs)"
            lines.append(f"| {label} | {fmt(g)} | {fmt(l)} | {rel} | {z:+.2f} | {'pass' if ok else 'FAIL'} | {zb} |")
        else:
            lines.append(f"| {label} | {fmt(g)} | {fmt(l)} | — | — | n/a | — |")
    lines.append("")
    return lam, gra, verdicts


def garzo_dufty(exe, closure):
    """Closure prediction at the dilute point as (state, command), or (None, reason)."""
    cmd = [exe, "closure", "shear", "--closure", closure] + GD_ARGS
    shown = f"`{' '.join(cmd)}`"
    if not (ROOT / exe).exists():
        return None, f"`{exe}` not built (run `cargo build --release`)"
    try:
        run = subprocess.run([str(ROOT / exe)] + cmd[1:], cwd=ROOT, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as err:
        return None, f"{shown} could not run ({err})"
    if run.returncode != 0:
        msg = (run.stderr.strip().splitlines() or ["no message"])[0]
        return None, f"{shown} failed (exit {run.returncode}): {msg}"
    try:
        out = json.loads(run.stdout)
    except json.JSONDecodeError:
        return None, f"{shown} did not print JSON"
    # one state per --phi value: a list of one, or the object itself
    state = out[0] if isinstance(out, list) and out else out
    if not isinstance(state, dict):
        return None, f"{shown} printed JSON without a state object"
    return (state, shown), None


def starred(summary, key):
    """Theta*, p*, stress ratio (mean, err) from a DEM summary, scaled with rho_s = 6/pi, d = 1, gdot = 1."""
    if summary is None:
        return None
    if key == "theta_star":
        v = value(summary, "theta")
        return None if v is None else (v[0] / (GDOT * D) ** 2, v[1] / (GDOT * D) ** 2)
    if key in ("p_star", "tau_star"):
        v = value(summary, "p" if key == "p_star" else "shear_stress")
        s = RHO_S * D**2 * GDOT**2
        return None if v is None else (v[0] / s, v[1] / s)
    return value(summary, key)


def gd_table(lines, lam, gra, exe, closure):
    lines += ["### dilute point vs Garzó–Dufty (closure library)", ""]
    got, why = garzo_dufty(exe, closure)
    if got is None:
        lines += [f"- {why}: comparison not made.", ""]
        return
    gd, shown = got
    lines += [f"- {shown}: g0 = {gd.get('g0')}, I = {gd.get('inertial_number')}.",
              "- relative difference (DEM − GD)/GD, with the DEM error bar as a relative error.", "",
              "| quantity | Garzó–Dufty | granflow DEM | granflow vs GD | LAMMPS | LAMMPS vs GD |",
              "|---|---|---|---|---|---|"]
    for label, key in [("Θ*", "theta_star"), ("p*", "p_star"), ("τ*", "tau_star"), ("stress ratio", "stress_ratio")]:
        ref = gd.get(key)
        cells = [label, "—" if ref is None else f"{ref:.5g}"]
        for summ in (gra, lam):
            v = starred(summ, key)
            cells.append(fmt(v))
            cells.append("—" if (v is None or not ref) else
                         f"{100 * (v[0] - ref) / ref:+.2f} % ± {100 * v[1] / abs(ref):.2f} %")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--granflow", default=GD_EXE, help=f"granflow binary, relative to the repository root (default {GD_EXE})")
    ap.add_argument("--closure", default=GD_CLOSURE, help=f"Garzó–Dufty closure file (default {GD_CLOSURE})")
    a = ap.parse_args()
    lines = ["# granflow DEM vs LAMMPS: shear-cell comparison", "",
             f"Generated by `validation/dem/compare.py` on {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC. "
             "σ = √(err_granflow² + err_LAMMPS²) with each code's own standard error over its steady "
             "window (the larger of the block and autocorrelation estimates; runs with different seeds "
             "combined by inverse-variance weights, the error widened by √(χ²/dof) of the runs when "
             f"> 1; see lammps/README.md); pass = |diff| ≤ {N_SIGMA:g}σ. The last column uses instead the "
             "scatter of the independent runs' means, sd/√n for each code, which relies on no "
             "single-run error estimate (few runs: a rough check). The summary counts p, shear "
             "stress, stress ratio and Θ; Θ_rot and Z are shown for information.", ""]
    all_ok = []
    dilute = None
    for point, title, gfile in POINTS:
        lam, gra, ok = dem_table(lines, point, title, gfile)
        all_ok += ok
        if point == "dilute":
            dilute = (lam, gra)
    gd_table(lines, *dilute, a.granflow, a.closure)
    n_done = len(all_ok)
    lines.append(f"**Summary:** {sum(all_ok)} of {n_done} DEM comparisons within {N_SIGMA:g}σ"
                 + ("" if n_done == 2 * len(QUANTITIES) else f" ({2 * len(QUANTITIES) - n_done} not made: inputs missing)")
                 + ".")
    text = "\n".join(lines) + "\n"
    (HERE / "compare_output.md").write_text(text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
