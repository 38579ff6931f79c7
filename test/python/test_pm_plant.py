"""Independent Python PM plant (1)/(2)/(44): fixed point, static reach, convergence, valve, friction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmilc_tools.pm_plant import DEFLATION, INFLATION, PmParams, PmPlant

M = 49.0 / 9.81  # kg, the paper's 49 N load


def test_x0_from_equation_2_by_hand():
    # (2) at P0 = 1.8e5 Pa (> 1.75528e5: K_high): (0.0024·1.8e5 − 146.8 − 49) / (0.025·1.8e5 + 1819.6)
    assert PmParams().x0_m == pytest.approx(236.2 / 6319.6, rel=1e-14)  # ≈ 0.037376 m, not the paper's 0.032
    # Just below the threshold K_low applies: K = −0.205·P + 39542.
    P = 1.7e5
    assert PmParams().equilibrium_contraction(P) == pytest.approx((0.0024 * P - 195.8) / (-0.205 * P + 39542), rel=1e-14)


def test_equilibrium_is_a_fixed_point():
    plant = PmPlant()
    traj = plant.simulate(np.full(2000, 1.8e5))
    # At (x, ẋ) = (0, 0) under P0 the acceleration (1) is zero up to rounding of terms of size ~1e3 N
    # (relative 1e-16 → ~1e-13 N / 5 kg), so 2 s of integration may drift by far less than 1e-12 m.
    assert np.max(np.abs(traj)) < 1e-12


@pytest.mark.parametrize("P_cmd", [6.0e5, 7.0e5])  # 7e5 is clamped to the valve's 6e5
def test_static_reach_matches_equation_2(P_cmd):
    params = PmParams(friction_sign=0)
    plant = PmPlant(params)
    plant.simulate(np.full(6000, P_cmd))
    # Slow pole at 6e5 Pa: s² + (B/M)s + K/M with B/M ≈ 548, K/M ≈ 3367 → s ≈ −6.2 /s; after 6 s the
    # residual is ~e^-37 of 37 mm, far below the 1e-9 m tolerance.
    x_static = (0.0024 * 6e5 - 146.8 - 49.0) / (0.025 * 6e5 + 1819.6)  # (2) by hand
    assert plant.x_s == pytest.approx(x_static, abs=1e-9)
    assert plant.x[0] == pytest.approx(x_static - 236.2 / 6319.6, abs=1e-9)  # ≈ 0.0366 m: ks1 = 0.05 unreachable
    assert abs(plant.v) < 1e-9


def test_coulomb_friction_leaves_rest_point_within_its_band():
    plant = PmPlant()  # friction opposing motion (default)
    plant.simulate(np.full(6000, 6e5))
    x_static = (0.0024 * 6e5 - 195.8) / 16819.6
    band = M * 0.02 / 16819.6  # |K·Δx| ≤ M·m: Coulomb force can hold the mass off (2) by at most this
    assert abs(plant.x_s - x_static) <= band * 1.01  # 1 % for the numerical sliding near ẋ = 0


def test_substeps_converged():
    """Default substeps vs 10× more on a reference input crossing the K threshold and both B branches."""
    t = np.arange(1000) * 1e-3
    P = 1.8e5 + 1.0e5 * np.sin(2 * math.pi * t)
    ref = PmPlant(substeps=100).simulate(P)
    diffs = {S: np.max(np.abs(PmPlant(substeps=S).simulate(P)[:, 0] - ref[:, 0])) for S in (1, 2, 10)}
    assert diffs[10] < 1e-8  # the issue-3 criterion for the default substep count
    assert diffs[1] > diffs[2] > diffs[10]  # the error falls as the step shrinks


def test_damping_branch_follows_pressure_change_and_is_remembered():
    plant = PmPlant(branch=DEFLATION)
    plant.step(1.8e5)
    assert plant.branch == DEFLATION  # unchanged pressure keeps the branch
    plant.step(1.9e5)
    assert plant.branch == INFLATION
    plant.step(1.9e5)
    assert plant.branch == INFLATION
    plant.step(1.85e5)
    assert plant.branch == DEFLATION
    plant.step(-1.0)  # clamped to 0 Pa, a fall
    assert plant.branch == DEFLATION and plant.P == 0.0


def test_valve_lag_matches_closed_form():
    tau = 0.01
    plant = PmPlant(PmParams(valve_tau_s=tau))
    plant.step(3.0e5)
    # Ṗ = (P_cmd − P)/τ → P(dt) = P_cmd + (P0 − P_cmd)·e^(−dt/τ); RK4 at h/τ = 0.01 is exact to ~1e-12 relative.
    assert plant.P == pytest.approx(3.0e5 + (1.8e5 - 3.0e5) * math.exp(-1e-3 / tau), abs=1e-6)
    assert plant.branch == INFLATION


def test_acceleration_by_hand_with_friction():
    plant = PmPlant()
    x_s, v, P = 0.04, 0.1, 2.0e5
    B, K, F = -1.52e-4 * P + 2829.76, 0.025 * P + 1819.6, 0.0024 * P - 146.8
    d = 0.02 * 1 + 2.0 * v
    expected = (F - 49.0 - B * v - K * x_s - M * d) / M  # friction opposes motion
    assert plant._accel(x_s, v, P, INFLATION) == pytest.approx(expected, rel=1e-13)
    literal = PmPlant(PmParams(friction_sign=+1))
    assert literal._accel(x_s, v, P, INFLATION) == pytest.approx(expected + 2 * d, rel=1e-13)


@pytest.mark.parametrize("sign", [-1, 0])
def test_free_motion_energy_never_grows(sign):
    """Constant pressure, passive friction: ½Mv² + ½K(x_s − x_eq)² is non-increasing tick by tick."""
    params = PmParams(friction_sign=sign)
    plant = PmPlant(params, x1_m=0.005, x2_mps=0.05)
    K = params.spring(params.P0_Pa)
    x_eq = params.x0_m

    def energy() -> float:
        return 0.5 * M * plant.v**2 + 0.5 * K * (plant.x_s - x_eq) ** 2

    e_prev = energy()
    for _ in range(2000):
        plant.step(params.P0_Pa)
        e = energy()
        assert e <= e_prev * (1 + 1e-12) + 1e-18  # rounding slack only
        e_prev = e
    # Slow pole at P0 ≈ −K/B ≈ −2.3 /s: energy falls by ~e^(−9) in 2 s; 1e-3 leaves a wide margin.
    assert e_prev < 1e-3 * (0.5 * M * 0.05**2 + 0.5 * K * 0.005**2)


def test_bad_inputs_rejected():
    with pytest.raises(ValueError, match="finite"):
        PmPlant().step(float("nan"))
    with pytest.raises(ValueError, match="mass_kg"):
        PmParams(mass_kg=0.0)
    with pytest.raises(ValueError, match="friction_sign"):
        PmParams(friction_sign=2)
    with pytest.raises(ValueError, match="substeps"):
        PmPlant(substeps=0)
    with pytest.raises(ValueError, match="valve"):
        PmParams(valve_min_Pa=7e5)
