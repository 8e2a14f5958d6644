# Sourced by the study scripts. Needs PY, DS, CACHE and RUNS set.
#
# calibrated_export RUN NAME: RUNS/potamoi-NAME-score.safetensors from RUN's best.pt, with
# the mask, NMS and score thresholds chosen on val in turn, as the shipped model's were
# (each calibration runs the previous step's export).
threshold() { $PY -c 'import json,sys; print(json.load(open(sys.argv[1]))["threshold"])' "$1"; }

calibrated_export() {
  local run=$1 name=$2 from step out
  from=$RUNS/$run/best.pt
  for step in mask nms score; do
    out=$RUNS/potamoi-$name-$step.safetensors
    $PY "tools/reference/calibrate_$step.py" --checkpoint "$from" --data "$DS" --split val \
      --cache "$CACHE" --json "$RUNS/calib-$step-$name.json" > "$RUNS/calib-$step-$name.txt"
    $PY tools/reference/export.py --checkpoint "$from" --out "$out" --version "$name-$step" \
      "--$step-$([[ $step == nms ]] && echo iou || echo threshold)" \
      "$(threshold "$RUNS/calib-$step-$name.json")"
    from=$out
  done
}
