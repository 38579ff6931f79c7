"""Independent check of the two "Facts to verify" of issue 3 (docs/results.md, section "Facts").

Computed here from the paper's (1), (3), (44), (45) alone -- no project code is imported -- so that
it can disagree with pmilc-sim's feasibility report and its runs.

    .venv/bin/python docs/results/facts.py        (prints the numbers quoted in docs/results.md)

Units: SI (Pa, m, s, kg, N).
"""

from __future__ import annotations

import math

import numpy as np

G = 9.81  # gravitational acceleration [m/s^2]
# (44) identified parameters
BI1, BI0 = -1.52e-4, 2829.76  # inflation damping B = B1 P + B0 [N s/m per Pa], [N s/m]
BD1, BD0 = -1.25e-3, 3068.4  # deflation damping
F1, F0 = 0.0024, -146.8  # force F = F1 P + F0 [N/Pa], [N]
KL1, KL0 = -0.205, 39542.0  # spring, low branch, P <= P_TH [N/m per Pa], [N/m]
KH1, KH0 = 0.025, 1819.6  # spring, high branch
P_TH = 1.75528e5  # spring branch threshold [Pa]
P0 = 1.8e5  # nominal pressure [Pa]
VALVE = (0.0, 6.0e5)  # VPPM-6L range [Pa]


def k_coef(p: float) -> tuple[float, float]:
    return (KL1, KL0) if p <= P_TH else (KH1, KH0)


def spring(p: float) -> float:
    k1, k0 = k_coef(p)
    return k1 * p + k0


def equilibrium(p: float, m: float) -> float:
    """(2): K(P) x_s = F(P) - M g  ->  x_s [m]."""
    return (F1 * p + F0 - m * G) / spring(p)


def exact_pressure(m: float, amp: float, off: float, f: float, friction: bool, n: int = 20000):
    """P(t) [Pa] that makes (1) follow x_s = x0 + x_r1(t) of (45) exactly over one period.
    (1) is affine in P on each branch: (F1 - B1 v - K1 x_s) P = M a + B0 v + K0 x_s + M g - F0 (+ M d).
    The K branch must agree with P, the B branch with the sign of dP/dt (inflation: dP/dt >= 0);
    the consistent pair is found by fixed-point iteration on the branch choice."""
    x0 = equilibrium(P0, m)
    w = 2 * math.pi * f
    t = np.arange(n) / n / f
    xs = x0 + amp * np.sin(w * t - math.pi / 2) + off
    v = amp * w * np.cos(w * t - math.pi / 2)
    a = -amp * w * w * np.sin(w * t - math.pi / 2)
    d = -(0.02 * np.sign(v) + 2.0 * v) if friction else 0.0 * v  # physical friction [m/s^2]
    p = np.full(n, P0)
    for _ in range(50):
        inflating = np.gradient(p) >= 0.0
        b1 = np.where(inflating, BI1, BD1)
        b0 = np.where(inflating, BI0, BD0)
        low = p <= P_TH
        k1 = np.where(low, KL1, KH1)
        k0 = np.where(low, KL0, KH0)
        # M a = F - M g - B v - K x_s + M d  (d enters as an acceleration, Section V.B)
        new = (m * a + b0 * v + k0 * xs + m * G - F0 - m * d) / (F1 - b1 * v - k1 * xs)
        if np.allclose(new, p, rtol=0, atol=1e-6):
            break
        p = new
    return t, p


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a 20-term Taylor series (2x2/3x3 here)."""
    s = max(0, int(math.ceil(math.log2(max(np.abs(a).sum(axis=1).max(), 1e-300)))) + 1)
    b = a / 2**s
    e, term = np.eye(len(a)), np.eye(len(a))
    for k in range(1, 21):
        term = term @ b / k
        e = e + term
    for _ in range(s):
        e = e @ e
    return e


def reduced(m: float, branch: str = "inflation"):
    """(3) at P0: Bbar, Kbar [1/s, 1/s^2] and the input gain c [(m/s^2)/Pa]."""
    x0 = equilibrium(P0, m)
    b1, b0 = (BI1, BI0) if branch == "inflation" else (BD1, BD0)
    k1, k0 = k_coef(P0)
    return (b1 * P0 + b0) / m, (k1 * P0 + k0) / m, (F1 - k1 * x0) / m


def velocity_gain_limit(m: float, dt: float) -> float:
    """Largest k [Pa/(m/s)] for which u = -k x2, sampled every dt with ZOH, keeps (3) at P0 stable
    (spectral radius < 1), by bisection on the closed-loop discrete poles."""
    bb, kb, c = reduced(m)
    ac = np.array([[0.0, 1.0, 0.0], [-kb, -bb, c], [0.0, 0.0, 0.0]])
    e = expm(ac * dt)
    ad, bd = e[:2, :2], e[:2, 2:3]

    def rho(k: float) -> float:
        return max(abs(np.linalg.eigvals(ad - bd @ np.array([[0.0, k]]))))

    lo, hi = 0.0, 1.0
    while rho(hi) < 1.0:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rho(mid) < 1.0 else (lo, mid)
    return lo


def barrier_gain(z2_over_kb2: float, p: float) -> tuple[float, float]:
    """(16b) feedback within the trial: u_ilc = ... - p z2 cos^-2(pi z2^2 / (2 kb2^2)).
    Returns the secant gain p cos^-2(.) and the incremental gain d u/d z2 (both [Pa/(m/s)])."""
    a = math.pi * z2_over_kb2**2 / 2
    sec2 = 1 / math.cos(a) ** 2
    return p * sec2, p * sec2 * (1 + 4 * a * math.tan(a))


def ratio_where(p: float, limit: float, incremental: bool) -> float:
    lo, hi = 0.0, 1.0 - 1e-12
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        g = barrier_gain(mid, p)[1 if incremental else 0]
        lo, hi = (mid, hi) if g < limit else (lo, mid)
    return lo


def main() -> None:
    m = 49.0 / G
    x0 = equilibrium(P0, m)
    print(f"M = {m:.5f} kg, x0 = {x0:.5f} m at P0 = {P0:g} Pa")
    xs_max = equilibrium(VALVE[1], m)
    print(f"Fact 1: static reach at {VALVE[1]:g} Pa: x_s = {xs_max:.5f} m, x = x_s - x0 = {xs_max - x0:.5f} m "
          f"(reference top 0.04 m)")
    for fr in (False, True):
        t, p = exact_pressure(m, 0.02, 0.02, 1.0, fr)
        print(f"  exact tracking of (45) at 1 Hz, friction {'on ' if fr else 'off'}: P in [{p.min():.4g}, {p.max():.4g}] Pa "
              f"(max at t = {t[p.argmax()]:.3f} s); time above the valve: {np.mean(p > VALVE[1]) * 100:.1f} % of the period")
    for name, mm, amp, f in (("paper-exp 0.1 Hz", m, 0.02, 0.1), ("fig9 10 kg 0.25 Hz", 10.0, 0.015, 0.25),
                             ("fig9 0.1 kg 0.5 Hz", 0.1, 0.015, 0.5)):
        x0m = equilibrium(P0, mm)
        t, p = exact_pressure(mm, amp, amp, f, True)
        print(f"  {name}: x0 = {x0m:.5f} m, reach x <= {equilibrium(VALVE[1], mm) - x0m:.5f} m, exact P in "
              f"[{p.min():.4g}, {p.max():.4g}] Pa")
    bb, kb, c = reduced(m)
    disc = math.sqrt(bb * bb - 4 * kb)
    print(f"Fact 2: (3) at P0 (inflation): Bbar = {bb:.2f} 1/s, Kbar = {kb:.2f} 1/s^2, c = {c:.4e} (m/s^2)/Pa; "
          f"poles {(-bb + disc) / 2:.2f}, {(-bb - disc) / 2:.1f} 1/s")
    for dt in (1e-3, 1e-4, 3e-5, 2e-5):
        lim = velocity_gain_limit(m, dt)
        r_sec = ratio_where(1e6, lim, False)
        r_inc = ratio_where(1e6, lim, True)
        print(f"  dt = {dt:g} s: velocity-feedback limit k = {lim:.3e} Pa/(m/s); p = 1e6 barrier factor p cos^-2 "
              f"passes it at |z2|/kb2 = {r_sec:.3f}, the incremental gain at {r_inc:.3f}")


if __name__ == "__main__":
    main()
