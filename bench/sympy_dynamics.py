#!/usr/bin/env python3
"""Times the textbook Lagrangian derivation of M(q), c(q, qd), g(q) in SymPy and the same
derivation by `solve` (whole process, release build), and prints the ratio.

Robots: the RRPR robot of Robotics 2, 4 Feb 2021, Ex. 1 (bench/rrpr_model.toml: the robot
of problems/feb2021_ex1.toml with parametrization and equilibria off, so both sides derive
the same model) and planar nR chains with every parameter symbolic (bench/planar{n}r.toml:
M, c, g, energies, Christoffel). `solve` also prints every entry in three notations.

SymPy path (no simplification unless --simplify): COM positions, v = J(q) qd,
T = 1/2 m v.v + 1/2 I w^2, M = hessian(T, qd), c_i = sum_jk Gamma_ijk qd_j qd_k,
g = grad U. With --simplify every entry of M, c, g also goes through trigsimp (slow).

Usage: bench/sympy_dynamics.py [--max-n N] [--simplify] [--runs R]
Skips with a message (exit 0) when SymPy is not installed.
"""
import argparse
import os
import statistics
import subprocess
import sys
import time

try:
    import sympy as sp
except ImportError:
    print("SymPy is not installed (pip install sympy): skipping the comparison.")
    sys.exit(0)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def lagrange(n, com_positions, omegas, masses, inertias, g0, q, qd, simplify):
    """M, c, g from COM positions p_ci(q) (2-vectors), angular velocities w_i(qd)."""
    T = 0
    U = 0
    for p, w, m, inertia in zip(com_positions, omegas, masses, inertias):
        v = p.jacobian(q) * qd
        T += sp.Rational(1, 2) * m * (v.T * v)[0] + sp.Rational(1, 2) * inertia * w**2
        U += m * g0 * p[1]
    M = sp.hessian(T, qd)
    c = []
    for i in range(n):
        ci = 0
        for j in range(n):
            for k in range(n):
                gam = sp.Rational(1, 2) * (
                    sp.diff(M[i, j], q[k]) + sp.diff(M[i, k], q[j]) - sp.diff(M[j, k], q[i])
                )
                ci += gam * qd[j] * qd[k]
        c.append(ci)
    g = [sp.diff(U, qi) for qi in q]
    if simplify:
        M = M.applyfunc(sp.trigsimp)
        c = [sp.trigsimp(x) for x in c]
        g = [sp.trigsimp(x) for x in g]
    return M, c, g


def rrpr(simplify):
    q = sp.Matrix(sp.symbols("q1:5"))
    qd = sp.Matrix(sp.symbols("qd1:5"))
    a1, dc1, dc3, dc4, g0 = sp.symbols("a1 dc1 dc3 dc4 g0")
    m = sp.symbols("m1:5")
    inertia = sp.symbols("I1:5")
    q1, q2, q3, q4 = q
    c1, s1 = sp.cos(q1), sp.sin(q1)
    c12, s12 = sp.cos(q1 + q2), sp.sin(q1 + q2)
    c124, s124 = sp.cos(q1 + q2 + q4), sp.sin(q1 + q2 + q4)
    p = [
        sp.Matrix([dc1 * c1, dc1 * s1]),
        sp.Matrix([a1 * c1, a1 * s1]),
        sp.Matrix([a1 * c1 + (q3 - dc3) * c12, a1 * s1 + (q3 - dc3) * s12]),
        sp.Matrix([a1 * c1 + q3 * c12 + dc4 * c124, a1 * s1 + q3 * s12 + dc4 * s124]),
    ]
    w = [qd[0], qd[0] + qd[1], qd[0] + qd[1], qd[0] + qd[1] + qd[3]]
    return lagrange(4, p, w, m, inertia, g0, q, qd, simplify)


def planar(n, simplify):
    q = sp.Matrix(sp.symbols(f"q1:{n + 1}"))
    qd = sp.Matrix(sp.symbols(f"qd1:{n + 1}"))
    a = sp.symbols(f"a1:{n + 1}")
    dc = sp.symbols(f"dc1:{n + 1}")
    m = sp.symbols(f"m1:{n + 1}")
    inertia = sp.symbols(f"I1:{n + 1}")
    g0 = sp.Symbol("g0")
    p, w = [], []
    for i in range(n):
        x = sum(a[j] * sp.cos(sum(q[: j + 1])) for j in range(i)) + dc[i] * sp.cos(sum(q[: i + 1]))
        y = sum(a[j] * sp.sin(sum(q[: j + 1])) for j in range(i)) + dc[i] * sp.sin(sum(q[: i + 1]))
        p.append(sp.Matrix([x, y]))
        w.append(sum(qd[: i + 1]))
    return lagrange(n, p, w, m, inertia, g0, q, qd, simplify)


def time_sympy(f):
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def time_solve(path, runs):
    binary = os.path.join(ROOT, "target", "release", "solve")
    for _ in range(3):
        subprocess.run([binary, path], stdout=subprocess.DEVNULL, check=True)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run([binary, path], stdout=subprocess.DEVNULL, check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-n", type=int, default=6)
    ap.add_argument("--simplify", action="store_true")
    ap.add_argument("--runs", type=int, default=20)
    args = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    print(f"SymPy {sp.__version__}; {'with' if args.simplify else 'without'} trigsimp; "
          f"solve: median of {args.runs} whole-process runs")
    print(f"{'robot':<8} {'SymPy [s]':>10} {'solve [ms]':>11} {'ratio':>8}")
    rows = [("RRPR", lambda: rrpr(args.simplify), os.path.join(ROOT, "bench", "rrpr_model.toml"))]
    for n in range(2, args.max_n + 1):
        rows.append((f"{n}R", (lambda n=n: planar(n, args.simplify)),
                     os.path.join(ROOT, "bench", f"planar{n}r.toml")))
    prev = None
    for name, f, path in rows:
        ts = time_sympy(f)
        tr = time_solve(path, args.runs)
        growth = ""
        if prev is not None and name != "2R":
            growth = f"   per joint: SymPy x{ts / prev[0]:.1f}, solve x{tr / prev[1]:.1f}"
        print(f"{name:<8} {ts:>10.3f} {tr * 1e3:>11.2f} {ts / tr:>7.0f}x{growth}")
        if name.endswith("R") and name != "RRPR":
            prev = (ts, tr)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
