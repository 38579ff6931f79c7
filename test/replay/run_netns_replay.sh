#!/bin/sh
# Runs a replay case script (replay_cases.py, replay_gap_cases.py) inside a private network namespace
# (loopback multicast only, the default URL with ttl=0): pmilcd, lcm-logger and lcm-logplayer never
# reach a real network.
# usage: run_netns_replay.sh PYTHON SCRIPT PYDIR LCMBIN PMILCD REPLAY SRCDIR PYSRC WORKDIR
set -u
# Re-executed inside the namespace by scripts/netns-run.sh (lo multicast set up there; SKIP 77 where refused).
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$(dirname "$0")/../../scripts/netns-run.sh" "$0" "$@"
py=$1
script=$2
shift 2
exec "$py" "$(dirname "$0")/$script" "$@"
