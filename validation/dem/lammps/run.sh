#!/usr/bin/env bash
# Reproduce the LAMMPS peer reference (issue 3, items 3-4). Needs Debian's `lammps` package
# (binary /usr/bin/lmp), mpirun (OpenMPI, pulled in by the package) and python3. Runs in scratch
# directories (restart files stay out of git); writes raw/<point>_seed<S>/ (trimmed log, averaged
# series), results_{reference,dilute}.json and benchmark.json next to this script.
#   ./run.sh [SCRATCH]      (default /tmp/granflow-lammps); about 4 h of one free core.
#   ONLY="dilute:20261219:100" ./run.sh   runs just the listed POINT:SEED:STRAIN_END runs.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
S="${1:-/tmp/granflow-lammps}"
export OMP_NUM_THREADS=1

run() {  # run POINT SEED STRAIN_END
  local d="$S/$1_seed$2"
  mkdir -p "$d" "$HERE/raw/$1_seed$2"
  (cd "$d" && lmp -in "$HERE/in.$1" -var seed "$2" -var strain_end "$3" -log "log.$1" -screen none)
  # keep the log minus the shear run's instantaneous thermo rows (the averaged series is kept whole)
  python3 - "$d/log.$1" "$HERE/raw/$1_seed$2/log.$1" "$1" <<'PY'
import re, sys
src, dst, point = sys.argv[1:]
num = re.compile(r"^\s*[-+\d.eE\s]+$")
out, block = [], []
def flush():
    out.extend(block if len(block) <= 8 else block[:3] + [f"... {len(block) - 6} thermo rows omitted (full averaged series in ave_{point}.dat) ..."] + block[-3:])
    block.clear()
for line in open(src).read().splitlines():
    if line.strip() and num.match(line):
        block.append(line)
    else:
        flush(); out.append(line)
flush()
open(dst, "w").write("\n".join(out) + "\n")
PY
  cp "$d/ave_$1.dat" "$d/contacts_$1.dat" "$HERE/raw/$1_seed$2/"
}

if [[ -n "${ONLY:-}" ]]; then
  for r in $ONLY; do IFS=: read -r p seed strain <<<"$r"; run "$p" "$seed" "$strain"; done
  exit 0
fi
run reference 20261214 25
run reference 20261216 50
# six independent dilute runs: its slow fluctuations make one run's error bar optimistic, so
# the comparison also uses the scatter between runs (../README.md). (The committed seeds
# 20261215 and 20261217 were run to strain 60 only.)
for seed in 20261215 20261217 20261219 20261221 20261223 20261225; do run dilute "$seed" 100; done
python3 "$HERE/parse_lammps.py" reference "$HERE"/raw/reference_seed* --strain-min 5
python3 "$HERE/parse_lammps.py" dilute "$HERE"/raw/dilute_seed* --strain-min 20

B="$S/bench"
mkdir -p "$B" "$HERE/raw/bench"
cp "$S/reference_seed20261216/restart.reference" "$B/"
cd "$B"
for i in 1 2; do
  cat /proc/loadavg > "log.bench_np1_$i.loadavg"
  lmp -in "$HERE/in.bench" -log "log.bench_np1_$i" -screen none
done
NP="$(nproc)"
cat /proc/loadavg > "log.bench_np${NP}_1.loadavg"
mpirun --allow-run-as-root --oversubscribe -np "$NP" lmp -in "$HERE/in.bench" -log "log.bench_np${NP}_1" -screen none
cp -p log.bench_* "$HERE/raw/bench/"
python3 "$HERE/bench_json.py" "$HERE/raw/bench"
