#!/usr/bin/env bash
# Before/after evaluation on the held-out sets of tools/eval_sets.sh (docs/evaluation.md).
# Usage: tools/heldout_report.sh SETS_DIR OUT_DIR [KIND...]   (default kinds: grid spider city)
# "before" = the paper's method with the calibration shipped before issue 12 (git c34a37b);
# "after"  = config/estimator.yaml + config/calibration.yaml (the fitted additions), with one
# ablation row per addition. Writes OUT_DIR/<before|after>_<kind>/ and OUT_DIR/results.md.
set -euo pipefail
SETS=$1
OUT=$2
shift 2
KINDS=("${@:-grid spider city}")
read -r -a KINDS <<<"${KINDS[*]}"
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=$ROOT/.venv/bin
V=paper,no_footprint,no_speed_up_delta,no_interaction,no_yield,no_queue,no_turn_forecast,pedestrian_proximity
mkdir -p "$OUT"
git -C "$ROOT" show c34a37b:config/calibration.yaml >"$OUT/calibration_before.yaml"
# The node's defaults now come from the installed calibration (with the additions it was
# fitted with): "before" switches that off, so it is the paper's method with its constants.
printf '/**:\n  ros__parameters:\n    calibration_file: none\n' >"$OUT/uncalibrated.yaml"
thr() { grep -E '^ +threshold:' "$1" | awk '{print $2}'; }
ARGS=()
for kind in "${KINDS[@]}"; do
  "$BIN/importance" eval "$SETS/$kind" --params-file "$ROOT/config/estimator.yaml" \
    --params-file "$OUT/uncalibrated.yaml" --params-file "$OUT/calibration_before.yaml" --no-ablations --no-pictures -j 2 \
    --out "$OUT/before_$kind" >"$OUT/before_$kind.txt" 2>&1 || true
  "$BIN/importance" eval "$SETS/$kind" --params-file "$ROOT/config/estimator.yaml" \
    --params-file "$ROOT/config/calibration.yaml" --variants "$V" -j 2 \
    --out "$OUT/after_$kind" >"$OUT/after_$kind.txt" 2>&1 || true
  ARGS+=("before/$kind=$OUT/before_$kind:$(thr "$OUT/calibration_before.yaml")")
  ARGS+=("after/$kind=$OUT/after_$kind:$(thr "$ROOT/config/calibration.yaml")")
done
"$BIN/python" "$ROOT/tools/results_table.py" "${ARGS[@]}" | tee "$OUT/results.md"
