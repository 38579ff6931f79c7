"""Peer for the study-runner benchmark: the same 20 PD-ILC trials written the straightforward
way in Python + numpy, timed against `pmilc-sim` doing those trials, in one invocation.

Same trials = configs/default.toml as pmilc-sim reads it: physical plant (1) with (44)
(pmilc_tools.pm_plant.PmParams), 49 N load, P0 = 1.8e5 Pa, friction m = 0.02, n = 2 opposing
motion, ideal valve 0..6e5 Pa (ZOH over the 1 ms tick), RK4 with S substeps (C++ "auto": the
smallest S with dt/S·|λ_max| ≤ 0.15; |λ_max| ≈ 614 1/s for 49 N ⇒ S = 5), reference (45),
true-state feedback ("plant-state"), PD-ILC (46) with the one-tick shift d = 1:
    u_i[k] = u_{i−1}[k] + Γ e_{i−1}[k+1] + Υ ė_{i−1}[k+1]   (k+1 = N: e_i[0], alignment)
and the first trial plays u = 0 (cold start). Per-trial max|z1| on the true state is
compared with pmilc-sim's JSON, so the ratio is between two programs doing the same work.

usage: numpy_baseline.py PMILC_SIM CONFIG [--trials 20] [--substeps 5] [--json OUT]
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python"))
from pmilc_tools.pm_plant import PmParams  # noqa: E402  (the (44) coefficients, one source)


def run_numpy(cfg: dict, trials: int, substeps: int) -> list[float]:
    p = PmParams()
    pl, ref, ctl = cfg["plant"], cfg["reference"], cfg["controller"]
    M = pl["load_weight_N"] / p.gravity_mps2
    P0 = pl["P0_Pa"]
    fr = pl["friction"]
    fm, fn, fsign = fr["m"], fr["n"], fr["sign"]
    vmin, vmax = cfg["valve"]["min_Pa"], cfg["valve"]["max_Pa"]
    dt = ctl["dt_s"]
    N = int(round(ref["T_s"] / dt))
    gamma, upsilon = ctl["pd_ilc"]["gamma"], ctl["pd_ilc"]["upsilon"]
    t = np.arange(N) * dt
    w = 2 * math.pi * ref["frequency_Hz"]
    xr1 = ref["amplitude_m"] * np.sin(w * t + ref["phase_rad"]) + ref["offset_m"]
    xr2 = ref["amplitude_m"] * w * np.cos(w * t + ref["phase_rad"])
    # (2): K(P0) x0 = F(P0) − M g
    def K(P):
        c = p.K_low if P <= p.K_threshold_Pa else p.K_high
        return c[0] * P + c[1]

    x0 = (p.F[0] * P0 + p.F[1] - M * p.gravity_mps2) / K(P0)

    def acc(xs, v, P, Bc):
        sgn = (v > 0) - (v < 0)
        d = fm * sgn + fn * v
        return (p.F[0] * P + p.F[1] - M * p.gravity_mps2 - (Bc[0] * P + Bc[1]) * v - K(P) * xs + fsign * M * d) / M

    xs, v = x0 + pl.get("initial_x1_m", 0.0), pl.get("initial_x2_mps", 0.0)
    P_prev, Bc = P0, p.B_inflation
    h = dt / substeps
    u_prev = np.zeros(N)
    e_prev = np.zeros(N)
    ed_prev = np.zeros(N)
    max_z1 = []
    for i in range(trials):
        u = np.zeros(N)
        e = np.zeros(N)
        ed = np.zeros(N)
        for k in range(N):
            x1 = xs - x0
            e[k] = xr1[k] - x1
            ed[k] = xr2[k] - v
            if i == 0:
                u[k] = 0.0
            elif k + 1 < N:
                u[k] = u_prev[k] + gamma * e_prev[k + 1] + upsilon * ed_prev[k + 1]
            else:
                u[k] = u_prev[k] + gamma * e[0] + upsilon * ed[0]
            P = min(max(P0 + float(u[k]), vmin), vmax)
            if P > P_prev:
                Bc = p.B_inflation
            elif P < P_prev:
                Bc = p.B_deflation
            P_prev = P
            for _ in range(substeps):  # classic RK4 on (x_s, v)
                a1 = acc(xs, v, P, Bc)
                a2 = acc(xs + 0.5 * h * v, v + 0.5 * h * a1, P, Bc)
                a3 = acc(xs + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2, P, Bc)
                a4 = acc(xs + h * (v + 0.5 * h * a2), v + h * a3, P, Bc)
                xs, v = (xs + h / 6 * (v + 2 * (v + 0.5 * h * a1) + 2 * (v + 0.5 * h * a2) + (v + h * a3)),
                         v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4))
        max_z1.append(float(np.max(np.abs(e))))
        u_prev, e_prev, ed_prev = u, e, ed
    return max_z1


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("pmilc_sim")
    ap.add_argument("config")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--substeps", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args()
    cfg = tomllib.loads(Path(a.config).read_text())
    T = cfg["reference"]["T_s"]

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "study.json"
        t0 = time.perf_counter()
        subprocess.run([a.pmilc_sim, "--config", a.config, "--controller", "pd-ilc", "--iterations", str(a.trials),
                        "--quiet", "--json", str(out)], check=True, stdout=subprocess.DEVNULL)
        wall_cpp = time.perf_counter() - t0
        cpp = [it["max_abs_z1"] for it in json.loads(out.read_text())["iterations"]]
    t0 = time.perf_counter()
    py = run_numpy(cfg, a.trials, a.substeps)
    wall_py = time.perf_counter() - t0

    sim_s = a.trials * T
    worst = max(abs(c - q) / max(abs(c), 1e-12) for c, q in zip(cpp, py))
    print(f"20-trial PD-ILC study ({a.trials} × {T:g} s = {sim_s:g} s simulated), same run:")
    print(f"  pmilc-sim (C++, whole process)  {wall_cpp:8.3f} s wall  = {sim_s / wall_cpp:10.0f}× real time")
    print(f"  numpy baseline (Python)         {wall_py:8.3f} s wall  = {sim_s / wall_py:10.1f}× real time")
    print(f"  ratio numpy / C++               {wall_py / wall_cpp:8.1f}×")
    print(f"  same trials? max|z1| trial 1: C++ {cpp[0]:.6e} numpy {py[0]:.6e}; trial {a.trials}: C++ {cpp[-1]:.6e} "
          f"numpy {py[-1]:.6e}; worst relative difference over trials {worst:.2e}")
    if a.json:
        Path(a.json).write_text(json.dumps({
            "benchmark": "study20_vs_numpy", "law": "pd-ilc", "trials": a.trials, "sim_time_s": sim_s,
            "cpp_wall_s": wall_cpp, "numpy_wall_s": wall_py, "ratio": wall_py / wall_cpp,
            "cpp_realtime_x": sim_s / wall_cpp, "numpy_realtime_x": sim_s / wall_py,
            "max_abs_z1_cpp": cpp, "max_abs_z1_numpy": py, "worst_relative_difference": worst}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
