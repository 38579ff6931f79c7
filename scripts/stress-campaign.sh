#!/usr/bin/env bash
# pmilcd --realtime under stress, on the sim and on the hw backend against pmilc-rig (issue 17 item 3;
# NOT in CI: each case runs STRESS_S seconds). Stressors: cpu (stress-ng hogs on every core), mem
# (2 × 1 GiB of memory pressure), disk (heavy writes on the state dir's file system), lcm-flood
# (garbage datagrams on the daemon's multicast group). Checks and figures: scripts/stress_campaign.py.
# usage: scripts/stress-campaign.sh [STRESS_S=600] [BUILD=build]
# env:   CALM_S (seconds after the stress stops, default 10), BACKENDS (default sim,hw),
#        STRESSORS (default cpu,mem,disk,lcm-flood), WORK (default BUILD/stress-campaign)
# Runs inside a private network namespace (scripts/netns-run.sh). Exit 0 when every case passed its checks.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$root/scripts/netns-run.sh" "$0" "$@"
STRESS_S=${1:-600}
BUILD=$(cd "${2:-build}" && pwd)
command -v stress-ng >/dev/null || { echo "stress-campaign: stress-ng not installed (scripts/setup.sh)" >&2; exit 2; }
[ -x "$BUILD/bin/pmilcd" ] || { echo "stress-campaign: $BUILD/bin/pmilcd not built" >&2; exit 2; }
exec "$root/.venv/bin/python" "$root/scripts/stress_campaign.py" "$BUILD" "$STRESS_S" "${CALM_S:-10}" \
  "${BACKENDS:-sim,hw}" "${STRESSORS:-cpu,mem,disk,lcm-flood}" "${WORK:-$BUILD/stress-campaign}"
