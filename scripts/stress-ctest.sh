#!/usr/bin/env bash
# Runs the ctest suite N times in a row with the host kept busy by stress-ng (issue 17 item 1:
# "no flaky test"), and prints one line per run and a summary.
# usage: scripts/stress-ctest.sh [N=5] [BUILD=build] [-- extra ctest args, e.g. -R 'netns|hw_|pmilcd_']
# env:   STRESS="--cpu 4 --io 2 --vm 1 --vm-bytes 256M" (the stress-ng load; "" = none)
#        JOBS (ctest -j, default nproc), LOG_DIR (default BUILD/stress-ctest)
# Exit 0 only if every run passed. stress-ng is bounded (--timeout) and stopped by its own PID.
set -uo pipefail
N=${1:-5}
BUILD=${2:-build}
shift $(( $# >= 2 ? 2 : $# ))
[ "${1:-}" = "--" ] && shift
EXTRA=("$@")
STRESS=${STRESS---cpu 4 --io 2 --vm 1 --vm-bytes 256M}
JOBS=${JOBS:-$(nproc)}
LOG_DIR=${LOG_DIR:-$BUILD/stress-ctest}
[[ "$N" =~ ^[1-9][0-9]*$ ]] || { echo "stress-ctest: N must be a positive integer (got '$N')" >&2; exit 2; }
[ -f "$BUILD/CTestTestfile.cmake" ] || { echo "stress-ctest: $BUILD is not a configured build (make configure build)" >&2; exit 2; }
mkdir -p "$LOG_DIR"

stress_pid=""
stop_stress() { [ -n "$stress_pid" ] && kill "$stress_pid" 2>/dev/null && wait "$stress_pid" 2>/dev/null; stress_pid=""; }
trap stop_stress EXIT INT TERM
if [ -n "$STRESS" ]; then
  command -v stress-ng >/dev/null || { echo "stress-ctest: stress-ng not installed (scripts/setup.sh installs it)" >&2; exit 2; }
  # Bounded even if this script is killed hard: 45 min per run is 1.5x the CI's 30-min budget.
  # shellcheck disable=SC2086
  stress-ng $STRESS --timeout "$((N * 45))m" --quiet &
  stress_pid=$!
  sleep 2
  kill -0 "$stress_pid" 2>/dev/null || { echo "stress-ctest: stress-ng $STRESS did not start" >&2; exit 2; }
fi

echo "stress-ctest: $N × ctest -j $JOBS ${EXTRA[*]:-(all)} in $BUILD under stress-ng ${STRESS:-(none)}; $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg)"
failed_runs=0
declare -A fails
for i in $(seq 1 "$N"); do
  log="$LOG_DIR/run-$i.log"
  t0=$(date +%s)
  (cd "$BUILD" && ctest --output-on-failure -j "$JOBS" --timeout 600 "${EXTRA[@]}") > "$log" 2>&1
  rc=$?
  dt=$(( $(date +%s) - t0 ))
  summary=$(grep -E '^[0-9]+% tests passed' "$log" | tail -1)
  bad=$(sed -n '/The following tests FAILED:/,$p' "$log" | grep -E '^\s+[0-9]+ - ' | sed -E 's/^\s+[0-9]+ - ([^ ]+).*/\1/' | tr '\n' ' ')
  for t in $bad; do fails[$t]=$(( ${fails[$t]:-0} + 1 )); done
  [ "$rc" -eq 0 ] || failed_runs=$((failed_runs + 1))
  echo "run $i/$N: exit $rc, ${dt} s, ${summary:-no ctest summary}${bad:+; failed: $bad}; load $(cut -d' ' -f1-3 /proc/loadavg) (log $log)"
done
stop_stress
echo "stress-ctest: $((N - failed_runs)) of $N runs passed"
for t in "${!fails[@]}"; do echo "  $t failed in ${fails[$t]} of $N runs"; done
[ "$failed_runs" -eq 0 ]
