#!/usr/bin/env bash
# The speed benchmark of issue 3 in one command: the reference point (N = 4000, φ = 0.58, μ = 0.5,
# dt = 2e-4, γ̇ = 1) in granflow and in LAMMPS, one thread / rank and all cores, both timing the
# sheared steady state after strain 5; prints particle-steps per second and the ratios.
#   validation/dem/bench.sh [SCRATCH]     (default /tmp/granflow-bench; ≈ 3 min on two cores)
# Needs Debian's `lammps` package (/usr/bin/lmp, mpirun) and python3. The LAMMPS restart at
# strain 5 is made once in SCRATCH (`in.reference`, ≈ 30 s) and reused.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
L="$ROOT/validation/dem/lammps"
S="${1:-/tmp/granflow-bench}"
NP="$(nproc)"
export OMP_NUM_THREADS=1
command -v lmp >/dev/null || { echo "bench.sh: lmp not found (apt-get install lammps)" >&2; exit 1; }
mkdir -p "$S"
(cd "$ROOT" && cargo build --release --quiet)
cd "$S"
if [[ ! -f restart.reference ]]; then
  lmp -in "$L/in.reference" -var seed 20261216 -var strain_end 5 -log log.restart -screen none
fi
lmp -in "$L/in.bench" -log log.lammps_np1 -screen none
mpirun --allow-run-as-root --oversubscribe -np "$NP" lmp -in "$L/in.bench" -log "log.lammps_np$NP" -screen none
"$ROOT/target/release/granflow" dem bench "$ROOT/cases/dem/reference-3d.toml" --steps 20000 \
  --out "$S/granflow" > granflow.txt
python3 - "$NP" <<'PY'
import re, sys
np_all = int(sys.argv[1])
def lammps(log):
    m = re.search(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", open(log).read())
    t, procs, steps, atoms = float(m[1]), int(m[2]), int(m[3]), int(m[4])
    return atoms * steps / t, atoms * steps / (t * procs)  # wall; per CPU-second at full use
g = {}
for line in open("granflow.txt"):
    m = re.match(r"threads = (\d+): ([\d.eE+-]+) particle-steps/s wall, ([\d.eE+-]+) per CPU-second", line)
    if m:
        g[int(m[1])] = (float(m[2]), float(m[3]))
l = {1: lammps("log.lammps_np1"), np_all: lammps(f"log.lammps_np{np_all}")}
print(f"{'code':10} {'threads/ranks':>13} {'particle-steps/s':>18} {'per CPU-second':>16}")
for name, d in (("granflow", g), ("LAMMPS", l)):
    for k in sorted(d):
        print(f"{name:10} {k:>13} {d[k][0]:>18.4e} {d[k][1]:>16.4e}")
top = max(g)
print(f"granflow / LAMMPS: one core {g[1][0] / l[1][0]:.2f}, all {np_all} cores {g[top][0] / l[np_all][0]:.2f}")
PY
