#!/bin/sh
# The shared recording of the ecosystem tests (ctest fixture ecosystem_log): pmilcd on the sim for
# 2 short trials (test/replay/replay-trial.toml, T = 0.5 s), recorded with scripts/lcm-record.sh
# exactly as docs/replay.md's recipe (a background job of a non-interactive shell, stopped with
# kill -INT), then checks that the logger is gone and the log is closed. Inside a private network
# namespace (SKIP 77 where refused).
# usage: record_log.sh PMILCD SRCDIR WORKDIR
set -u
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$(dirname "$0")/../../scripts/netns-run.sh" "$0" "$@"
pmilcd=$1; src=$2; work=$3
url='udpm://239.255.76.67:7667?ttl=0'
rm -rf "$work"; mkdir -p "$work"
log="$work/run.lcmlog"
"$src/scripts/lcm-record.sh" "$log" --lcm-url "$url" -q & rec=$!
sleep 1
if ! "$pmilcd" --config "$src/test/replay/replay-trial.toml" --trials 2 --lcm-url "$url" --state-dir "$work/state" \
     --quiet 2>"$work/pmilcd.err"; then
  cat "$work/pmilcd.err"; echo "FAIL pmilcd"; kill -INT $rec; wait $rec; exit 1
fi
sleep 0.5
kill -INT $rec; wait $rec; rc=$?
if kill -0 $rec 2>/dev/null; then echo "FAIL the logger still runs after kill -INT"; exit 1; fi
echo "ok   lcm-record.sh stopped by kill -INT in a script (exit $rc)"
[ -s "$log" ] || { echo "FAIL no log"; exit 1; }
echo "ok   recorded $(wc -c < "$log") bytes: $log"
