#!/usr/bin/env python3
"""The dilute finding of the calibration (validation/calibration/README.md, "Dilute temperature").

Frictionless DEM runs of the sweep beside Garzó–Dufty 1999 (Navier–Stokes order) and the Grad
13-moment solution of the Boltzmann equation for steady uniform shear flow (USF) of inelastic
hard spheres, the solution Santos, Garzó & Dufty, PRE 69, 061303 (2004) extend to the Enskog
equation. With the collision frequency ν0 = p/η0 (η0 = (5/16d²)√(mT/π)), the reduced
cooling rate ζ* = (5/12)(1 − e²) and the Grad collision frequency of the stress
ν* = (1 + e)(3 − e)/4 (3D), the pressure-tensor balance of steady USF,
  0 = −ν (P_yy − p) − ζ p,   a P_yy = −ν P_xy,   2 a P_xy = −3 ζ p,
gives P_yy/p = 1 − ζ*/ν* and a*² = (3/2) ζ* ν*²/(ν* − ζ*), while Navier–Stokes
(P_xy = −η_NS a, η_NS* = 1/(ν* − ζ*/2), P_yy = p) gives a*² = (3/2) ζ* (ν* − ζ*/2).
T ∝ 1/a*² at fixed γ̇, so Θ_Grad/Θ_NS = (ν* − ζ*/2)(ν* − ζ*)/ν*².

Reads the run records (runs/<hash>/run.json) of the sweep, asks granflow for GD99, prints a
Markdown table and writes dilute-usf.svg (DEM/GD99 temperature ratio against φ).

  python3 validation/calibration/dilute-usf.py [RUNS_DIR] [GRANFLOW]
"""
import glob
import json
import math
import os
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
runs = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "runs")
granflow = sys.argv[2] if len(sys.argv) > 2 else os.path.join(here, "../../target/release/granflow")
gd_file = os.path.join(here, "../../closures/garzo-dufty.toml")


def grad(e):
    """(ν*, ζ*, Θ_Grad/Θ_NS, P_yy/p, a*_Grad) of dilute 3D steady USF."""
    nu = (1 + e) * (3 - e) / 4
    zeta = 5 / 12 * (1 - e * e)
    ratio = (nu - zeta / 2) * (nu - zeta) / nu**2
    a = math.sqrt(1.5 * zeta * nu**2 / (nu - zeta))
    return nu, zeta, ratio, 1 - zeta / nu, a


def gd99(phi, e):
    out = subprocess.run(
        [granflow, "closure", "shear", "--closure", gd_file, "--phi", str(phi), "--e", str(e),
         "--format", "csv"],
        check=True, capture_output=True, text=True).stdout
    rows = [l for l in out.splitlines() if l and not l.startswith("#")]
    head = rows[0].split(",")
    vals = dict(zip(head, map(float, rows[1].split(","))))
    return vals["theta_star"], vals["g0"]


points = []
for f in glob.glob(os.path.join(runs, "*", "run.json")):
    r = json.load(open(f))
    s = r["summary"]
    ov = dict(o.split("=", 1) for o in r["overrides"]) if isinstance(r["overrides"], list) else r["overrides"]
    mu = float(ov.get("contact.mu", 0.0))
    e = float(ov.get("contact.restitution", 0.9))
    if mu != 0.0 or s["n"] != 2000:
        continue
    points.append((e, s["phi"], s, r["steady"]))
points.sort(key=lambda p: (p[0], p[1]))

print("| e | φ | Θ* DEM | Θ* GD99 | DEM/GD99 | Θ_Grad/Θ_NS (dilute) | P_yy/p DEM | P_zz/p DEM | P_xx/p DEM | P_yy/p Grad | a* DEM | a* Grad | λ/d | L/λ |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
series = {}
for e, phi, s, steady in points:
    t_gd, chi = gd99(phi, e)
    nu, zeta, ratio, pyy_grad, a_grad = grad(e)
    pt = s["pressure_tensor"]
    p = s["p"]
    # Units d = m = 1, γ̇ = 1: n = 6φ/π; the Enskog collision frequency χ ν0, ν0 = (16/5) n √(πΘ).
    n = 6 * phi / math.pi
    a_dem = 1 / (chi * 16 / 5 * n * math.sqrt(math.pi * s["theta_star"]))
    # Mean free path of hard spheres, Enskog: λ = 1/(√2 π n d² χ); Lees–Edwards box edge L.
    lam = 1 / (math.sqrt(2) * math.pi * n * chi)
    box = (s["n"] * math.pi / 6 / phi) ** (1 / 3)
    ratio_dem = s["theta_star"] / t_gd
    series.setdefault(e, []).append((phi, ratio_dem, s["theta_star_err"] / t_gd))
    if phi <= 0.3:
        print(f"| {e} | {phi:.2f} | {s['theta_star']:.3f} ± {s['theta_star_err']:.3f} | {t_gd:.3f} | {ratio_dem:.3f} | {ratio:.3f} | "
              f"{pt['yy'] / p:.3f} | {pt['zz'] / p:.3f} | {pt['xx'] / p:.3f} | {pyy_grad:.3f} | {a_dem:.3f} | {a_grad:.3f} | {lam:.2f} | {box / lam:.1f} |")

# Figure: DEM/GD99 against φ per e, the dilute Grad/NS ratio as a marker at φ → 0.
W, H, L, R, T, B = 640, 420, 70, 20, 30, 55
x0, x1, y0, y1 = 0.0, 0.65, 0.5, 1.6


def X(v):
    return L + (v - x0) / (x1 - x0) * (W - L - R)


def Y(v):
    return H - B - (v - y0) / (y1 - y0) * (H - T - B)


col = {0.7: "#c0392b", 0.9: "#2471a3"}
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="13">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<clipPath id="box"><rect x="{L}" y="{T}" width="{W - L - R}" height="{H - T - B}"/></clipPath>',
       f'<line x1="{L}" y1="{Y(1)}" x2="{W - R}" y2="{Y(1)}" stroke="#888" stroke-dasharray="4 3"/>']
for k in range(0, 7):
    v = k * 0.1
    svg.append(f'<line x1="{X(v)}" y1="{H - B}" x2="{X(v)}" y2="{H - B + 5}" stroke="black"/>'
               f'<text x="{X(v)}" y="{H - B + 20}" text-anchor="middle">{v:.1f}</text>')
for k in range(0, 12):
    v = 0.5 + 0.1 * k
    svg.append(f'<line x1="{L - 5}" y1="{Y(v)}" x2="{L}" y2="{Y(v)}" stroke="black"/>'
               f'<text x="{L - 8}" y="{Y(v) + 4}" text-anchor="end">{v:.1f}</text>')
svg.append(f'<rect x="{L}" y="{T}" width="{W - L - R}" height="{H - T - B}" fill="none" stroke="black"/>')
svg.append(f'<text x="{(L + W - R) / 2}" y="{H - 12}" text-anchor="middle">φ</text>')
svg.append(f'<text x="18" y="{(T + H - B) / 2}" text-anchor="middle" transform="rotate(-90 18 {(T + H - B) / 2})">Θ* DEM / Θ* GD99 (μ = 0)</text>')
for i, (e, pts) in enumerate(sorted(series.items())):
    c = col.get(e, "black")
    path = " ".join(f"{X(p):.1f},{Y(r):.1f}" for p, r, _ in pts)
    svg.append(f'<g clip-path="url(#box)"><polyline points="{path}" fill="none" stroke="{c}"/>')
    for p, r, s in pts:
        svg.append(f'<circle cx="{X(p):.1f}" cy="{Y(r):.1f}" r="3" fill="{c}"/>'
                   f'<line x1="{X(p):.1f}" y1="{Y(r - s):.1f}" x2="{X(p):.1f}" y2="{Y(r + s):.1f}" stroke="{c}"/>')
    svg.append("</g>")
    g = grad(e)[2]
    svg.append(f'<path d="M {X(0) + 2} {Y(g)} l 10 -6 v 12 z" fill="{c}"/>')
    svg.append(f'<text x="{L + 12}" y="{T + 20 + 18 * i}" fill="{c}">e = {e}: DEM/GD99 (dots, ±1σ); dilute Grad/NS = {g:.3f} (◀ at φ → 0)</text>')
svg.append("</svg>")
open(os.path.join(here, "dilute-usf.svg"), "w").write("\n".join(svg) + "\n")
# The table on stdout is dilute-usf.md (run.sh); the file note goes to stderr.
print(f"wrote {os.path.join(here, 'dilute-usf.svg')}", file=sys.stderr)
