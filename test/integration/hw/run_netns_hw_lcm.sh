#!/bin/sh
# hw_e2e over LCM inside a private network namespace: no packet leaves it.
# usage: run_netns_hw_lcm.sh HW_E2E PYTHON SCENARIO   (PYTHONPATH must reach pmilc_tools and pmilc_io)
set -u
# Re-executed inside the namespace by scripts/netns-run.sh (lo multicast set up there; SKIP 77 where refused).
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$(dirname "$0")/../../../scripts/netns-run.sh" "$0" "$@"
exec "$(dirname "$0")/run_rt.sh" "$1" "$2" "$3" lcm  # SCHED_FIFO where permitted (run_rt.sh)
