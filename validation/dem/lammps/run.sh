#!/usr/bin/env bash
# Reproduce the LAMMPS peer reference (issue 3, items 3-4). Needs Debian's `lammps` package
# (binary /usr/bin/lmp) and python3. Runs in scratch directories (restart files stay out of git)
# and writes results_{reference,dilute}.json and benchmark.json next to this script.
#   ./run.sh [SCRATCH]      (default /tmp/granflow-lammps); about 15 min on one free core.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
S="${1:-/tmp/granflow-lammps}"
export OMP_NUM_THREADS=1
mkdir -p "$S/reference" "$S/dilute" "$S/bench"

(cd "$S/reference" && lmp -in "$HERE/in.reference" -var seed 20261216 -log log.reference -screen none)
python3 "$HERE/parse_lammps.py" reference "$S/reference" --strain-min 5 --strain-max 50

(cd "$S/dilute" && lmp -in "$HERE/in.dilute" -log log.dilute -screen none)
python3 "$HERE/parse_lammps.py" dilute "$S/dilute" --strain-min 10 --strain-max 100

cp "$S/reference/restart.reference" "$S/bench/"
cd "$S/bench"
for i in 1 2; do
  cat /proc/loadavg > "log.bench_np1_$i.loadavg"
  lmp -in "$HERE/in.bench" -log "log.bench_np1_$i" -screen none
done
NP="$(nproc)"
cat /proc/loadavg > "log.bench_np${NP}_1.loadavg"
mpirun --allow-run-as-root --oversubscribe -np "$NP" lmp -in "$HERE/in.bench" -log "log.bench_np${NP}_1" -screen none
python3 "$HERE/bench_json.py" "$S/bench"
