#!/usr/bin/env bash
# The main job of `make run`. For now: the paper study on the simulated plant.
set -euo pipefail
build="${1:-build}"
if [ -x "$build/bin/pmilcd" ]; then
  exec "$build/bin/pmilcd" --config configs/default.toml --trials 20
fi
exec "$build/bin/pmilc-sim" --config configs/paper-sim.toml --iterations 20
