#!/usr/bin/env bash
# Issue 15 end to end, outside CI: pmilcd --identify (the full ≤ 90 s experiment) against pmilc-rig playing a
# muscle off from (44) over the unix CAN link, recorded by lcm-logger, then pmilc-identify on the log, checked
# against the emulator's muscle (test/integration/hw/identify_e2e.py states the checks and tolerances).
#   scripts/identify-e2e.sh [BUILD=build] [WORK=/tmp/pmilc-identify-e2e]     (in a private network namespace)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(cd "${1:-$ROOT/build}" && pwd)
WORK=${2:-/tmp/pmilc-identify-e2e}
PY=${PMILC_PYTHON:-$ROOT/.venv/bin/python}
export PYTHONPATH="$ROOT/python:$BUILD/python${PYTHONPATH:+:$PYTHONPATH}" PYTHONDONTWRITEBYTECODE=1
exec "$ROOT/scripts/netns-run.sh" "$PY" "$ROOT/test/integration/hw/identify_e2e.py" "$BUILD/bin/pmilcd" \
  "$BUILD/bin/pmilc-identify" "$PY" "$ROOT/configs/rig-hw.toml" "$WORK" full
