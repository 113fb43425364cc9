#!/usr/bin/env bash
# Before/after evaluation on held-out sets (docs/evaluation.md, "Protocol").
# Usage: tools/heldout_report.sh SETS_DIR OUT_DIR [KIND...]   (default kinds: grid spider city)
# SETS_DIR/KIND holds the labelled scenes of one network kind.
# "before" = the configuration main shipped at 5f02844 (its config/estimator.yaml and
#            config/calibration.yaml), with its paper row;
# "after"  = config/estimator.yaml + config/calibration.yaml of this checkout, with one
#            ablation row per addition it uses and one with_* row per addition it leaves off.
# Writes OUT_DIR/<before|after>_<kind>/, OUT_DIR/results.md and OUT_DIR/provenance.md;
# then 'tools/publish_results.py OUT_DIR' regenerates the README's results section and
# docs/results.md from them. CACHE=DIR in the environment passes --cache DIR to the evals.
set -euo pipefail
SETS=$1
OUT=$2
shift 2
KINDS=("${@:-grid spider city}")
read -r -a KINDS <<<"${KINDS[*]}"
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=$ROOT/.venv/bin
BEFORE=5f02844
V=paper,no_footprint,no_speed_up_delta,no_interaction,no_attention,pedestrian_proximity
V=$V,no_queue,with_yield,with_turn_forecast
mkdir -p "$OUT"
git -C "$ROOT" show "$BEFORE:config/estimator.yaml" >"$OUT/estimator_before.yaml"
git -C "$ROOT" show "$BEFORE:config/calibration.yaml" >"$OUT/calibration_before.yaml"
printf '/**:\n  ros__parameters:\n    calibration_file: %s\n' "$OUT/calibration_before.yaml" \
  >"$OUT/use_before.yaml"
thr() { grep -E '^ +threshold:' "$1" | awk '{print $2}'; }
ARGS=()
{
  echo "- code: $(git -C "$ROOT" rev-parse --short HEAD)$(git -C "$ROOT" diff --quiet || echo ' (uncommitted changes)'), $(date -u '+%Y-%m-%d %H:%M UTC')"
  echo "- before: config/estimator.yaml and config/calibration.yaml at $BEFORE (threshold $(thr "$OUT/calibration_before.yaml"))"
  echo "- after: config/estimator.yaml and config/calibration.yaml of the code above (threshold $(thr "$ROOT/config/calibration.yaml"))"
} >"$OUT/provenance.md"
for kind in "${KINDS[@]}"; do
  versions=$(tail -q -n +2 "$SETS/$kind"/*.labels.csv | awk -F, '{print $NF}' | sort -u | tr '\n' ' ')
  scenes=$(find "$SETS/$kind" -maxdepth 1 -name '*.labels.csv' | wc -l)
  echo "- $kind: $SETS/$kind, $scenes scenes, label version ${versions% }" >>"$OUT/provenance.md"
  "$BIN/importance" eval "$SETS/$kind" --params-file "$OUT/estimator_before.yaml" \
    --params-file "$OUT/use_before.yaml" --variants paper --no-pictures -j 2 ${CACHE:+--cache "$CACHE"} \
    --out "$OUT/before_$kind" >"$OUT/before_$kind.txt" 2>&1 || true
  "$BIN/importance" eval "$SETS/$kind" --params-file "$ROOT/config/estimator.yaml" \
    --variants "$V" -j 2 ${CACHE:+--cache "$CACHE"} --out "$OUT/after_$kind" >"$OUT/after_$kind.txt" 2>&1 || true
  ARGS+=("before/$kind=$OUT/before_$kind:$(thr "$OUT/calibration_before.yaml")")
  ARGS+=("after/$kind=$OUT/after_$kind:$(thr "$ROOT/config/calibration.yaml")")
done
"$BIN/python" "$ROOT/tools/results_table.py" "${ARGS[@]}" | tee "$OUT/results.md"
