"""Shared fixtures for the pmilc Python suite: synthetic study outputs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

CSV_HEADER = "t,k,x1,x2,x_r1,x_r2,z1,z2,u,u_ilc,u_robust,P_cmd,P_applied,theta_hat_1,theta_hat_2"


def write_study_json(path: Path, controller: str, n_iter: int = 20, scale: float = 1.0) -> Path:
    its = []
    for i in range(1, n_iter + 1):
        e = scale * 0.01 * math.exp(-0.3 * (i - 1))
        its.append({"iteration": i, "max_abs_z1": e, "max_abs_z1dot": 8 * e, "max_abs_x1": 0.04 + e,
                    "max_abs_x2": 0.12 + e, "constraint_violations": 0, "barrier_breaches": 0,
                    "max_abs_u": 2e5, "saturated_fraction": 0.0, "tv_u": 1e6})
    doc = {"scenario": {"name": "synthetic", "constraints": {"ks1": 0.05, "ks2": 0.18, "kb1": 0.01, "kb2": 0.024}},
           "controller": controller, "iterations": its}
    path.write_text(json.dumps(doc))
    return path


def write_trial_csv(path: Path, n: int = 1000, dt: float = 1e-3, err: float = 0.003) -> Path:
    lines = [CSV_HEADER]
    for k in range(n):
        t = k * dt
        w = 2 * math.pi
        xr1 = 0.02 * math.sin(w * t - math.pi / 2) + 0.02  # (45), f = 1 Hz
        xr2 = 0.02 * w * math.cos(w * t - math.pi / 2)
        x1 = xr1 + err * math.sin(3 * w * t)
        x2 = xr2 + err * 3 * w * math.cos(3 * w * t)
        u_ilc = 1e5 * math.sin(w * t)
        u_r = 2e4 * math.sin(5 * w * t)
        lines.append(",".join(f"{v:.9g}" for v in (t, k, x1, x2, xr1, xr2, x1 - xr1, x2 - xr2, u_ilc + u_r,
                                                  u_ilc, u_r, 1.8e5 + u_ilc + u_r, 1.8e5 + u_ilc + u_r,
                                                  -5000.0, -600.0)))
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def study_dir(tmp_path: Path) -> Path:
    """Two controllers' JSON and three trial CSVs, laid out as pmilc-sim writes them."""
    write_study_json(tmp_path / "rcilc.json", "rcilc")
    write_study_json(tmp_path / "pd-ilc.json", "pd-ilc", scale=2.0)
    csv_dir = tmp_path / "csv"
    csv_dir.mkdir()
    write_trial_csv(csv_dir / "rcilc_trial1.csv")
    write_trial_csv(csv_dir / "rcilc_trial8.csv", err=0.0005)
    write_trial_csv(csv_dir / "pd-ilc_trial1.csv", err=0.006)
    return tmp_path
