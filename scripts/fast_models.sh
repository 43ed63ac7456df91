#!/usr/bin/env bash
# Accuracy against speed of network variants (issue 19, lever 2): for each
# model file given, MPJPE on the synthetic Shelf-rig test sets of
# docs/models.md (held-out CMU subject 13, 200 frames: 1 px, 1 px with
# detector failures, the fitted detector noise) and Shelf-like frames per
# second one frame at a time (`sweeppose bench`, default kernel, this CPU);
# prints a markdown table and draws docs/fast_models.png.
#
#   scripts/fast_models.sh LABEL=MODEL [LABEL=MODEL ...]
#
# The variants are trained as the Shelf model is (its command in
# docs/models.md) plus `--hidden W --depth-planes D --relative-planes R`.
set -euo pipefail
BIN=${BIN:-target/release/sweeppose}
DATA=${DATA:-../shared/data}
OUT=${OUT:-docs/fast_models.png}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
echo "variant,set,frames_per_s,mpjpe_mm" > "$tmp/points.csv"
cpu=$("$BIN" --quiet bench --json --seconds 0.05 --kernels portable \
  | python3 -c 'import json,sys; c=json.load(sys.stdin)["cpu"]; print("%s, family %s model %s" % (c["model"], c["family"], c["model_number"]))')
echo "CPU: $cpu"; echo
echo "| variant | model | Shelf-like fps | MPJPE 1 px | with failures | fitted noise |"
echo "|---|---|---:|---:|---:|---:|"
for arg in "$@"; do
  label=${arg%%=*}; model=${arg#*=}
  fps=$("$BIN" --quiet bench --json --seconds 1 --model "$model" \
    | python3 -c 'import json,sys; d=json.load(sys.stdin); print(round(d["kernels"][d["kernel"]]["fps_shelf"]["stream"]))')
  row="| $label | $model | $fps"
  for set in "1 px=" "with failures=--detector-failures" "fitted noise=--noise fitted:models/detector-noise.json"; do
    name=${set%%=*}; flags=${set#*=}
    # shellcheck disable=SC2086
    mm=$("$BIN" --quiet eval synthetic --calibration tests/data/calibration_shelf.json \
      --mocap "$DATA/mocap/cmu-more/daz/13" --hold-out 13_ --frames 200 \
      --region=-1000..2000,-1600..1600 --persons 1..5 --model "$model" $flags \
      | tail -1 | awk -F'|' '{gsub(/ /,"",$6); print $6}')
    row="$row | $mm"
    echo "$label,Shelf rig: $name,$fps,$mm" >> "$tmp/points.csv"
  done
  echo "$row |"
done
"$BIN" --quiet plot speed-accuracy --points "$tmp/points.csv" --out "$OUT" \
  --title "Shelf rig: MPJPE against Shelf-like frames/s, width, person planes D, joint planes R ($cpu)"
echo; echo "wrote $OUT"
