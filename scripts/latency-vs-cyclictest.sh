#!/bin/sh
# pmilc-latency (the daemon's RT loop on the sim, telemetry publishing over LCM udpm with a
# subscriber attached) and cyclictest (rt-tests: the kernel's wake-up floor on this machine)
# at the same period, priority and duration, in the same session (one after the other, or at
# once: MODE below), inside a private network namespace (no packet leaves it). Prints both
# lateness distributions and their ratios at p50 / p99 / p99.9. Target (issue 8): pmilc p99
# ≤ 1.2 × cyclictest p99.
#
# usage: scripts/latency-vs-cyclictest.sh [BUILD] [DURATION_S] [PRIORITY] [CONTROLLER] [DMA] [TAG] [MODE]
#        defaults: build 30 80 rcilc on "" seq   (PRIORITY 0 = normal scheduling for both; SCHED_FIFO needs root)
# MODE seq: one after the other (neither disturbs the other; but on a shared machine the load
# changes between the two halves). MODE par: both at once, so both see the same load; the two
# RT threads may then delay each other by one tick's work (a few us) when they share a CPU.
# MODE alt: one after the other in ALT_ROUNDS (default 6) rounds of DURATION_S/ALT_ROUNDS s each,
# in the order AB BA AB …, and the rounds pooled: neither disturbs the other, and a load drift over
# the run falls on both alike (the sequential comparison without the halves' load difference).
# Output in BUILD/bench, named by DMA, TAG and MODE (on/off runs and repeats keep their own files):
# cyclictest_comparison_dma_<DMA><TAG>[_par].json (both distributions, ratios, pmilc compute/overruns/
# trips/telemetry, load averages), latency_vs_cyclictest_dma_<DMA><TAG>[_par].json (pmilc-latency's own).
# DMA: cyclictest holds /dev/cpu_dma_latency at 0 by default (no deep C-states), which alone
# halves its median wake-up latency here. "on": both hold it (pmilc-latency
# --cpu-dma-latency-zero); "off": neither (cyclictest --laptop). Same conditions either way.
# Stress mode (issue 17): STRESS="--cpu 2 --io 1" (stress-ng arguments) keeps that load running, bounded by
# --timeout, for the whole comparison (both tools see it; MODE alt spreads any drift over both); the
# output files get "_stress" in their names and the JSON records the arguments.
set -eu
BUILD=${1:-build}
DUR=${2:-30}
PRIO=${3:-80}
LAW=${4:-rcilc}
DMA=${5:-on}
TAG=${6:-}
MODE=${7:-seq}
case $MODE in seq|par|alt) ;; *) echo "latency-vs-cyclictest: MODE must be seq, par or alt, got '$MODE'"; exit 2;; esac
case $DUR in ''|*[!0-9]*) echo "latency-vs-cyclictest: DURATION_S must be a whole number of seconds, got '$DUR'"; exit 2;; esac
ROUNDS=0
if [ "$MODE" = alt ]; then
  ROUNDS=${ALT_ROUNDS:-6}
  case $ROUNDS in ''|*[!0-9]*|0) echo "latency-vs-cyclictest: ALT_ROUNDS must be a whole number >= 1, got '$ROUNDS'"; exit 2;; esac
  [ $((DUR / ROUNDS)) -ge 2 ] || { echo "latency-vs-cyclictest: MODE alt needs DURATION_S >= 2 s per round ($DUR s / $ROUNDS rounds)"; exit 2; }
fi
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=${PMILC_PYTHON:-$ROOT/.venv/bin/python}
URL='udpm://239.255.76.67:7667?ttl=0'
CONFIG=$ROOT/configs/default.toml
PERIOD_US=1000   # configs/default.toml: controller.dt_s = 0.001
OUT=$BUILD/bench
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
LAT=$(cd "$BUILD/bin" && pwd)/pmilc-latency
[ -x "$LAT" ] || { echo "latency-vs-cyclictest: $LAT missing (cmake --build $BUILD --target pmilc-latency)"; exit 1; }
if ! command -v cyclictest >/dev/null 2>&1; then
  echo "latency-vs-cyclictest: cyclictest not found; installing Debian package rt-tests (apt-get install -y rt-tests)"
  apt-get install -y rt-tests >/dev/null || { echo "latency-vs-cyclictest: could not install rt-tests; install it and rerun"; exit 1; }
fi
if [ "${PMILC_IN_NETNS:-}" != 1 ]; then
  unshare -n true 2>/dev/null || { echo "latency-vs-cyclictest: cannot create a network namespace (unshare -n needs CAP_SYS_ADMIN)"; exit 1; }
  PMILC_IN_NETNS=1 exec unshare -n "$0" "$BUILD" "$DUR" "$PRIO" "$LAW" "$DMA" "$TAG" "$MODE"
fi
ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo || { echo "netns setup failed"; exit 1; }
STRESS=${STRESS:-}
if [ -n "$STRESS" ]; then
  command -v stress-ng >/dev/null 2>&1 || { echo "latency-vs-cyclictest: STRESS needs stress-ng (scripts/setup.sh installs it)"; exit 1; }
  # shellcheck disable=SC2086
  stress-ng $STRESS --timeout "$((DUR * 3 + 60))s" --quiet &
  SPID=$!
  trap 'kill $SPID 2>/dev/null; wait $SPID 2>/dev/null || true' EXIT INT TERM
  TAG="${TAG}_stress"
  sleep 2
  echo "== stress-ng $STRESS running (pid $SPID) for the whole comparison"
fi

echo "== $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), kernel $(uname -r)"
SUF="_dma_$DMA$TAG"
[ "$MODE" = par ] && SUF="${SUF}_par"
[ "$MODE" = alt ] && SUF="${SUF}_alt"
LOAD0=$(cut -d' ' -f1-3 /proc/loadavg)
echo "== $(date -u +%FT%TZ) period $PERIOD_US us, priority $PRIO, $DUR s each, law $LAW; load average before: $LOAD0"
MLOCK=""
[ "$PRIO" -gt 0 ] && MLOCK="-m"
CDMA="" LDMA="--cpu-dma-latency-zero"
[ "$DMA" = off ] && CDMA="--laptop" LDMA=""
echo "== cyclictest -q $MLOCK $CDMA -p $PRIO -i $PERIOD_US -D $DUR -h 20000   (cpu_dma_latency 0: $DMA; $MODE)"
cyclic() {  # $1 duration [s], $2 file suffix
  cyclictest -q $MLOCK $CDMA -p "$PRIO" -i "$PERIOD_US" -D "$1" -h 20000 --histfile="$OUT/cyclictest$2.hist" \
    >/dev/null 2>"$OUT/cyclictest$2.err" || { echo "latency-vs-cyclictest: cyclictest failed:"; cat "$OUT/cyclictest$2.err"; return 1; }
}
LMLOCK=""
[ "$PRIO" -gt 0 ] && LMLOCK="--mlock"
pmilc() {  # $1 duration [s], $2 file suffix
  "$LAT" --config "$CONFIG" --controller "$LAW" --duration "$1" --priority "$PRIO" $LMLOCK $LDMA --lcm-url "$URL" \
    --subscriber --no-histogram --json "$OUT/latency_vs_cyclictest$2.json" --dump "$OUT/latency_ticks$2.csv"
}
if [ "$MODE" = alt ]; then
  RDUR=$((DUR / ROUNDS))
  LOAD1=$LOAD0
  i=1
  while [ "$i" -le "$ROUNDS" ]; do
    if [ $((i % 2)) = 1 ]; then cyclic "$RDUR" "$SUF.r$i"; pmilc "$RDUR" "$SUF.r$i" >/dev/null
    else pmilc "$RDUR" "$SUF.r$i" >/dev/null; cyclic "$RDUR" "$SUF.r$i"; fi
    echo "== round $i/$ROUNDS done ($RDUR s each; load $(cut -d' ' -f1 /proc/loadavg))"
    i=$((i + 1))
  done
else
  if [ "$MODE" = par ]; then
    cyclic "$DUR" "$SUF" &
    CPID=$!
  else
    cyclic "$DUR" "$SUF"
  fi
  LOAD1=$(cut -d' ' -f1-3 /proc/loadavg)
  echo "== pmilc-latency (telemetry $URL + subscriber); load average: $LOAD1"
  pmilc "$DUR" "$SUF"
  [ "$MODE" = par ] && { wait "$CPID" || exit 1; }
fi
LOAD2=$(cut -d' ' -f1-3 /proc/loadavg)
echo "== load average after: $LOAD2"
"$PY" - "$OUT" "$SUF" "$LOAD0" "$LOAD1" "$LOAD2" "$ROUNDS" "$STRESS" <<'PYEOF'
import json, sys, pathlib
out, suf, rounds, stress = pathlib.Path(sys.argv[1]), sys.argv[2], int(sys.argv[6]), sys.argv[7]
loads = {k: [float(x) for x in v.split()] for k, v in zip(("before", "between", "after"), sys.argv[3:6])}
# One file set per round (MODE alt: suffix .r1 … .rR, pooled), else one.
sufs = [f"{suf}.r{i}" for i in range(1, rounds + 1)] if rounds else [suf]
# cyclictest histogram: "bin_us count" lines (1 us bins) and "# Histogram Overflows: n" (≥ 20 ms).
hist, over, cmax = {}, 0, None
for sf in sufs:
    for line in (out / f"cyclictest{sf}.hist").read_text().splitlines():
        if line.startswith("# Histogram Overflows"):
            over += int(line.split(":")[1].split()[0])
        elif line.startswith("# Max Latencies"):
            m = int(line.split(":")[1].split()[0])
            cmax = m if cmax is None else max(cmax, m)
        elif line and not line.startswith("#"):
            b, c = line.split()[:2]
            hist[int(b)] = hist.get(int(b), 0) + int(c)
bins = sorted(hist.items())
total = sum(c for _, c in bins) + over
def cq(q):  # smallest bin b with ≥ ceil(q·n) samples ≤ b (1 us resolution, as cyclictest reports)
    need, acc = -(-int(q * total * 1000) // 1000), 0
    for b, c in bins:
        acc += c
        if acc >= need:
            return float(b)
    return float(cmax if cmax is not None else 20000)
cmin = next((float(b) for b, c in bins if c), 0.0)
cyc = {"min": cmin, "p50": cq(0.5), "p99": cq(0.99), "p999": cq(0.999), "max": float(cmax or 0)}
js = [json.loads((out / f"latency_vs_cyclictest{sf}.json").read_text()) for sf in sufs]
j = js[0]
if rounds:  # pooled: counts summed, CPU averaged, compute quantiles the worst round's (the JSONs hold no ticks)
    j = dict(j)
    for k in ("overruns", "trips", "published", "dropped", "received"):
        j[k] = sum(x[k] for x in js)
    j["cpu_per_s"] = sum(x["cpu_per_s"] for x in js) / len(js)
    j["compute"] = {k: max(x["compute"][k] for x in js) for k in ("p50_ns", "p99_ns", "p999_ns", "max_ns")}
# pmilc lateness in the same 1 us resolution (floor to whole microseconds, like cyclictest).
import math
lat = [int(l.split(",")[0]) for sf in sufs for l in (out / f"latency_ticks{sf}.csv").read_text().splitlines()[1:]]
lat.sort()
def pq(q):
    i = max(0, math.ceil(q * len(lat)) - 1)
    return float(lat[i] // 1000)
pm = {"min": float(lat[0] // 1000), "p50": pq(0.5), "p99": pq(0.99), "p999": pq(0.999), "max": float(lat[-1] // 1000)}
print(f"samples: cyclictest {total}, pmilc {len(lat)} (pmilc overruns {j['overruns']}, trips {j['trips']}; telemetry "
      f"{j['published']} published, {j['dropped']} dropped, {j['received']} received by the subscriber)")
print(f"{'wake-up lateness [us]':24s} {'min':>7s} {'p50':>7s} {'p99':>7s} {'p99.9':>7s} {'max':>7s}")
for name, d in (("cyclictest", cyc), ("pmilc-latency", pm)):
    print(f"{name:24s} {d['min']:7.0f} {d['p50']:7.0f} {d['p99']:7.0f} {d['p999']:7.0f} {d['max']:7.0f}")
ratio = {k: (pm[k] / cyc[k] if cyc[k] > 0 else float('inf')) for k in ("p50", "p99", "p999")}
print(f"{'ratio pmilc/cyclictest':24s} {'':7s} {ratio['p50']:7.2f} {ratio['p99']:7.2f} {ratio['p999']:7.2f}")
print(f"compute (pmilc): p50 {j['compute']['p50_ns']/1000:.2f} us, p99 {j['compute']['p99_ns']/1000:.2f} us, "
      f"p99.9 {j['compute']['p999_ns']/1000:.2f} us, max {j['compute']['max_ns']/1000:.2f} us; CPU {j['cpu_per_s']:.4f} s/s")
ok = pm["p99"] <= 1.2 * cyc["p99"]
print("target pmilc p99 <= 1.2 x cyclictest p99:", "HOLDS" if ok else "MISSED")
pmilc = {k: j[k] for k in ("overruns", "trips", "published", "dropped", "received", "cpu_per_s", "compute")}
(out / f"cyclictest_comparison{suf}.json").write_text(json.dumps({"cyclictest_us": cyc, "pmilc_us": pm, "ratio": ratio,
    "target_holds": ok, "pmilc": pmilc, "loadavg": loads, "rounds": rounds, "stress_ng": stress}, indent=1) + "\n")
PYEOF
