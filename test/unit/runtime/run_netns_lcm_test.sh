#!/bin/sh
# Multi-process LCM test inside a private network namespace: no packet leaves it.
# usage: run_netns_lcm_test.sh PUBLISHER PYTHON SUBSCRIBER_PY PYTHONPATH_DIR
set -u
URL='udpm://239.255.76.67:7667?ttl=0'
N=500
if [ "${PMILC_IN_NETNS:-}" != 1 ]; then
  if ! unshare -n true 2>/dev/null; then
    echo "SKIP: cannot create a network namespace (unshare -n needs CAP_SYS_ADMIN)"
    exit 77
  fi
  PMILC_IN_NETNS=1 exec unshare -n "$0" "$@"
fi
pub=$1 py=$2 sub=$3 pydir=$4
ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo || { echo "netns setup failed"; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
PYTHONPATH="$pydir" "$py" "$sub" "$URL" "$N" "$tmp/ready" &
spid=$!
i=0
while [ ! -e "$tmp/ready" ] && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
[ -e "$tmp/ready" ] || { echo "subscriber did not start"; kill $spid; exit 1; }
"$pub" "$URL" "$N" || { kill $spid; exit 1; }
wait $spid
