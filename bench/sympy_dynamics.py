#!/usr/bin/env python3
"""Times the textbook Lagrangian derivation of the dynamic model in SymPy and the same
derivation by `solve` (whole process, release build), and prints the ratio.

Robots:
- the RRPR robot of Robotics 2, 4 Feb 2021, Ex. 1 (bench/rrpr_model.toml: the robot of
  problems/feb2021_ex1.toml with parametrization and equilibria off, so both sides derive
  the same model) and planar nR chains with every parameter symbolic
  (bench/planar{n}r.toml: M, c, g, energies, Christoffel);
- spatial DH arms (issue 14), read from the same TOML files by both sides: the Puma 560
  with its data-sheet parameters (bench/puma560_model.toml), the same written with
  17-digit decimals (bench/puma560_17digits.toml), with its 60 inertial parameters
  symbolic (bench/puma560_symbolic.toml), a 7R modified-DH arm (bench/franka7r_model.toml)
  and random numeric standard-DH arms of 2 to 7 joints (generated, seeded), for the cost
  per added joint. On these `solve` runs its whole report (model, parametrization,
  equilibria unless the file turns them off); SymPy derives M and g only (c too with
  --with-c), with floating coefficients where the file has decimals.

SymPy path (no simplification unless --simplify): COM positions, v = J(q) qd,
T = 1/2 m v.v + 1/2 w.(R I R^T) w, M = hessian(T, qd), c_i = sum_jk Gamma_ijk qd_j qd_k,
g = grad U. With --simplify every entry of M, c, g also goes through trigsimp (slow).

Usage: bench/sympy_dynamics.py [--max-n N] [--simplify] [--runs R] [--dh-only]
       [--planar-only] [--with-c] [--max-dh-n N]
Skips with a message (exit 0) when SymPy is not installed.
"""
import argparse
import os
import random
import tempfile
import tomllib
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
    c = christoffel_c(M, q, qd)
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


def christoffel_c(M, q, qd):
    n = len(q)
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
    return c


def toml_value(v, names):
    """A TOML value as SymPy: floats stay floats (decimals), strings are expressions."""
    if isinstance(v, bool):
        raise ValueError(v)
    if isinstance(v, int):
        return sp.Integer(v)
    if isinstance(v, float):
        return sp.Float(v)
    return sp.sympify(v, locals=names)


def inertia_matrix(v, names):
    if v is None:
        return sp.zeros(3, 3)
    if isinstance(v, list) and v and isinstance(v[0], list):
        return sp.Matrix([[toml_value(x, names) for x in row] for row in v])
    return sp.diag(*[toml_value(x, names) for x in v])


def rot(axis, c, s):
    if axis == "x":
        return sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])
    return sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def trans(x, y, z):
    return sp.Matrix([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]])


def dh_model(path, simplify, with_c):
    """M, g (and c) of the DH robot of a problem file, the textbook way."""
    with open(path, "rb") as f:
        doc = tomllib.load(f)
    names = {k: sp.Symbol(k) for k in doc.get("symbols", {})}
    robot = doc["robot"]
    modified = robot.get("convention", "standard") == "modified"
    links = robot["links"]
    n = len(links)
    q = sp.Matrix(sp.symbols(f"q1:{n + 1}"))
    qd = sp.Matrix(sp.symbols(f"qd1:{n + 1}"))
    grav = sp.Matrix([toml_value(x, names) for x in robot["gravity"]])
    frame = sp.eye(4)
    omega = sp.zeros(3, 1)
    T = 0
    U = 0
    for i, l in enumerate(links):
        a, d = toml_value(l.get("a", 0), names), toml_value(l.get("d", 0), names)
        alpha, theta = toml_value(l.get("alpha", 0), names), toml_value(l.get("theta", 0), names)
        if l["joint"] == "R":
            theta = theta + q[i]
        else:
            d = d + q[i]
        rz = rot("z", sp.cos(theta), sp.sin(theta))
        rx = rot("x", sp.cos(alpha), sp.sin(alpha))
        if modified:
            pre = frame * rx * trans(a, 0, 0)
            frame = pre * rz * trans(0, 0, d)
        else:
            pre = frame
            frame = frame * rz * trans(0, 0, d) * trans(a, 0, 0) * rx
        if l["joint"] == "R":
            omega = omega + pre[:3, 2] * qd[i]
        com = l.get("com", [0, 0, 0])
        pc = frame * sp.Matrix([toml_value(x, names) for x in com] + [1])
        pc = pc[:3, 0]
        m = toml_value(l.get("mass", 0), names)
        R = frame[:3, :3]
        inertia = inertia_matrix(l.get("inertia"), names)
        v = pc.jacobian(q) * qd
        T += sp.Rational(1, 2) * m * (v.T * v)[0]
        T += sp.Rational(1, 2) * (omega.T * R * inertia * R.T * omega)[0]
        U += -m * (grav.T * pc)[0]
    M = sp.hessian(T, qd)
    g = [sp.diff(U, qi) for qi in q]
    c = christoffel_c(M, q, qd) if with_c else []
    if simplify:
        M = M.applyfunc(sp.trigsimp)
        g = [sp.trigsimp(x) for x in g]
    return M, c, g


def random_dh(n, rng):
    """A numeric standard-DH arm of n revolute joints with 4-digit decimals."""
    r = lambda lo, hi: round(rng.uniform(lo, hi), 4)
    links = []
    for _ in range(n):
        alpha = rng.choice(['"pi/2"', '"-pi/2"', "0"])
        links.append(
            f'  {{ joint = "R", a = {r(0, 0.5)}, alpha = {alpha}, d = {r(-0.3, 0.3)}, '
            f"mass = {r(0.5, 5)}, com = [{r(-0.2, 0.2)}, {r(-0.2, 0.2)}, {r(-0.2, 0.2)}], "
            f"inertia = [{r(0.01, 0.3)}, {r(0.01, 0.3)}, {r(0.01, 0.3)}] }},"
        )
    return (f'title = "random {n}R DH arm"\nsolver = "dynamic_model"\n[robot]\ntype = "dh"\n'
            f"gravity = [0, 0, -9.81]\nlinks = [\n" + "\n".join(links) + "\n]\n")


def time_sympy(f):
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def time_solve(path, runs):
    binary = os.path.join(ROOT, "target", "release", "solve")
    for _ in range(3):
        subprocess.run([binary, path], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run([binary, path], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def row(name, ts, tr, prev):
    growth = ""
    if prev is not None:
        growth = f"   per joint: SymPy x{ts / prev[0]:.1f}, solve x{tr / prev[1]:.1f}"
    print(f"{name:<14} {ts:>10.3f} {tr * 1e3:>11.2f} {ts / tr:>7.0f}x{growth}")
    sys.stdout.flush()


def planar_rows(args):
    rows = [("RRPR", lambda: rrpr(args.simplify), os.path.join(ROOT, "bench", "rrpr_model.toml"))]
    for n in range(2, args.max_n + 1):
        rows.append((f"{n}R", (lambda n=n: planar(n, args.simplify)),
                     os.path.join(ROOT, "bench", f"planar{n}r.toml")))
    prev = None
    for name, f, path in rows:
        ts = time_sympy(f)
        tr = time_solve(path, args.runs)
        row(name, ts, tr, prev if name != "2R" else None)
        if name != "RRPR":
            prev = (ts, tr)


def dh_rows(args):
    model = lambda path: (lambda: dh_model(path, args.simplify, args.with_c))
    for name in ["puma560_model", "puma560_17digits", "puma560_symbolic", "franka7r_model"]:
        path = os.path.join(ROOT, "bench", f"{name}.toml")
        try:
            tr = time_solve(path, args.runs)
        except subprocess.CalledProcessError as e:
            print(f"{name:<14} solve exited with {e.returncode} (see `solve {path}`)")
            continue
        row(name.replace("_model", ""), time_sympy(model(path)), tr, None)
    rng = random.Random(14)
    prev = None
    with tempfile.TemporaryDirectory() as tmp:
        for n in range(2, args.max_dh_n + 1):
            path = os.path.join(tmp, f"dh{n}r.toml")
            with open(path, "w") as f:
                f.write(random_dh(n, rng))
            try:
                tr = time_solve(path, args.runs)
            except subprocess.CalledProcessError as e:
                print(f"random {n}R DH   solve exited with {e.returncode}")
                continue
            ts = time_sympy(model(path))
            row(f"random {n}R DH", ts, tr, prev)
            prev = (ts, tr)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-n", type=int, default=6)
    ap.add_argument("--max-dh-n", type=int, default=7)
    ap.add_argument("--simplify", action="store_true")
    ap.add_argument("--with-c", action="store_true")
    ap.add_argument("--dh-only", action="store_true")
    ap.add_argument("--planar-only", action="store_true")
    ap.add_argument("--runs", type=int, default=20)
    args = ap.parse_args()
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    print(f"SymPy {sp.__version__}; {'with' if args.simplify else 'without'} trigsimp; "
          f"solve: median of {args.runs} whole-process runs; load {os.getloadavg()[0]:.1f}")
    print(f"{'robot':<14} {'SymPy [s]':>10} {'solve [ms]':>11} {'ratio':>8}")
    if not args.dh_only:
        planar_rows(args)
    if not args.planar_only:
        dh_rows(args)


if __name__ == "__main__":
    main()
