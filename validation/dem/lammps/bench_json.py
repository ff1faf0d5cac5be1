#!/usr/bin/env python3
"""Collect the LAMMPS benchmark logs (log.bench_np<R>_<i>, written by run.sh) into benchmark.json.

particle-steps/s = atoms * steps / loop time (wall). LAMMPS also prints "CPU use" (process CPU
time / wall time); on a shared machine the wall rate is what a user sees, while the rate per
CPU-second (wall rate / CPU-use fraction) estimates what one free core would do. Both are kept,
with /proc/loadavg before each run, so a granflow figure can be compared on the same footing.
Standard library only.  Usage: bench_json.py BENCH_DIR
"""
import datetime
import json
import os
import platform
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def cpu_model():
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor()


def main():
    bench = Path(sys.argv[1])
    runs = []
    version = None
    for log in sorted(bench.glob("log.bench_np*_*[0-9]")):
        text = log.read_text()
        version = re.search(r"^LAMMPS \((.*)\)", text, re.M).group(1)
        loop = re.findall(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)[-1]
        cpu = re.findall(r"([\d.]+)% CPU use with (\d+) MPI tasks x (\d+) OpenMP threads", text)[-1]
        wall, ranks, steps, atoms = float(loop[0]), int(loop[1]), int(loop[2]), int(loop[3])
        rate = atoms * steps / wall
        cpu_frac = float(cpu[0]) / 100.0
        load = (bench / (log.name + ".loadavg"))
        runs.append({
            "log": log.name, "mpi_ranks": ranks, "omp_threads": int(cpu[2]), "atoms": atoms, "steps": steps,
            "loop_time_s": wall, "cpu_use_percent_per_rank": float(cpu[0]),
            "particle_steps_per_second": rate,
            "particle_steps_per_cpu_second": rate / (cpu_frac * ranks),
            "loadavg_before": load.read_text().split()[:3] if load.exists() else None,
        })
    best = {}
    for r in runs:
        k = r["mpi_ranks"]
        if k not in best or r["particle_steps_per_second"] > best[k]["particle_steps_per_second"]:
            best[k] = r
    out = {
        "what": "LAMMPS at the granflow reference point (N = 4000, phi = 0.58, mu = 0.5, k_n = 2e5, gamma_n = 50, dt = 2e-4, gdot = 1), steady sheared state from in.reference, in.bench",
        "run_date_utc": max(datetime.datetime.fromtimestamp(p.stat().st_mtime, datetime.timezone.utc)
                            for p in bench.glob("log.bench_np*_*[0-9]")).strftime("%Y-%m-%dT%H:%MZ"),
        "machine": {"nproc": os.cpu_count(), "cpu_model": cpu_model(), "kernel": platform.release(),
                    "note": "2 cores; no other job was running (loadavg_before includes the session shell); see cpu_use_percent_per_rank"},
        "lammps_version": version,
        "lammps_binary": "/usr/bin/lmp, Debian bookworm package lammps 20220106.git7586adbb6a+ds1-2+b2 (OpenMPI 4.1.4; no OPENMP/INTEL/KOKKOS packages, so no -sf omp)",
        "runs": runs,
        "best_particle_steps_per_second_by_ranks": {str(k): v["particle_steps_per_second"] for k, v in sorted(best.items())},
        "best_particle_steps_per_cpu_second_by_ranks": {str(k): v["particle_steps_per_cpu_second"] for k, v in sorted(best.items())},
        "reading": "the 1-rank wall rate of a run with CPU use near 100% is the single-core figure; the per-CPU-second rate is "
                   "stable across loads for 1 rank. With all cores (MPI ranks = nproc) on a machine whose cores are also busy "
                   "with other work, ranks wait for each other (Comm dominates the timing breakdown), so that figure measures "
                   "the contention, not LAMMPS's parallel scaling; it is kept as measured.",
    }
    (HERE / "benchmark.json").write_text(json.dumps(out, indent=2) + "\n")
    for r in runs:
        print(f"{r['log']}: {r['mpi_ranks']} rank(s), {r['particle_steps_per_second']:.4g} particle-steps/s wall, "
              f"{r['particle_steps_per_cpu_second']:.4g} per CPU-s (CPU use {r['cpu_use_percent_per_rank']}%), load {r['loadavg_before']}")


if __name__ == "__main__":
    main()
