#!/usr/bin/env bash
# The temporal-stage table of docs/results.md: real Campus HRNet detections
# (the 222 test frames, 25 fps) through `sweeppose infer` with each
# combination of fusion threshold, refinement and temporal stage (infer's
# defaults since session 9: 200 mm, --refine, tracked and smoothed), scored by
# `sweeppose eval pcp`. From the project root, after `cargo build --release`,
# with ../shared/data beside the project.
set -euo pipefail
BIN=${BIN:-target/release/sweeppose}
DATA=${DATA:-../shared/data}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
det="$DATA/campus/pred_campus_maskrcnn_hrnet_coco.testframes.json"
echo "| model | fusion | refine | temporal | Actor 1 | Actor 2 | Actor 3 | Average |"
echo "|---|---|---|---|---:|---:|---:|---:|"
for m in campus generic; do
  for f in "--fusion-threshold 100" "--fusion-threshold 200"; do
    for r in "--no-refine" "--refine"; do
      for t in "--per-frame" "--track --smooth --no-smooth-offline" "--smooth-accel 3000 --smooth-noise 40" "" "--limb-lengths"; do
        # shellcheck disable=SC2086
        "$BIN" --quiet infer --calibration tests/data/calibration_campus.json --detections "$det" \
          --model "models/$m.safetensors" $f $r $t --fps 25 --out "$tmp/p.jsonl"
        total=$("$BIN" --quiet eval pcp --dataset campus --gt "$DATA/campus/actorsGT.mat" \
          --pred "$tmp/p.jsonl" | grep "Total PCP" | tr -d '*')
        echo "| $m | ${f#--fusion-threshold } mm | ${r} | ${t:-tracked, smoothed, fitted noise (default)} ${total#| Total PCP }"
      done
    done
  done
done
