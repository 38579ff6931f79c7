"""Physical pneumatic-muscle plant for the rig emulator, written independently of the C++ sim.

Three-element model (1) with the identified parameters (44), in absolute contraction x_s:
    M·ẍ_s + B(P)·ẋ_s + K(P)·x_s = F(P) − M·g + F_fr                        (1)
reported as x = x_s − x0 with x0 the equilibrium (2) at the nominal pressure P0:
    K(P0)·x0 = F(P0) − M·g                                                 (2)
Friction: the paper's d(x) = m·sgn(x2) + n·x2 (V.B) is an acceleration [m/s²]. Applied by
default as a force opposing motion, F_fr = −M·(m·sgn(ẋ_s) + n·ẋ_s), with sgn(0) = 0;
friction_sign = +1 gives the literal (4) (d added, which accelerates motion), 0 turns it off.

Conventions (documented so the C++ sim can be compared line by line):
- Valve: the commanded pressure is clamped to [valve_min_Pa, valve_max_Pa] and held for the
  tick (zero-order hold). Without lag, P = clamped command for the whole tick. With a lag
  time constant τ > 0, P is a third state, Ṗ = (P_cmd − P)/τ, integrated with x_s, ẋ_s.
- Damping branch of (1)/(44): chosen once per tick, at its start: inflation if the clamped
  command is above the muscle pressure P at the tick start, deflation if below, unchanged
  (remembered across ticks and trials) if equal. Without lag, P at the tick start is the
  previous tick's clamped command.
- Spring branch of (44): K_low for P ≤ 1.75528e5 Pa, K_high above, evaluated at every RK4 stage.
- Integration: classic RK4 with `substeps` equal steps per tick.
SI units: Pa, m, m/s, kg, s, N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

INFLATION = "inflation"
DEFLATION = "deflation"


@dataclass(frozen=True)
class PmParams:
    # (44): B(P) [N·s/m] by branch, F(P) [N], K(P) [N/m] piecewise; coefficients slope [·/Pa], offset.
    B_inflation: tuple[float, float] = (-1.52e-4, 2829.76)
    B_deflation: tuple[float, float] = (-1.25e-3, 3068.4)
    F: tuple[float, float] = (0.0024, -146.8)
    K_low: tuple[float, float] = (-0.205, 39542.0)    # 0 < P ≤ K_threshold_Pa
    K_high: tuple[float, float] = (0.025, 1819.6)     # K_threshold_Pa < P ≤ 6e5 Pa
    K_threshold_Pa: float = 1.75528e5
    gravity_mps2: float = 9.81                        # the value that makes the paper's 49 N load 4.995 kg
    mass_kg: float = 49.0 / 9.81
    P0_Pa: float = 1.8e5                              # nominal pressure of V.B/V.C
    friction_m_mps2: float = 0.02                     # Coulomb part of d (V.B) [m/s²]
    friction_n_per_s: float = 2.0                     # viscous part of d (V.B) [1/s]
    friction_sign: int = -1                           # −1 opposes motion (default), +1 literal (4), 0 off
    valve_min_Pa: float = 0.0                         # VPPM-6L range 0–6 bar
    valve_max_Pa: float = 6.0e5
    valve_tau_s: float = 0.0                          # first-order valve lag; 0 = none

    def __post_init__(self) -> None:
        checks = [
            (self.mass_kg > 0, f"mass_kg must be > 0, got {self.mass_kg}"),
            (self.gravity_mps2 >= 0, f"gravity_mps2 must be ≥ 0, got {self.gravity_mps2}"),
            (self.valve_max_Pa > self.valve_min_Pa >= 0,
             f"need 0 ≤ valve_min_Pa < valve_max_Pa, got {self.valve_min_Pa}, {self.valve_max_Pa}"),
            (self.valve_tau_s >= 0, f"valve_tau_s must be ≥ 0, got {self.valve_tau_s}"),
            (self.friction_sign in (-1, 0, 1), f"friction_sign must be -1, 0 or 1, got {self.friction_sign}"),
            (self.friction_m_mps2 >= 0 and self.friction_n_per_s >= 0, "friction coefficients must be ≥ 0"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(f"PmParams: {msg}")
        values = [self.mass_kg, self.gravity_mps2, self.P0_Pa, self.K_threshold_Pa, self.friction_m_mps2,
                  self.friction_n_per_s, self.valve_min_Pa, self.valve_max_Pa, self.valve_tau_s,
                  *self.B_inflation, *self.B_deflation, *self.F, *self.K_low, *self.K_high]
        if not all(math.isfinite(v) for v in values):
            raise ValueError("PmParams: every parameter must be finite")
        if self.spring(self.P0_Pa) <= 0:
            raise ValueError(f"PmParams: K(P0) must be > 0 at P0 = {self.P0_Pa} Pa")

    # (44)
    def spring(self, P: float) -> float:
        k1, k0 = self.K_low if P <= self.K_threshold_Pa else self.K_high
        return k1 * P + k0

    def damping(self, P: float, branch: str) -> float:
        b1, b0 = self.B_inflation if branch == INFLATION else self.B_deflation
        return b1 * P + b0

    def force(self, P: float) -> float:
        f1, f0 = self.F
        return f1 * P + f0

    def equilibrium_contraction(self, P: float) -> float:
        """(2): x_s at rest under constant pressure P [m] (also the static reach at P)."""
        return (self.force(P) - self.mass_kg * self.gravity_mps2) / self.spring(P)

    @property
    def x0_m(self) -> float:
        return self.equilibrium_contraction(self.P0_Pa)


class PmPlant:
    """One muscle, stepped tick by tick with a zero-order-held pressure command."""

    def __init__(self, params: PmParams | None = None, dt_s: float = 1e-3, substeps: int = 10,
                 x1_m: float = 0.0, x2_mps: float = 0.0, branch: str = INFLATION):
        self.p = params or PmParams()
        if not (dt_s > 0 and math.isfinite(dt_s)):
            raise ValueError(f"PmPlant: dt_s must be a positive finite number, got {dt_s}")
        if not (isinstance(substeps, int) and substeps >= 1):
            raise ValueError(f"PmPlant: substeps must be an integer ≥ 1, got {substeps}")
        if branch not in (INFLATION, DEFLATION):
            raise ValueError(f"PmPlant: branch must be '{INFLATION}' or '{DEFLATION}', got {branch!r}")
        self.dt_s = dt_s
        self.substeps = substeps
        self.x0_m = self.p.x0_m
        # State: absolute contraction [m], its rate [m/s], muscle pressure [Pa], damping branch.
        self.x_s = self.x0_m + x1_m
        self.v = x2_mps
        self.P = self.p.P0_Pa
        self.branch = branch

    @property
    def x(self) -> tuple[float, float]:
        """(x1, x2) = (x_s − x0, ẋ_s) [m, m/s]."""
        return self.x_s - self.x0_m, self.v

    def _accel(self, x_s: float, v: float, P: float, branch: str) -> float:
        p = self.p
        sgn = (v > 0.0) - (v < 0.0)  # sgn(0) = 0: no Coulomb force at rest
        d = p.friction_m_mps2 * sgn + p.friction_n_per_s * v  # d(x) of V.B [m/s²]
        F_fr = p.friction_sign * p.mass_kg * d
        return (p.force(P) - p.mass_kg * p.gravity_mps2 - p.damping(P, branch) * v - p.spring(P) * x_s
                + F_fr) / p.mass_kg  # (1)

    def _deriv(self, s: tuple[float, float, float], P_cmd: float, branch: str) -> tuple[float, float, float]:
        x_s, v, P = s
        dP = (P_cmd - P) / self.p.valve_tau_s if self.p.valve_tau_s > 0 else 0.0
        return v, self._accel(x_s, v, P, branch), dP

    def step(self, P_cmd_Pa: float) -> tuple[float, float]:
        """Advance one tick under the commanded pressure [Pa]; returns (x1, x2) at the tick end."""
        if not math.isfinite(P_cmd_Pa):
            raise ValueError(f"PmPlant.step: commanded pressure must be finite, got {P_cmd_Pa}")
        P_cmd = min(max(P_cmd_Pa, self.p.valve_min_Pa), self.p.valve_max_Pa)
        if P_cmd > self.P:
            self.branch = INFLATION
        elif P_cmd < self.P:
            self.branch = DEFLATION
        if self.p.valve_tau_s == 0:
            self.P = P_cmd
        s = (self.x_s, self.v, self.P)
        h = self.dt_s / self.substeps
        for _ in range(self.substeps):
            k1 = self._deriv(s, P_cmd, self.branch)
            k2 = self._deriv(tuple(a + 0.5 * h * b for a, b in zip(s, k1)), P_cmd, self.branch)
            k3 = self._deriv(tuple(a + 0.5 * h * b for a, b in zip(s, k2)), P_cmd, self.branch)
            k4 = self._deriv(tuple(a + h * b for a, b in zip(s, k3)), P_cmd, self.branch)
            s = tuple(a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4))
        self.x_s, self.v, self.P = s
        return self.x

    def simulate(self, P_cmd_Pa) -> np.ndarray:
        """Run a command sequence [Pa]; returns an (N, 2) array of (x1, x2) at each tick end."""
        return np.array([self.step(float(P)) for P in np.asarray(P_cmd_Pa, dtype=float)]).reshape(-1, 2)
