"""Largest per-step deviation between a LAMMPS dump (in.many) and granflow's dem_trace output.

usage: compare_trajectory.py STATE LAMMPS_DUMP GRANFLOW_OUT PRINT_EVERY [--lag]

LAMMPS re-wraps atoms into the box only when it rebuilds its neighbour list, so each LAMMPS
atom is first brought into [0, L_y) with the Lees-Edwards shift (offset gamma_dot L_y t, one
step earlier with --lag: LAMMPS's box tilt lags by one step) and velocity jump gamma_dot L_y.
Prints: step, largest |difference| of any coordinate or velocity component, its atom, and
Theta = sum |v - (y - L_y/2) e_x|^2 / 3N from each code.
"""
import sys

DT = 9.940173660127392e-05
state, dump, gf, every = sys.argv[1:5]
lag = 1 if "--lag" in sys.argv else 0
n, L = open(state).readline().split()
n, L = int(n), float(L)


def lammps(path):
    out = {}
    for blk in open(path).read().split("ITEM: TIMESTEP\n")[1:]:
        lines = blk.split("\n")
        step = int(lines[0])
        i = lines.index("ITEM: ATOMS id x y z vx vy vz")
        for line in lines[i + 1:]:
            if line.strip():
                t = line.split()
                out[(step, int(t[0]))] = [float(s) for s in t[1:]]
    return out


def granflow(path):
    out = {}
    for line in open(path):
        t = line.split()
        out[(int(t[0]), int(t[1]))] = [float(s) for s in t[2:]]
    return out


A, G = lammps(dump), granflow(gf)
for s in sorted({k[0] for k in G}):
    worst, wi, th_a, th_g = 0.0, 0, 0.0, 0.0
    off = L * (s - lag) * DT
    for i in range(1, n + 1):
        a, b = list(A[(s, i)]), G[(s, i)]
        while a[1] >= L:
            a[1] -= L; a[0] -= off; a[3] -= L
        while a[1] < 0:
            a[1] += L; a[0] += off; a[3] += L
        d = [(a[0] - b[0] + L / 2) % L - L / 2, a[1] - b[1], (a[2] - b[2] + L / 2) % L - L / 2]
        d += [a[k] - b[k] for k in (3, 4, 5)]
        e = max(abs(x) for x in d)
        if e > worst:
            worst, wi = e, i
        th_a += (a[3] - (a[1] - L / 2)) ** 2 + a[4] ** 2 + a[5] ** 2
        th_g += (b[3] - (b[1] - L / 2)) ** 2 + b[4] ** 2 + b[5] ** 2
    if s % int(every) == 0:
        print(s, "%.3e" % worst, wi, "%.10f %.10f" % (th_a / 3 / n, th_g / 3 / n))
