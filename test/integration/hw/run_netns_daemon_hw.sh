#!/bin/sh
# daemon_hw_cases.py inside a private network namespace: pmilcd's telemetry (and, with LINK = lcm,
# the I/O node's messages) on udpm://239.255.76.67:7667?ttl=0 never leave it.
# usage: run_netns_daemon_hw.sh LINK CASE PMILCD PYTHON CONFIG WORK   (PYTHONPATH: pmilc_tools, pmilc_lcm, pmilc_io)
set -u
if [ "${PMILC_IN_NETNS:-}" != 1 ]; then
  if ! unshare -n true 2>/dev/null; then
    echo "SKIP: cannot create a network namespace (unshare -n needs CAP_SYS_ADMIN)"
    exit 77
  fi
  PMILC_IN_NETNS=1 exec unshare -n "$0" "$@"
fi
ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo || { echo "netns setup failed"; exit 1; }
exec "$4" "$(dirname "$0")/daemon_hw_cases.py" "$@"
