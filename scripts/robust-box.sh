#!/usr/bin/env bash
# Issue 14's robustness box, outside CI (docs/control.md, "Robustness box"): the full box on the three
# shipped loads × seeds 1–3 at 100 trials for the shipped law and for the gated option (side clamp, guard
# 20 ms before / 10 ms after the switches, the command held on the high side 30 ms after each entry), then the 500-trial no-drift check on the nominal plant and the
# corners of rig-realistic (both settings), then the table and the heat map (docs/results-robust.md,
# docs/results/robust/box-heatmap.png, python/pmilc_tools/box_heatmap.py).
#   scripts/robust-box.sh                 OPTION="--set KEY=VALUE ..." overrides the option's settings
# Output: $OUT (default build/robust-box/): box-<setting>.csv/json, drift-<setting>.csv/json.
# Cost: ≈ 0.07 s CPU per rig-realistic plant per 100 trials (10 kg: ×2); 2 × (558 + 33 × 5) plant-runs.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BUILD="${BUILD:-$ROOT/build}"
OUT="${OUT:-$BUILD/robust-box}"
PY="${PMILC_PYTHON:-$ROOT/.venv/bin/python}"
SWEEP="$BUILD/bin/pmilc-sweep"
OPTION="${OPTION:---set switch_side_margin_Pa=2000 --set switch_guard_s=0.02 --set switch_guard_after_s=0.01 --set switch_command_hold_s=0.03}"
[[ -x "$SWEEP" ]] || { echo "robust-box: $SWEEP missing (cmake --build $BUILD --target pmilc-sweep)" >&2; exit 2; }
mkdir -p "$OUT"
LOADS=(--config "$ROOT/configs/rig-realistic.toml" --config "$ROOT/configs/rig-realistic-10kg.toml"
       --config "$ROOT/configs/rig-realistic-noload.toml")
BOX=(--points nominal,edges,corners --random 20 --box-seed 7 --seeds 1,2,3 --trials 100)
for setting in shipped option; do
  # shellcheck disable=SC2206
  sets=(); [[ $setting == option ]] && sets=($OPTION)
  echo "== the box, $setting ${sets[*]}: 3 loads x (nominal, 9 edges, 32 corners, 20 random) x seeds 1-3, 100 trials"
  "$SWEEP" "${LOADS[@]}" "${BOX[@]}" --quiet --csv "$OUT/box-$setting.csv" --json "$OUT/box-$setting.json" "${sets[@]}"
  echo "== no slow drift, $setting: rig-realistic nominal + corners, 500 trials, seed 1"
  "$SWEEP" --config "$ROOT/configs/rig-realistic.toml" --points nominal,corners --trials 500 --seeds 1 \
    --quiet --csv "$OUT/drift-$setting.csv" --json "$OUT/drift-$setting.json" "${sets[@]}"
  python3 - "$OUT/drift-$setting.json" <<'PY'
import json, sys
for p in json.load(open(sys.argv[1]))["plants"]:
    z = p["max_abs_z1_m"]
    early, late = max(z[19:100]), max(z[399:500])
    print(f'{p["label"]:22s} worst t20-100 {early*1e3:.3f} mm  t400-500 {late*1e3:.3f} mm  '
          f'{"DRIFT" if late > early else "ok"}  breaches>=2 {p["breaches_from_2"]}')
PY
done
"$PY" -m pmilc_tools.box_heatmap --run "shipped=$OUT/box-shipped.csv" --run "option=$OUT/box-option.csv" \
  --figure "$ROOT/docs/results/robust/box-heatmap.png" --doc "$ROOT/docs/results-robust.md" \
  --command "scripts/robust-box.sh   # option: $OPTION; the box: ${BOX[*]}"
