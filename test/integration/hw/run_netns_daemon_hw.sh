#!/bin/sh
# daemon_hw_cases.py inside a private network namespace: pmilcd's telemetry (and, with LINK = lcm,
# the I/O node's messages) on udpm://239.255.76.67:7667?ttl=0 never leave it.
# usage: run_netns_daemon_hw.sh LINK CASE PMILCD PYTHON CONFIG WORK   (PYTHONPATH: pmilc_tools, pmilc_lcm, pmilc_io)
set -u
# Re-executed inside the namespace by scripts/netns-run.sh (lo multicast set up there; SKIP 77 where refused).
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$(dirname "$0")/../../../scripts/netns-run.sh" "$0" "$@"
exec "$4" "$(dirname "$0")/daemon_hw_cases.py" "$@"
