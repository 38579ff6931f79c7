#!/bin/sh
# hw_e2e over LCM inside a private network namespace: no packet leaves it.
# usage: run_netns_hw_lcm.sh HW_E2E PYTHON SCENARIO   (PYTHONPATH must reach pmilc_tools and pmilc_io)
set -u
if [ "${PMILC_IN_NETNS:-}" != 1 ]; then
  if ! unshare -n true 2>/dev/null; then
    echo "SKIP: cannot create a network namespace (unshare -n needs CAP_SYS_ADMIN)"
    exit 77
  fi
  PMILC_IN_NETNS=1 exec unshare -n "$0" "$@"
fi
ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo || { echo "netns setup failed"; exit 1; }
exec "$1" "$2" "$3" lcm
