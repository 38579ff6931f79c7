#!/usr/bin/env bash
# Issue 14: the baselines on the robustness box, outside CI. Every law of pmilc-sim (rcilc as shipped,
# rcilc with θ̂ ([controller.theta], the only law θ̂ adapts), rcilc-paper, pd-ilc, inverse-ilc, noilc) on
# rig-realistic's box: nominal, 9 edges, 32 corners, 20 random interior points (box seed 7, as
# scripts/robust-box.sh) × sensor-noise seeds 1-3 × 100 trials; then the table and the heat map as a
# section of docs/results-robust.md (python/pmilc_tools/box_heatmap.py --section: the rest of the page,
# scripts/robust-box.sh's, is kept) and docs/results/robust/baselines-heatmap.png.
#   scripts/baselines-box.sh             BUILD=dir OUT=dir TRIALS=n override the defaults
# Output: $OUT (default build/baselines-box/): <law>.csv/json.
# Cost (2 cores, measured 2026-12-18): ≈ 0.05-0.2 s CPU per plant per 100 trials; rcilc with θ̂ ≈ 13×.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BUILD="${BUILD:-$ROOT/build}"
OUT="${OUT:-$BUILD/baselines-box}"
TRIALS="${TRIALS:-100}"
PY="${PMILC_PYTHON:-$ROOT/.venv/bin/python}"
SWEEP="$BUILD/bin/pmilc-sweep"
[[ -x "$SWEEP" ]] || { echo "baselines-box: $SWEEP missing (cmake --build $BUILD --target pmilc-sweep)" >&2; exit 2; }
mkdir -p "$OUT"
BOX=(--config "$ROOT/configs/rig-realistic.toml" --points nominal,edges,corners --random 20 --box-seed 7
     --seeds 1,2,3 --trials "$TRIALS")
# name = pmilc-sweep arguments
RUNS=("rcilc=--controller rcilc"
      "rcilc+theta=--controller rcilc --set theta.enabled=1"
      "rcilc-paper=--controller rcilc-paper"
      "pd-ilc=--controller pd-ilc"
      "inverse-ilc=--controller inverse-ilc"
      "noilc=--controller noilc")
INTRO="rig-realistic only, every law with its shipped settings, the controller's model the configured one
(rcilc+theta: [controller.theta] on, the only law θ̂ adapts; rcilc-paper carries its own per-tick θ̂ of (16c)).
Each cell: plants with constraint violations / with true-state barrier breaches from trial 2 / worst max|z1|
at trial 10 / worst max|z1| over trials 20–100 / plants missing one of issue 14's goals. Only rcilc starts from
the model's exact inverse (warm start); pd-ilc, inverse-ilc and noilc start from u = 0 (trial 1 at the 30 mm
amplitude). Heat map: worst max|z1| trials 20–100 per plant, the colour scale ends at 5 mm."
heat=()
for run in "${RUNS[@]}"; do
  name=${run%%=*}
  # shellcheck disable=SC2206
  args=(${run#*=})
  echo "== $name: ${args[*]}"
  t0=$SECONDS
  "$SWEEP" "${BOX[@]}" "${args[@]}" --quiet --csv "$OUT/$name.csv" --json "$OUT/$name.json"
  echo "   $((SECONDS - t0)) s"
  heat+=(--run "$name=$OUT/$name.csv")
done
"$PY" -m pmilc_tools.box_heatmap "${heat[@]}" --figure "$ROOT/docs/results/robust/baselines-heatmap.png" \
  --doc "$ROOT/docs/results-robust.md" --section "Every law on the box" --intro "$INTRO" \
  --command "scripts/baselines-box.sh   # rig-realistic, ${BOX[*]:2}; per law: ${RUNS[*]}"
