#!/usr/bin/env bash
# The documented emulator recipe (docs/hardware.md "Against the emulator"), RUNS times: pmilc-rig
# on the unix CAN link (SCHED_FIFO 70 by default), pmilcd --backend hw --realtime, 3 trials of configs/rig-hw.toml
# (T = 2 s). Per run: the trips with the stall each names (the daemon's own lateness record), and
# the emulator's SENSOR gap distribution. Issue 17 item 2: goal 0 trips in 50 runs, idle and with
# `stress-ng --cpu 1` beside it (STRESS="--cpu 1").
# usage: scripts/stress-recipe.sh [RUNS=50] [BUILD=build]
# env:   STRESS (stress-ng arguments, default none), TRIALS (default 3), RIG_ARGS (extra pmilc-rig
#        arguments), IO_PRIORITY (sets realtime.io_priority in the config copy; 0 = I/O threads
#        SCHED_OTHER; scripts/stress-io-priority.sh compares), WORK (default BUILD/stress-recipe), STRESS_WINDOW_S (default 170: stress-ng runs in
#        windows of at most this long, on a shared machine) and STRESS_PAUSE_S (default 60: the pause
#        between windows, no run during it). Runs inside a private network namespace
#        (scripts/netns-run.sh: the daemon's telemetry stays there).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$root/scripts/netns-run.sh" "$0" "$@"
RUNS=${1:-50}
BUILD=${2:-build}
TRIALS=${TRIALS:-3}
STRESS=${STRESS:-}
WORK=${WORK:-$BUILD/stress-recipe}
PMILCD="$BUILD/bin/pmilcd"
RIG="$root/.venv/bin/pmilc-rig"
[ -x "$PMILCD" ] || { echo "stress-recipe: $PMILCD not built" >&2; exit 2; }
[ -x "$RIG" ] || { echo "stress-recipe: $RIG missing (scripts/setup.sh)" >&2; exit 2; }
rm -rf "$WORK" && mkdir -p "$WORK"
sock="$WORK/pmilc-rig.sock"
# The recipe's "copy of configs/rig-hw.toml with link = unix:…".
sed -e "s|^link = .*|link = \"unix:$sock\"|" ${IO_PRIORITY:+-e "s|^io_priority = .*|io_priority = $IO_PRIORITY|"} \
  "$root/configs/rig-hw.toml" > "$WORK/my-rig-hw.toml"

stress_pid="" stress_t0=0 stress_s=0
STRESS_WINDOW_S=${STRESS_WINDOW_S:-170}
STRESS_PAUSE_S=${STRESS_PAUSE_S:-60}
stop_stress() { [ -n "$stress_pid" ] && kill "$stress_pid" 2>/dev/null && wait "$stress_pid" 2>/dev/null
                [ -n "$stress_pid" ] && stress_s=$((stress_s + SECONDS - stress_t0)); stress_pid=""; }
start_stress() {
  # shellcheck disable=SC2086
  stress-ng $STRESS --timeout "$((STRESS_WINDOW_S + 15))s" --quiet & stress_pid=$!
  stress_t0=$SECONDS
  sleep 1
}
trap stop_stress EXIT INT TERM
[ -n "$STRESS" ] && start_stress
echo "stress-recipe: $RUNS runs of $TRIALS trials, stress-ng ${STRESS:-(none)}; $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg)"
tripped_runs=0 total_trips=0 worst_gap=0 failed=0
for i in $(seq 1 "$RUNS"); do
  # A run takes ≈ 10 s: a new stress window when this one would end inside the run.
  if [ -n "$STRESS" ] && [ $((SECONDS - stress_t0 + 12)) -gt "$STRESS_WINDOW_S" ]; then
    stop_stress; echo "stress-recipe: stress-ng paused ${STRESS_PAUSE_S} s (windows ≤ ${STRESS_WINDOW_S} s)"
    sleep "$STRESS_PAUSE_S"; start_stress
  fi
  rm -f "$sock"
  # shellcheck disable=SC2086
  "$RIG" --can "pmilc_unix:$sock" --exit-when-host-leaves --gap-stats "$WORK/gaps-$i.json" ${RIG_ARGS:-} \
    > "$WORK/rig-$i.log" 2>&1 &
  rig=$!
  for _ in $(seq 50); do [ -S "$sock" ] && break; sleep 0.1; done
  "$PMILCD" --config "$WORK/my-rig-hw.toml" --backend hw --realtime --trials "$TRIALS" --state-dir "$WORK/st-$i" \
    > "$WORK/pmilcd-$i.out" 2> "$WORK/pmilcd-$i.err"
  rc=$?
  wait "$rig"
  trips=$(grep -c 'supervisor trip:' "$WORK/pmilcd-$i.err")
  gaps=$(python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print(f\"{s['p99_us']:.0f} {s['max_us']:.0f} {s['over_limit']}\")" \
         "$WORK/gaps-$i.json" 2>/dev/null || echo "- - -")
  read -r p99 mx over <<< "$gaps"
  [ "$mx" != "-" ] && [ "${mx%.*}" -gt "$worst_gap" ] && worst_gap=${mx%.*}
  [ "$rc" -eq 0 ] || failed=$((failed + 1))
  if [ "$trips" -gt 0 ]; then tripped_runs=$((tripped_runs + 1)); total_trips=$((total_trips + trips)); fi
  # The link's own counts: ticks that found no new sample, frames dropped as older than max_sample_age_s.
  link=$(grep -o 'reads_no_new=[0-9]*\|frames_too_old=[0-9]*' "$WORK/pmilcd-$i.err" | tr '\n' ' ')
  echo "run $i: exit $rc, trips $trips; rig SENSOR gaps p99 ${p99} µs max ${mx} µs, ${over} > 1250 µs; link ${link:-(none)}; load $(cut -d' ' -f1 /proc/loadavg)"
  grep 'supervisor trip:' "$WORK/pmilcd-$i.err" | sed 's/^/    /'
  [ "$rc" -eq 0 ] || tail -3 "$WORK/pmilcd-$i.err" | sed 's/^/    /'
done
stop_stress
echo "stress-recipe: $tripped_runs of $RUNS runs tripped ($total_trips trips), $failed exited non-zero; worst SENSOR gap ${worst_gap} µs; stress-ng ${STRESS:-(none)}${STRESS:+ for ${stress_s} s}"
[ "$tripped_runs" -eq 0 ] && [ "$failed" -eq 0 ]
