#!/usr/bin/env bash
# Issue 9: every law (rcilc, rcilc-paper, pd-ilc, inverse-ilc, noilc) on the four rig scenarios
# (configs/rig-realistic{,-10kg,-noload,-model-error}.toml) × sensor-noise seeds 1, 2, 3, then the
# side-by-side tables and figures (pmilc_tools.compare_laws) into docs/results/rig/ and docs/results-rig.md.
#   scripts/compare-rig.sh [BUILD_DIR] [ITERATIONS]     defaults: build, 100 (needs BUILD_DIR/bin/pmilc-sim)
#   scripts/compare-rig.sh --skip-noilc build-x 100     NOILC's rows left out (it is most of the run time:
#                                                       ≈ 50 s per 100-trial run at N = 4000 on the 10 kg case)
#   SEEDS="1 2" PMILC_SIM=/path/pmilc-sim PMILC_PYTHON=/path/python COMPARE_OUT=dir COMPARE_DOC=file.md ...
# The seeds are set in temporary copies of the configs ([sensor] seed); the configs are not edited.
# Seed 1 also writes the CSV of trials 1, 5, 20, 100 (kept only for the plotted laws, see compare_laws).
# A run pmilc-sim refuses is logged as SKIPPED with its reason; all four scenarios are feasible, so
# --allow-infeasible is not used.
set -euo pipefail
trap 'echo "compare-rig: failed (exit $?) at line $LINENO" >&2' ERR

LAWS=(rcilc rcilc-paper pd-ilc inverse-ilc noilc)
if [[ ${1:-} == --skip-noilc ]]; then LAWS=(rcilc rcilc-paper pd-ilc inverse-ilc); shift; fi
ROOT=$(cd "$(dirname "$0")/.." && pwd)
SIM=${PMILC_SIM:-$ROOT/${1:-build}/bin/pmilc-sim}
ITER=${2:-100}
PY=${PMILC_PYTHON:-$ROOT/.venv/bin/python}
SEEDS=(${SEEDS:-1 2 3})
SCENARIOS=(rig-realistic rig-realistic-10kg rig-realistic-noload rig-realistic-model-error)
OUT=${COMPARE_OUT:-$ROOT/docs/results/rig}    # overridable for tests
DOC=${COMPARE_DOC:-$ROOT/docs/results-rig.md}

[[ -x $SIM ]] || { echo "compare-rig: $SIM not found; build it: ninja -C ${1:-build} pmilc-sim" >&2; exit 2; }
[[ $ITER =~ ^[0-9]+$ && $ITER -ge 1 ]] || { echo "compare-rig: ITERATIONS must be a positive integer, got '$ITER'" >&2; exit 2; }
"$PY" -c 'import pmilc_tools.compare_laws' 2>/dev/null || { echo "compare-rig: $PY cannot import pmilc_tools.compare_laws" >&2; exit 2; }

SCRATCH=$(mktemp -d "${TMPDIR:-/tmp}/pmilc-compare.XXXXXX")   # seed copies, JSON, full CSVs: not kept
trap 'rm -rf "$SCRATCH"' EXIT
mkdir -p "$SCRATCH/csv"
{
  echo "generated $(date -u +%Y-%m-%dT%H:%M:%SZ) by scripts/compare-rig.sh, $ITER trials, seeds ${SEEDS[*]}"
  echo "git $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)$(git -C "$ROOT" diff --quiet HEAD -- src include sim apps configs 2>/dev/null || echo ' (+ uncommitted changes in src/include/sim/apps/configs)')"
  echo "pmilc-sim ${SIM#$ROOT/}, built $(date -u -r "$SIM" +%Y-%m-%dT%H:%M:%SZ) (the tree at that time)"
} > "$SCRATCH/manifest.txt"

total=$(( ${#SCENARIOS[@]} * ${#SEEDS[@]} * ${#LAWS[@]} ))
n=0
t_start=$SECONDS
for sc in "${SCENARIOS[@]}"; do
  for seed in "${SEEDS[@]}"; do
    cfg=$SCRATCH/$sc-seed$seed.toml
    # Only the [sensor] table's seed key changes; the copy is checked before use.
    awk -v s="$seed" '/^\[/ {sec = $1} sec == "[sensor]" && /^seed *=/ {sub(/^seed *= *[0-9]+/, "seed = " s)} {print}' \
      "$ROOT/configs/$sc.toml" > "$cfg"
    grep -q "^seed = $seed\b" "$cfg" || { echo "compare-rig: could not set [sensor] seed in a copy of configs/$sc.toml" >&2; exit 2; }
    d=$SCRATCH/json/$sc/seed$seed
    mkdir -p "$d"
    for law in "${LAWS[@]}"; do
      n=$((n + 1))
      t0=$SECONDS
      csv_args=()
      [[ $seed == "${SEEDS[0]}" ]] && csv_args=(--csv "$SCRATCH/csv" --csv-trials "1,5,20,$ITER")
      set +e
      "$SIM" --config "$cfg" --controller "$law" --iterations "$ITER" --json "$d/$law.json" --quiet \
        "${csv_args[@]}" > "$d/$law.txt" 2>&1
      rc=$?
      set -e
      if [[ $rc -eq 0 ]]; then
        last=$("$PY" -c 'import json,sys; print("%.3g" % (json.load(open(sys.argv[1]))["iterations"][-1]["max_abs_z1"] or float("nan")))' "$d/$law.json")
        printf '[%2d/%d] %-26s seed %s %-12s %4d s  trial %s max|z1| = %s m\n' "$n" "$total" "$sc" "$seed" "$law" \
          $((SECONDS - t0)) "$ITER" "$last"
      else
        rm -f "$d/$law.json"
        printf '[%2d/%d] %-26s seed %s %-12s SKIPPED (exit %d): %s\n' "$n" "$total" "$sc" "$seed" "$law" "$rc" \
          "$(grep -v '^\s*$' "$d/$law.txt" | tail -1)"
      fi
    done
  done
done
echo "compare-rig: simulations done in $((SECONDS - t_start)) s"

rm -rf "$OUT/figures" "$OUT/data"   # only what this script writes
mkdir -p "$OUT"
configs=()
for sc in "${SCENARIOS[@]}"; do configs+=("$ROOT/configs/$sc.toml"); done
cmd="scripts/compare-rig.sh ${1:-build} $ITER"
if [[ ${#LAWS[@]} -lt 5 ]]; then cmd="scripts/compare-rig.sh --skip-noilc ${1:-build} $ITER"; fi
if [[ ${SEEDS[*]} != "1 2 3" ]]; then cmd="SEEDS=\"${SEEDS[*]}\" $cmd"; fi
(cd "$ROOT" && "$PY" -m pmilc_tools.compare_laws --json "$SCRATCH"/json/*/*/*.json --csv-dir "$SCRATCH/csv" \
  --csv-seed "${SEEDS[0]}" --config "${configs[@]#$ROOT/}" --out "$OUT" --doc "$DOC" \
  --command "$cmd" --manifest "$SCRATCH/manifest.txt") | sed 's/^/   wrote /'
cp "$SCRATCH/manifest.txt" "$OUT/data/manifest.txt"
echo "compare-rig: done in $((SECONDS - t_start)) s; ${DOC#$ROOT/}, figures in ${OUT#$ROOT/}/figures ($(du -sh "$OUT/figures" | cut -f1))"
