#!/usr/bin/env python3
"""Rebuild the test problem of IterativeLearningControl2.jl (test/runtests.jl) with python-control
and write its discrete closed-loop models for test/unit/core/test_batch_ilc_ilc2jl.cpp.

  .venv/bin/python scripts/ilc2jl-models.py [OUT]     (default test/vectors/ilc2jl-double-mass.txt)
  .venv/bin/python scripts/ilc2jl-models.py --check   (also run the library's NOILC densely here)

The Julia test, rebuilt from its source (ControlSystemsBase calls in brackets):
  double mass G: Jm = Jl = 1, k = 100, c0 = c1 = c2 = 1 (x = motor angle, speed, load angle,
  speed; u = motor torque; y = motor angle); the "actual" plant has Jl = 1.5.
  C = pid(10, 1, 1, form = :series) * tf(1, [0.02, 1]) = 10(1 + 1/s)(s + 1)/(0.02 s + 1)
      [pid_tf: series (Kc, τi, τd) → parallel Kp = 20, Ki = 10, Kd = 10, tf([10, 20, 10], [1, 0])]
  Gr = c2d(feedback(G*C), Ts)   reference → output      (the Julia test converts it to tf;
  Gu = c2d(feedback(G, C), Ts)  plant input → output     the ILC law never uses Gr)
  c2d is zero-order hold, [Ad Bd; 0 I] = exp([A B; 0 0]·Ts) [discrete.jl c2d_x0map], which is
  also what python-control's sample_system (scipy cont2discrete "zoh") computes.
Realisations differ between the libraries (each builds its own state space for C and for the
feedback loops); the transfer functions are the same, so the simulated outputs agree to rounding.
"""
import sys

import control
import numpy as np
import scipy

TS = 0.02


def double_mass(Jm=1.0, Jl=1.0, k=100.0, c0=1.0, c1=1.0, c2=1.0):
    A = [[0.0, 1.0, 0.0, 0.0],
         [-k / Jm, -(c1 + c0) / Jm, k / Jm, c1 / Jm],
         [0.0, 0.0, 0.0, 1.0],
         [k / Jl, c1 / Jl, -k / Jl, -(c1 + c2) / Jl]]
    return control.ss(A, [[0.0], [1.0 / Jm], [0.0], [0.0]], [[1.0, 0.0, 0.0, 0.0]], [[0.0]])


def controller():
    return control.tf([10.0, 20.0, 10.0], [1.0, 0.0]) * control.tf([1.0], [0.02, 1.0])


def closed_loops(G):
    C = controller()
    Gr = control.c2d(control.ss(control.feedback(G * C, 1)), TS, method="zoh")
    Gu = control.c2d(control.ss(control.feedback(G, C)), TS, method="zoh")
    return Gr, Gu


def reference():
    # t = 0:Ts:3π in Julia: 472 points, t[k] = k/50 (the range is exact in rationals)
    N = int(np.floor(3 * np.pi / TS)) + 1
    t = np.arange(N) / 50.0
    s = np.sin(t)
    return np.sign(s) * ((np.abs(s) + 0.01) ** 0.2 - 0.01 ** 0.2)


def write(path, models):
    with open(path, "w") as f:
        f.write("# IterativeLearningControl2.jl's test problem (test/runtests.jl): discrete ZOH closed loops,\n")
        f.write(f"# Ts = {TS} s, rebuilt by scripts/ilc2jl-models.py with python-control {control.__version__},\n")
        f.write(f"# scipy {scipy.__version__}, numpy {np.__version__}. Per model: 'model NAME n', then A (n×n, row\n")
        f.write("# major), B (n), C (n), D (1), one line each, %.17g. x[k+1] = A x + B u, y = C x + D u.\n")
        f.write(f"Ts {TS!r}\n")
        for name, m in models:
            n = m.A.shape[0]
            f.write(f"model {name} {n}\n")
            for mat in (m.A, m.B, m.C, m.D):
                f.write(" ".join(f"{v:.17g}" for v in np.asarray(mat).ravel()) + "\n")


def simulate(m, u):
    x = np.zeros(m.A.shape[0])
    y = np.empty(len(u))
    for k, uk in enumerate(u):
        y[k] = (m.C @ x).item() + m.D.item() * uk
        x = m.A @ x + m.B[:, 0] * uk
    return y


def check(models):
    """IterativeLearningControl2.jl's ilc(prob, OptimizationILC(ρ=1e-5, λ=1e-4); actual), iters = 5,
    densely as the library does it (hankel_operator of Gu, the normal equations), for comparison."""
    d = dict(models)
    r = reference()
    N = len(r)
    h = simulate(d["Gu_model"], np.r_[1.0, np.zeros(N - 1)])  # Markov parameters h_0 … h_{N−1}
    T = np.zeros((N, N))
    for c in range(N):
        T[c:, c] = h[: N - c]
    rho, lam = 1e-5, 1e-4
    TTT = T.T @ T
    a = np.zeros(N)
    yr = simulate(d["Gr_actual"], r)
    norms = []
    for _ in range(5):
        e = r - (yr + simulate(d["Gu_actual"], a))
        norms.append(float(np.linalg.norm(e)))
        a = np.linalg.solve((rho + lam) * np.eye(N) + TTT, (lam * np.eye(N) + TTT) @ a + T.T @ e)
    return norms


def models():
    out = []
    for tag, G in (("model", double_mass(Jl=1.0)), ("actual", double_mass(Jl=1.5))):
        Gr, Gu = closed_loops(G)
        out += [(f"Gr_{tag}", Gr), (f"Gu_{tag}", Gu)]
    return out


def main():
    args = [a for a in sys.argv[1:] if a != "--check"]
    out = args[0] if args else "test/vectors/ilc2jl-double-mass.txt"
    ms = models()
    write(out, ms)
    print(f"wrote {out}")
    if "--check" in sys.argv:
        for i, n in enumerate(check(ms)):
            print(f"trial {i + 1}: ||e|| = {n:.16g}")


if __name__ == "__main__":
    main()
