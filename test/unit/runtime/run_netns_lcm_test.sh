#!/bin/sh
# Multi-process LCM test inside a private network namespace: no packet leaves it.
# usage: run_netns_lcm_test.sh PUBLISHER PYTHON SUBSCRIBER_PY PYTHONPATH_DIR
set -u
URL='udpm://239.255.76.67:7667?ttl=0'
N=500
# Re-executed inside the namespace by scripts/netns-run.sh (lo multicast set up there; SKIP 77 where refused).
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$(dirname "$0")/../../../scripts/netns-run.sh" "$0" "$@"
pub=$1 py=$2 sub=$3 pydir=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# The subscriber's 4 MiB receive buffer holds the whole run's 500 states (the default 208 KiB held
# ≈ 0.3 s: a loaded host could starve the Python process that long and lose states; issue 17).
PYTHONPATH="$pydir" "$py" "$sub" "$URL&recv_buf_size=4194304" "$N" "$tmp/ready" &
spid=$!
i=0
while [ ! -e "$tmp/ready" ] && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
[ -e "$tmp/ready" ] || { echo "subscriber did not start"; kill $spid; exit 1; }
"$pub" "$URL" "$N" || { kill $spid; exit 1; }
wait $spid
