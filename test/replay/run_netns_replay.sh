#!/bin/sh
# Runs replay_cases.py inside a private network namespace (loopback multicast only, the
# default URL with ttl=0): pmilcd, lcm-logger and lcm-logplayer never reach a real network.
# usage: run_netns_replay.sh PYTHON PYDIR LCMBIN PMILCD REPLAY SRCDIR WORKDIR
set -u
if [ "${PMILC_IN_NETNS:-}" != 1 ]; then
  if ! unshare -n true 2>/dev/null; then
    echo "SKIP: cannot create a network namespace (unshare -n needs CAP_SYS_ADMIN)"
    exit 77
  fi
  PMILC_IN_NETNS=1 exec unshare -n "$0" "$@"
fi
ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo || { echo "netns setup failed"; exit 1; }
py=$1
shift
exec "$py" "$(dirname "$0")/replay_cases.py" "$@"
