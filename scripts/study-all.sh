#!/usr/bin/env bash
# Regenerate docs/results/: every shipped scenario x every controller, 20 trials each, with
# pmilc-sim (JSON per run, CSV of trials 1 and 20 for the 1 kHz runs), the figures
# (pmilc_tools.plot_study) and the tick-period sweep of fact 2 (docs/results.md).
#   scripts/study-all.sh [BUILD_DIR]      default BUILD_DIR = build (needs BUILD_DIR/bin/pmilc-sim)
#   PMILC_SIM=/path/pmilc-sim PMILC_PYTHON=/path/python scripts/study-all.sh
# Infeasible scenarios are run with --allow-infeasible (the report says so in each log);
# a run pmilc-sim refuses (e.g. inverse-ilc N > 20000, noilc N > 4000) is logged as SKIPPED
# with its one-line reason in data/<scenario>/<controller>.txt.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
SIM=${PMILC_SIM:-$ROOT/${1:-build}/bin/pmilc-sim}
PY=${PMILC_PYTHON:-$ROOT/.venv/bin/python}
OUT=$ROOT/docs/results
DATA=$OUT/data
FIG=$OUT/figures
ITER=20
CONTROLLERS=(rcilc rcilc-paper pd-ilc inverse-ilc noilc)
MAX_CSV_BYTES=250000    # committed CSVs stay below 250 kB (decimated if needed, see thin_csv)

[[ -x $SIM ]] || { echo "study-all: $SIM not found; build it: cmake --build ${1:-build} --target pmilc-sim" >&2; exit 2; }
"$PY" -c 'import pmilc_tools.plot_study' 2>/dev/null || { echo "study-all: $PY cannot import pmilc_tools.plot_study" >&2; exit 2; }

SCENARIOS=()
for s in paper-sim paper-exp fig9-10kg fig9-noload; do
  SCENARIOS+=("$ROOT/configs/$s.toml" "$ROOT/configs/$s-qc.toml")
done
SCENARIOS+=("$OUT/configs/paper-sim-reduced.toml" "$OUT/configs/paper-sim-reduced-qc.toml")
[[ -f $ROOT/configs/rig-realistic.toml ]] && SCENARIOS+=("$ROOT/configs/rig-realistic.toml")

SCRATCH=$(mktemp -d "${TMPDIR:-/tmp}/pmilc-study.XXXXXX")   # full-size CSVs of the 20 µs runs, not kept
trap 'rm -rf "$SCRATCH"' EXIT

# Round CSV values to 7 significant digits and keep every k-th row (plus the last) so the
# file stays below MAX_CSV_BYTES; prints what it did.
thin_csv() {
  "$PY" - "$MAX_CSV_BYTES" "$@" <<'PYEOF'
import math, os, sys
limit = int(sys.argv[1])
for path in sys.argv[2:]:
    with open(path) as f:
        header, *rows = f.read().splitlines()
    rows = [",".join(f"{float(v):.7g}" for v in r.split(",")) for r in rows]
    size = sum(len(r) + 1 for r in rows)
    k = max(1, math.ceil(size / (0.95 * limit)))
    kept = rows[::k] + ([rows[-1]] if (len(rows) - 1) % k else [])
    with open(path, "w") as f:
        f.write("\n".join([header] + kept) + "\n")
    note = f", every {k}th row" if k > 1 else ""
    print(f"    {os.path.basename(path)}: {len(kept)} rows (7 significant digits{note}), {os.path.getsize(path)} bytes")
PYEOF
}

rm -rf "$DATA" "$FIG"
mkdir -p "$DATA" "$FIG"
{
  echo "generated $(date -u +%Y-%m-%dT%H:%M:%SZ) by scripts/study-all.sh"
  echo "git $(git -C "$ROOT" rev-parse HEAD 2>/dev/null || echo unknown)$(git -C "$ROOT" diff --quiet HEAD -- src include sim apps 2>/dev/null || echo ' (+ uncommitted changes in src/include/sim/apps)')"
  echo "pmilc-sim $SIM"
} > "$DATA/manifest.txt"

t_start=$SECONDS
for cfg in "${SCENARIOS[@]}"; do
  name=$(basename "$cfg" .toml)
  dt=$(sed -n 's/^dt_s *= *\([0-9.eE+-]*\).*/\1/p' "$cfg" | head -1)
  d=$DATA/$name
  mkdir -p "$d"
  if [[ $dt == 0.001 || $dt == 1e-3 ]]; then csv=$d/csv; else csv=$SCRATCH/$name; fi
  echo "== $name (dt = $dt s)"
  jsons=()
  for c in "${CONTROLLERS[@]}"; do
    t0=$SECONDS
    set +e
    "$SIM" --config "$cfg" --controller "$c" --iterations "$ITER" --allow-infeasible --json "$d/$c.json" \
      --csv "$csv" --csv-trials 1,"$ITER" > "$d/$c.txt" 2> "$d/$c.err"
    rc=$?
    set -e
    if [[ $rc -eq 0 ]]; then
      jsons+=("$d/$c.json")
      last=$(grep -E "^ +$ITER " "$d/$c.txt" | awk '{print $2}')
      echo "   $c: ok in $((SECONDS - t0)) s, trial $ITER max|z1| = $last m"
      rm -f "$d/$c.err"
    else
      reason=$(grep -v '^\s*$' "$d/$c.err" | tail -1)
      echo "SKIPPED (pmilc-sim exit $rc): $reason" >> "$d/$c.txt"
      rm -f "$d/$c.json" "$d/$c.err"
      echo "   $c: SKIPPED (exit $rc): $reason"
    fi
  done
  # The feasibility report is the same for every controller of a scenario: keep one copy.
  first=$(ls "$d"/*.txt | head -1)
  sed -n '/^feasibility of/,/verdict:/p' "$first" > "$d/feasibility.txt"
  if [[ -d $d/csv ]]; then thin_csv "$d"/csv/*.csv; fi
  if [[ ${#jsons[@]} -gt 0 ]]; then
    plot_args=(--json "${jsons[@]}" --out "$FIG/$name" --error-scale log --u-scale symlog --show-applied --title "$name")
    ls "$csv"/*.csv > /dev/null 2>&1 && plot_args+=(--csv-dir "$csv")
    "$PY" -m pmilc_tools.plot_study "${plot_args[@]}" | sed 's/^/   figure /'
  fi
done

# Fact 2: the printed law (rcilc-paper) on the reduced model without the valve ceiling, as a
# function of the controller tick. JSON only; summarised in data/sweep/summary.txt.
echo "== tick sweep (fact 2): rcilc-paper on paper-sim-reduced"
mkdir -p "$DATA/sweep"
printf "%-8s %8s %12s %12s %12s %12s\n" "dt[s]" "N" "breach_t1" "max|z2|_t1" "max|z1|_t1" "max|z1|_t20" > "$DATA/sweep/summary.txt"
for dt in 1e-3 5e-4 2e-4 1e-4 5e-5 4e-5 2.5e-5 2e-5 1e-5; do   # each divides T = 1 s
  j=$DATA/sweep/rcilc-paper-dt$dt.json
  "$SIM" --config "$OUT/configs/paper-sim-reduced.toml" --controller rcilc-paper --dt "$dt" --iterations "$ITER" \
    --quiet --json "$j" > /dev/null
  "$PY" - "$j" "$dt" >> "$DATA/sweep/summary.txt" <<'PYEOF'
import json, sys
d = json.load(open(sys.argv[1])); it = d["iterations"]
f = lambda v: "nan" if v is None else f"{v:.4g}"
print(f"{sys.argv[2]:<8} {d['scenario']['ticks_per_trial']:>8} {it[0]['barrier_breaches']:>12} {f(it[0]['max_abs_z2']):>12} "
      f"{f(it[0]['max_abs_z1']):>12} {f(it[-1]['max_abs_z1']):>12}")
PYEOF
  echo "   dt = $dt s done"
done
cat "$DATA/sweep/summary.txt"
"$PY" "$OUT/make_tables.py"
echo "study-all: done in $((SECONDS - t_start)) s; data in ${DATA#$ROOT/}, figures in ${FIG#$ROOT/}"
