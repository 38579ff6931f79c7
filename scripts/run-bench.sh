#!/bin/sh
# make bench: builds nothing itself (make bench builds first); runs every benchmark once
# properly and writes BUILD/bench/*.json, then prints the figures against the issue-8 targets.
# usage: scripts/run-bench.sh [BUILD]   (default build)
set -eu
BUILD=${1:-build}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=$BUILD/bin
OUT=$BUILD/bench
PY=${PMILC_PYTHON:-$ROOT/.venv/bin/python}
mkdir -p "$OUT"
for b in pmilc_bench_laws pmilc_bench_sim pmilc_bench_study pmilc_bench_ticks pmilc-sim pmilc-latency; do
  [ -x "$BIN/$b" ] || { echo "run-bench: $BIN/$b missing (build it: cmake --build $BUILD)"; exit 1; }
done
echo "== machine: $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), kernel $(uname -r)"
echo "== load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
# Repetitions give a median per benchmark (the RCILC-step target is a median).
GB="--benchmark_repetitions=5 --benchmark_report_aggregates_only=true --benchmark_out_format=json"
echo "== control laws (N = 2000), estimators, supervisor"
"$BIN/pmilc_bench_laws" $GB --benchmark_out="$OUT/laws.json"
echo "== plant step, sim backend, whole tick per law"
"$BIN/pmilc_bench_sim" $GB --benchmark_out="$OUT/sim.json"
echo "== 20-trial study per law"
"$BIN/pmilc_bench_study" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_out_format=json --benchmark_out="$OUT/study.json"
echo "== per-tick compute distribution (whole tick on the sim, trial boundary included)"
# SCHED_FIFO (as root) so colleagues' processes cannot preempt the timed ticks.
PRIO=0
[ "$(id -u)" = 0 ] && PRIO=80
"$BIN/pmilc_bench_ticks" --trials 50 --ticks 2000 --priority "$PRIO" --json "$OUT/ticks.json"
echo "== study runner vs numpy baseline, same trials, same run"
# The baseline integrates with the plant's own substep count (counter of BM_PlantStep).
S=$("$PY" -c "import json,sys; print(int(next(b['substeps'] for b in json.load(open(sys.argv[1]))['benchmarks'] if b['name'].startswith('BM_PlantStep'))))" "$OUT/sim.json")
"$PY" "$ROOT/test/bench/numpy_baseline.py" "$BIN/pmilc-sim" "$ROOT/configs/default.toml" --substeps "$S" \
  --json "$OUT/study_vs_numpy.json"
echo "== real loop (pmilc-latency, 20 s, telemetry on memq://, no RT priority)"
"$BIN/pmilc-latency" --config "$ROOT/configs/default.toml" --duration 20 --lcm-url memq:// --no-histogram \
  --json "$OUT/latency.json"
echo "== load average at end: $(cut -d' ' -f1-3 /proc/loadavg)"
"$PY" - "$OUT" <<'PYEOF'
import json, sys, pathlib
out = pathlib.Path(sys.argv[1])
def med(f, name):
    for b in json.loads((out / f).read_text())["benchmarks"]:
        if b["name"] == name + "_median":
            return b
    return None
r = med("laws.json", "law_step/rcilc-paper"); s = med("laws.json", "law_step/rcilc")
print(f"target RCILC step <= 100 ns median: rcilc-paper {r['real_time']:.1f} ns, rcilc (product) {s['real_time']:.1f} ns ->",
      "HOLDS" if max(r['real_time'], s['real_time']) <= 100 else "MISSED")
t = json.loads((out / "ticks.json").read_text())
worst = max(l["tick"]["p999_ns"] for l in t["laws"])
print(f"target tick p99.9 <= 5 us (sim, boundary incl.): worst law {worst/1000:.2f} us ->", "HOLDS" if worst <= 5000 else "MISSED")
for l in t["laws"]:
    print(f"   {l['law']:12s} p50 {l['tick']['p50_ns']:6d} p99 {l['tick']['p99_ns']:6d} p99.9 {l['tick']['p999_ns']:6d} max {l['tick']['max_ns']:7d} ns")
for b in json.loads((out / "study.json").read_text())["benchmarks"]:
    if b["name"].endswith("_median"):
        print(f"   {b['name']:28s} {b['real_time']:8.1f} ms  {b['realtime_x']:8.0f}x real time")
slow = [b["name"].split("/")[1] for b in json.loads((out / "study.json").read_text())["benchmarks"]
        if b["name"].endswith("_median") and b["realtime_x"] < 5000]
print("target 20-trial study >= 5000x real time (every law):", "HOLDS" if not slow else "MISSED by " + ", ".join(slow))
PYEOF
