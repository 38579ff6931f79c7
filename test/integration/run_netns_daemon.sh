#!/bin/sh
# pmilcd + two Python LCM subscribers (one fast, checking; one slow) inside a private
# network namespace with the default URL: no packet leaves the namespace.
# usage: run_netns_daemon.sh PMILCD PYTHON PYDIR CONFIG WORKDIR
set -u
URL='udpm://239.255.76.67:7667?ttl=0'
TRIALS=3
N=500
# Re-executed inside the namespace by scripts/netns-run.sh (lo multicast set up there; SKIP 77 where refused).
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$(dirname "$0")/../../scripts/netns-run.sh" "$0" "$@"
pmilcd=$1 py=$2 pydir=$3 config=$4 work=$5
here=$(dirname "$0")
rm -rf "$work" && mkdir -p "$work"
# The checking subscriber asks for a 4 MiB receive buffer (≈ 6 s of 1 kHz states; the default 208 KiB
# is ≈ 0.3 s, which a loaded host can starve a SCHED_OTHER Python process for: issue 17). The slow one
# keeps the default: it exists to fall behind.
PYTHONPATH="$pydir" "$py" "$here/lcm_subscriber.py" "$URL&recv_buf_size=4194304" $TRIALS $N "$work/ready-fast" > "$work/fast.log" 2>&1 &
fast=$!
PYTHONPATH="$pydir" "$py" "$here/lcm_subscriber.py" "$URL" $TRIALS $N "$work/ready-slow" slow > "$work/slow.log" 2>&1 &
slow=$!
i=0
while { [ ! -e "$work/ready-fast" ] || [ ! -e "$work/ready-slow" ]; } && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
[ -e "$work/ready-fast" ] && [ -e "$work/ready-slow" ] || { echo "subscribers did not start"; kill $fast $slow; exit 1; }
# --realtime where SCHED_FIFO is permitted: without it the daemon's timing bounds below measured the host
# (under stress-ng beside 6 builds a SCHED_OTHER loop ended trials 1.6 s apart for T = 0.5 s; issue 17).
rt=""
[ "${PMILC_TEST_NO_RT:-}" != 1 ] && chrt -f 1 true 2>/dev/null && rt="--realtime"
"$pmilcd" --config "$config" --trials $TRIALS --lcm-url "$URL" --state-dir "$work/state" --quiet $rt
rc=$?
wait $fast; frc=$?
wait $slow
cat "$work/fast.log"
[ $rc -eq 0 ] || { echo "pmilcd exit $rc"; exit 1; }
exit $frc
