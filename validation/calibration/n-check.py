#!/usr/bin/env python3
"""The N-check of issue 12: N = 4000 (n-check/dem-data.csv) against the sweep's N = 2000
(dem-data.csv) at the same (e, μ, φ): the difference of Θ*, p*, τ/p in units of the combined
standard error of the two window averages (pass: |difference| ≤ 2σ), as a Markdown table.
With a folder argument, both sizes come from that folder's dataset (n-check-long/: N = 2000
and 4000 over the same longer window).
    python3 validation/calibration/n-check.py > validation/calibration/n-check.md   (run.sh)
    python3 validation/calibration/n-check.py n-check-long > validation/calibration/n-check-long.md"""
import csv
import sys, math, os

here = os.path.dirname(os.path.abspath(__file__))


def rows(name):
    with open(os.path.join(here, name)) as f:
        return list(csv.DictReader(l for l in f if not l.startswith('#')))


if len(sys.argv) > 1:
    both = rows(os.path.join(sys.argv[1], 'dem-data.csv'))
    big, small = [r for r in both if r['n'] == '4000'], both
else:
    big, small = rows('n-check/dem-data.csv'), rows('dem-data.csv')
print("| e | μ | φ | quantity | N = 2000 | N = 4000 | difference | / σ | steady (2000, 4000) |")
print("|---|---|---|---|---|---|---|---|---|")
for b in big:
    s = next((r for r in small if r['mu'] == b['mu'] and r['e'] == b['e']
              and abs(float(r['phi']) - float(b['phi'])) < 1e-6 and r['n'] == '2000'), None)
    if s is None:
        sys.stderr.write(f"n-check.py: no N = 2000 run at e = {b['e']}, mu = {b['mu']}, "
                         f"phi = {b['phi']} in the N = 2000 dataset; skipped\n")
        continue
    for q in ['theta_star', 'p_star', 'stress_ratio']:
        m1, e1, m2, e2 = (float(s[q]), float(s[q + '_err']), float(b[q]), float(b[q + '_err']))
        print(f"| {b['e']} | {b['mu']} | {float(b['phi']):.3f} | {q} | {m1:.4g} ± {e1:.2g} | "
              f"{m2:.4g} ± {e2:.2g} | {100 * (m2 - m1) / m1:+.2f} % | {(m2 - m1) / math.hypot(e1, e2):+.2f} | "
              f"{s['steady']}, {b['steady']} |")
