#!/usr/bin/env bash
# A refactor's proof (issue 16): regenerates every output a tick change could move, from one build,
# into OUT, and with BASELINE diffs OUT against a directory made the same way from another build.
#   scripts/check-identical.sh BUILD OUT [BASELINE]
#     BUILD: a build dir with bin/pmilc-sim, pmilcd, pmilc-replay (and python/ lcmtypes, as `make build`)
#     OUT:   created (emptied first); BASELINE: an OUT of the build to compare with
# What it writes (all deterministic; wall-clock columns are dropped, they measure the host):
#   sim/<config>__<law>.{json,txt,rc} + csv/: pmilc-sim, 20 trials, every shipped config (configs/,
#     docs/results/configs/) × every law, CSV of trials 1 and 20; txt = stdout (table, feasibility)
#   sim/dropout__<law>.*: the replay scenario with a 30 ms sensor dropout (the study's estimator
#     input across a gap; issue 16 changed it on purpose: update_sample, as the daemon)
#   daemon/<case>/{table.txt,log.txt,verify.txt,verify.csv,rc}: pmilcd on the sim backend recorded by
#     lcm-logger in a private network namespace: the per-trial table without the overruns and
#     lateness columns, the log's STATE/TRIAL/BUFFERS messages without wall-clock fields
#     (scripts/dump-lcmlog.py), and pmilc-replay --verify of the log (message + per-tick CSV)
# SKIP_QC=1 leaves out the slow 20 µs (-qc) configs; PARTIAL=1 compares only the files OUT has.
# Exit: 0 done (and identical to BASELINE), 1 a difference (listed), 2 bad usage, 77 no netns.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
[[ $# -ge 2 ]] || { echo "usage: check-identical.sh BUILD OUT [BASELINE]" >&2; exit 2; }
# The daemon runs talk LCM multicast: the whole script runs in a private network namespace.
[[ "${PMILC_IN_NETNS:-}" == 1 ]] || exec "$ROOT/scripts/netns-run.sh" "$0" "$@"
BUILD=$(cd "$1" && pwd)
OUT=$2
BASE=${3:-}
BIN=$BUILD/bin
PY=${PMILC_PYTHON:-$ROOT/.venv/bin/python}
ITER=${ITER:-20}
LAWS=(rcilc rcilc-paper pd-ilc inverse-ilc noilc)
URL='udpm://239.255.76.67:7667?ttl=0'
SITE=$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
LOGGER=$(readlink -f "$SITE/bin/lcm-logger")
export PYTHONPATH="$BUILD/python${PYTHONPATH:+:$PYTHONPATH}"
for b in pmilc-sim pmilcd pmilc-replay; do [[ -x $BIN/$b ]] || { echo "check-identical: $BIN/$b missing" >&2; exit 2; }; done

rm -rf "$OUT"
mkdir -p "$OUT/sim" "$OUT/daemon" "$OUT/scenarios"
OUT=$(cd "$OUT" && pwd)

# The dropout scenario: replay-trial.toml with the finite-difference estimator and a 30 ms gap in trial 2.
DROP=$OUT/scenarios/dropout.toml
sed 's/^kind = "kalman"/kind = "finite-difference"/' "$ROOT/test/replay/replay-trial.toml" > "$DROP"
printf '\n[[faults]]\nkind = "sensor-dropout"\ntrial = 2\nstart_s = 0.2\nduration_s = 0.03\nmagnitude = 0.0\n' >> "$DROP"
# The daemon's copies: the supervisor's wall-clock checks (overrun runs, stale sample, stuck sensor, tracking and
# valve windows, all timed in ns) must not trip on a loaded machine's stalls: set to their widest. On the sim
# backend everything else is per tick, so the run is deterministic. (The estimator's gap limit follows
# stale_after: 10 s = 10001 ticks; the dropout case's 30 ms gap is bridged under 0.2 s or 10 s alike.)
wallclock_free() {  # in out
  "$PY" - "$1" "$2" <<'PYEOF'
import re, sys
src, dst = sys.argv[1:3]
wide = {"overrun_run_limit": "1000000", "stale_after_s": "10.0", "stuck_after_s": "10.0",
        "tracking_window_s": "10.0", "valve_follow_window_s": "10.0"}
out, section, seen = [], None, set()
for line in open(src).read().split("\n"):
    m = re.match(r"\[([^\]]+)\]", line)
    if m:
        if section == "supervisor":
            out.extend(f"{k} = {v}" for k, v in wide.items() if k not in seen)
        section = m.group(1)
    k = re.match(r"(\w+)\s*=", line)
    if section == "supervisor" and k and k.group(1) in wide:
        seen.add(k.group(1))
        line = f"{k.group(1)} = {wide[k.group(1)]}"
    out.append(line)
if section == "supervisor":
    out.extend(f"{k} = {v}" for k, v in wide.items() if k not in seen)
assert "[supervisor]" in "\n".join(out), src
open(dst, "w").write("\n".join(out) + "\n")
PYEOF
}
wallclock_free "$ROOT/configs/default.toml" "$OUT/scenarios/daemon-default.toml"
wallclock_free "$ROOT/test/replay/replay-trial.toml" "$OUT/scenarios/daemon-kalman.toml"
wallclock_free "$DROP" "$OUT/scenarios/daemon-dropout.toml"

sim_case() {  # name config law
  local d=$OUT/sim/$1__$3 rc=0
  "$BIN/pmilc-sim" --config "$2" --controller "$3" --iterations "$ITER" --allow-infeasible --json "$d.json" \
    --csv "$d.csv" --csv-trials 1,"$ITER" > "$d.txt" 2> "$d.err" || rc=$?
  echo "$rc" > "$d.rc"
  sed -i '/^wall time /d' "$d.txt"  # the run's duration: measures the host
  # stderr: the one-line refusal (kept), progress lines (kept); nothing timed is printed there.
}
# Table without the columns that measure the host (overruns, p99 lateness) and the summary line's timing.
strip_table() { awk '/^ *trial / {print $1, $2, $3, $4, "note"; next} /^ *[0-9]+ / {$5 = ""; $6 = ""; print; next}' "$1"; }

# The logger at SCHED_FIFO where allowed: on a loaded machine a normal-priority logger loses packets.
CHRT=(); chrt -f 20 true 2> /dev/null && CHRT=(chrt -f 20)
daemon_case() {  # name config trials; a recording that lost messages (verify: "skips") is retried twice
  local attempt
  for attempt in 1 2 3; do
    daemon_run "$@"
    grep -q "the log skips" "$OUT/daemon/$1/verify.txt" || return 0
    echo "   $1: the recording lost messages (loaded machine), attempt $attempt of 3"
  done
}
daemon_run() {  # name config trials
  local d=$OUT/daemon/$1 rc=0
  rm -rf "$d"
  mkdir -p "$d"
  "${CHRT[@]}" "$LOGGER" --lcm-url="$URL" -c 'PMILC_.*' -f "$d/run.lcmlog" > /dev/null 2>&1 &
  local lpid=$!
  sleep 0.5
  "$BIN/pmilcd" --config "$2" --trials "$3" --state-dir "$d/state" --lcm-url "$URL" --fresh > "$d/stdout.txt" 2> "$d/stderr.txt" || rc=$?
  sleep 0.5
  kill -INT "$lpid" 2> /dev/null || true
  wait "$lpid" 2> /dev/null || true
  echo "$rc" > "$d/rc"
  strip_table "$d/stdout.txt" > "$d/table.txt"
  "$PY" "$ROOT/scripts/dump-lcmlog.py" "$d/run.lcmlog" > "$d/log.txt"
  rc=0
  "$BIN/pmilc-replay" "$d/run.lcmlog" --verify --csv "$d/verify-csv" > "$d/verify.out" 2> "$d/verify.err" || rc=$?
  { echo "exit $rc"; sed -E 's/ in [0-9.]+ s.*//; s/[0-9.]+ ticks\/s//' "$d/verify.out"; } > "$d/verify.txt"
  mv "$d/verify-csv/replay-verify.csv" "$d/verify.csv" && rmdir "$d/verify-csv"
  # kept for a look, not compared (wall clock inside): the raw log, stdout/stderr, the state file
  mkdir -p "$d/raw" && mv "$d/run.lcmlog" "$d/stdout.txt" "$d/stderr.txt" "$d/verify.out" "$d/verify.err" "$d/state" "$d/raw/"
  echo "   $1: pmilcd exit $(cat "$d/rc"), $(grep -c . "$d/table.txt") table lines, $(wc -l < "$d/log.txt") messages, verify: $(sed -n 2p "$d/verify.txt" | cut -c1-80)"
}
echo "== pmilcd (sim backend) recorded, then pmilc-replay --verify"
daemon_case default "$OUT/scenarios/daemon-default.toml" 4        # plant-state estimator, rcilc
daemon_case replay-kalman "$OUT/scenarios/daemon-kalman.toml" 3   # Kalman estimator, pd-ilc
daemon_case dropout-fd "$OUT/scenarios/daemon-dropout.toml" 3     # finite difference across a 30 ms gap

echo "== pmilc-sim: ${#LAWS[@]} laws x every shipped config, $ITER trials (the 20 µs -qc configs last: slow)"
for cfg in $(ls "$ROOT"/configs/*.toml "$ROOT"/docs/results/configs/*.toml | grep -v -- '-qc\.toml$') "$DROP" \
           $([[ ${SKIP_QC:-0} == 1 ]] || ls "$ROOT"/configs/*-qc.toml "$ROOT"/docs/results/configs/*-qc.toml); do
  name=$(basename "$cfg" .toml)
  for law in "${LAWS[@]}"; do sim_case "$name" "$cfg" "$law"; done
  echo "   $name"
done

# Paths differ between checkouts and OUT dirs: name them ROOT and OUT in the compared files.
grep -rlI --exclude-dir=raw -e "$OUT" -e "$ROOT" "$OUT" | while read -r f; do sed -i "s#$OUT#OUT#g; s#$ROOT#ROOT#g" "$f"; done

[[ -n $BASE ]] || { echo "check-identical: outputs in $OUT"; exit 0; }
echo "== diff against $BASE"
# PARTIAL=1 (an OUT from a run cut short, e.g. SIM_ONLY_1KHZ): files missing from OUT are not differences.
diff -r -q -x raw -x scenarios "$BASE" "$OUT" > "$OUT.diff.txt" || true
[[ ${PARTIAL:-0} == 1 ]] && sed -i "\#^Only in $BASE#d" "$OUT.diff.txt"
if [[ ! -s $OUT.diff.txt ]]; then
  echo "check-identical: IDENTICAL to $BASE (every compared file)"
  exit 0
fi
sed 's/^/   /' "$OUT.diff.txt"
echo "check-identical: $(wc -l < "$OUT.diff.txt") files differ (list in $OUT.diff.txt)"
exit 1
