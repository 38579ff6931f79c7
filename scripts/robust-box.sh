#!/usr/bin/env bash
# Issue 14's robustness box, outside CI (docs/control.md, "Robustness box"): the full box on the three
# shipped loads × seeds 1–3 at 100 trials, then the 500-trial no-drift check on the nominal plant and
# the corners of rig-realistic. Extra arguments go to every pmilc-sweep call (e.g. the gated option:
#   scripts/robust-box.sh --set switch_guard_s=0.02 --set switch_side_margin_Pa=2000).
# Output: $OUT (default build/robust-box/): box.csv/json, drift.csv/json; the worst case on stdout.
# Cost: ≈ 0.07 s CPU per rig-realistic plant per 100 trials (10 kg: ×2); 558 + 66 plants here.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BUILD="${BUILD:-$ROOT/build}"
OUT="${OUT:-$BUILD/robust-box}"
SWEEP="$BUILD/bin/pmilc-sweep"
[[ -x "$SWEEP" ]] || { echo "robust-box: $SWEEP missing (cmake --build $BUILD --target pmilc-sweep)" >&2; exit 2; }
mkdir -p "$OUT"
LOADS=(--config "$ROOT/configs/rig-realistic.toml" --config "$ROOT/configs/rig-realistic-10kg.toml"
       --config "$ROOT/configs/rig-realistic-noload.toml")
echo "== the box: 3 loads x (nominal, 9 edges, 32 corners, 20 random) x seeds 1-3, 100 trials"
"$SWEEP" "${LOADS[@]}" --points nominal,edges,corners --random 20 --box-seed 7 --seeds 1,2,3 --trials 100 \
  --quiet --csv "$OUT/box.csv" --json "$OUT/box.json" "$@"
echo "== no slow drift: rig-realistic nominal + corners, 500 trials, seed 1"
"$SWEEP" --config "$ROOT/configs/rig-realistic.toml" --points nominal,corners --trials 500 --seeds 1 \
  --quiet --csv "$OUT/drift.csv" --json "$OUT/drift.json" "$@"
python3 - "$OUT/drift.json" <<'PY'
import json, sys
for p in json.load(open(sys.argv[1]))["plants"]:
    z = p["max_abs_z1_m"]
    early, late = max(z[19:100]), max(z[399:500])
    print(f'{p["label"]:22s} worst t20-100 {early*1e3:.3f} mm  t400-500 {late*1e3:.3f} mm  '
          f'{"DRIFT" if late > early else "ok"}  breaches>=2 {p["breaches_from_2"]}')
PY
