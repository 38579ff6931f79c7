// The C++ sim plant (sim/plant.hpp) driven by a pressure sequence on stdin (one value per
// line, Pa), printing "x1 x2" per tick (%.17g) — for plant_agreement.py, which runs the
// Python emulator plant (pm_plant.py) on the same sequence. Settings chosen to match
// pm_plant's conventions: physical model (44), 49 N, friction opposing motion, 10 RK4
// substeps per 1 ms tick, no end stops (pm_plant has none), start at x0 with P = P0 and
// the inflation branch.
#include <cstdio>
#include <limits>

#include "pmilc/sim/plant.hpp"

int main() {
  pmilc::sim::PlantSettings s;
  s.substeps_per_tick = 10;
  s.end_stop.min_contraction_m = -std::numeric_limits<double>::infinity();
  pmilc::sim::Plant plant(s, 1e-3);
  double P = 0.0;
  while (std::scanf("%lf", &P) == 1) {
    plant.step(P);
    std::printf("%.17g %.17g\n", plant.x_m(), plant.state().v_mps);
  }
  return 0;
}
