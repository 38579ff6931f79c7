#!/usr/bin/env bash
# Issue 17 item 3: what realtime.io_priority buys under a CPU hog. The documented emulator recipe
# (scripts/stress-recipe.sh, one run each) alternately with the I/O threads at SCHED_FIFO
# io_priority (default 60: the hw link's receive thread, LCM, state saving) and at 0 (SCHED_OTHER),
# in the order AB BA AB …, beside one stress-ng window (default `--cpu 2`, ≤ 170 s). Prints per
# run the trips and the link's counts (reads_no_new: ticks with no new sample; frames_too_old), and
# a summary per setting.
# usage: scripts/stress-io-priority.sh [ROUNDS=6] [BUILD=build]   env: STRESS, IO_PRIORITY_ON (60)
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$root/scripts/netns-run.sh" "$0" "$@"
ROUNDS=${1:-6}
BUILD=${2:-build}
STRESS=${STRESS:---cpu 2}
ON=${IO_PRIORITY_ON:-60}
WORK=${WORK:-$BUILD/stress-io-priority}
rm -rf "$WORK" && mkdir -p "$WORK"
# shellcheck disable=SC2086
stress-ng $STRESS --timeout 170s --quiet & stress_pid=$!
trap 'kill $stress_pid 2>/dev/null; wait $stress_pid 2>/dev/null' EXIT INT TERM
sleep 1
echo "stress-io-priority: $ROUNDS rounds, io_priority $ON vs 0, stress-ng $STRESS; load $(cut -d' ' -f1-3 /proc/loadavg)"
for r in $(seq 1 "$ROUNDS"); do
  order="$ON 0"; [ $((r % 2)) -eq 0 ] && order="0 $ON"
  for p in $order; do
    kill -0 "$stress_pid" 2>/dev/null || { echo "stress-io-priority: stress-ng window over, stopping at round $r"; break 2; }
    line=$(IO_PRIORITY=$p WORK="$WORK/io$p-r$r" STRESS="" "$root/scripts/stress-recipe.sh" 1 "$BUILD" | grep -E '^run 1:|^    ')
    echo "io_priority $p round $r: ${line#run 1: }"
  done
done | tee "$WORK/runs.txt"
for p in "$ON" 0; do
  grep "^io_priority $p round" "$WORK/runs.txt" | awk -v p="$p" '
    { n++; for (i = 1; i <= NF; i++) { if ($i == "trips") t += $(i+1) + 0
        if ($i ~ /^reads_no_new=/) { split($i, a, "="); rn += a[2] } if ($i ~ /^frames_too_old=/) { split($i, b, "="); ft += b[2] } } }
    END { printf "io_priority %s: %d runs, %d trips, reads_no_new %d (%.0f per run), frames_too_old %d\n", p, n, t, rn, n ? rn / n : 0, ft }'
done
