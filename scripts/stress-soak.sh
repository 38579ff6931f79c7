#!/usr/bin/env bash
# make soak: pmilcd --realtime on the sim backend for SOAK_S seconds (default 3600) with an LCM
# subscriber and lcm-logger attached, then pmilc-replay --verify of the log (scripts/stress_soak.py
# says what is checked). NOT in CI. Runs inside a private network namespace (scripts/netns-run.sh).
# usage: scripts/stress-soak.sh [BUILD=build] [SOAK_S=3600] [CONFIG=configs/default.toml]
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$root/scripts/netns-run.sh" "$0" "$@"
BUILD=$(cd "${1:-build}" && pwd)
for b in pmilcd pmilc-replay; do
  [ -x "$BUILD/bin/$b" ] || { echo "stress-soak: $BUILD/bin/$b not built" >&2; exit 2; }
done
exec "$root/.venv/bin/python" "$root/scripts/stress_soak.py" "$BUILD" "${2:-3600}" "${3:-$root/configs/default.toml}" \
  "${WORK:-$BUILD/soak}"
