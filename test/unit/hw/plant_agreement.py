"""C++ sim plant vs the Python emulator plant: same pressure sequence → same trajectory.

usage: plant_agreement.py HW_SIM_TRAJECTORY_BINARY
Both integrate (1)/(44) with RK4, 10 substeps per 1 ms tick, ZOH pressure, damping branch
chosen once per tick from the sign of P_k − P_{k−1} (kept when equal), friction −(m·sgn v + n·v).
The sequence mixes a 1 Hz sine around P0 (both branches), steps across the K threshold
1.75528e5 Pa, held values (branch memory) and the valve's ends 0 / 6e5 Pa. Tolerance 1e-9 m
(issue 5): the two implementations differ only in the order of floating-point operations
(the C++ side forms M·d then divides by M), i.e. ~1e-16 relative per step.
"""

import math
import subprocess
import sys

from pmilc_tools.pm_plant import PmPlant

TOL_M = 1e-9


def sequence() -> list[float]:
    P = []
    for k in range(3000):  # 3 s of the 1 Hz sine around P0 = 1.8e5 Pa, amplitude 1e5 Pa
        P.append(1.8e5 + 1.0e5 * math.sin(2 * math.pi * k / 1000))
    P += [1.7e5] * 300 + [1.8e5] * 300 + [1.75528e5] * 200 + [1.76e5] * 200  # steps across the K threshold
    P += [6.0e5] * 500 + [0.0] * 500 + [3.0e5] * 500                       # valve ends, then a mid step
    return P


def main() -> int:
    P = sequence()
    out = subprocess.run([sys.argv[1]], input="\n".join(f"{p:.17g}" for p in P), capture_output=True, text=True,
                         check=True).stdout.split("\n")
    cpp = [tuple(map(float, line.split())) for line in out if line.strip()]
    if len(cpp) != len(P):
        print(f"FAIL: C++ printed {len(cpp)} ticks for {len(P)} inputs")
        return 1
    plant = PmPlant()
    worst, worst_k = 0.0, -1
    for k, p in enumerate(P):
        x1, _ = plant.step(p)
        d = abs(x1 - cpp[k][0])
        if d > worst:
            worst, worst_k = d, k
    span = max(c[0] for c in cpp) - min(c[0] for c in cpp)
    print(f"{len(P)} ticks, x1 span {span:.4g} m, max |x1_cpp − x1_py| = {worst:.3g} m at tick {worst_k}")
    if worst > TOL_M:
        print(f"FAIL: above {TOL_M} m")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
