#!/usr/bin/env bash
# The "Defaults" tables of docs/results.md (issue 18): candidate default
# configurations of `sweeppose infer` on every real set with a reference:
# Campus HRNet detections (222 test frames; all frames, and the 650-750 range
# that the detector error model was not fitted on) scored by `eval pcp`, and
# the Pose2Sim demo's OpenPose detections against Pose2Sim's own
# triangulation, raw and Butterworth-filtered (as Pose2Sim delivers it).
# From the project root, after `cargo build --release`, with ../shared/data.
set -euo pipefail
BIN=${BIN:-target/release/sweeppose}
DATA=${DATA:-../shared/data}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
CANDIDATES=(
  "--per-frame --no-refine --fusion-threshold 100"
  "--per-frame --no-refine"
  "--per-frame"
  "--no-smooth-offline"
  "--smooth-accel 3000 --smooth-noise 40"
  ""
)
det="$DATA/campus/pred_campus_maskrcnn_hrnet_coco.testframes.json"
echo "### Campus, real HRNet detections"; echo
echo "| model | flags | Actor 1 | Actor 2 | Actor 3 | Average | Average, frames 650-750 |"
echo "|---|---|---:|---:|---:|---:|---:|"
for m in campus generic; do
  for c in "${CANDIDATES[@]}"; do
    # shellcheck disable=SC2086
    "$BIN" --quiet infer --calibration tests/data/calibration_campus.json --detections "$det" \
      --model "models/$m.safetensors" $c --out "$tmp/p.jsonl"
    all=$("$BIN" --quiet eval pcp --dataset campus --gt "$DATA/campus/actorsGT.mat" --pred "$tmp/p.jsonl" | grep "Total PCP" | tr -d '*')
    held=$("$BIN" --quiet eval pcp --dataset campus --gt "$DATA/campus/actorsGT.mat" --pred "$tmp/p.jsonl" --frames 650..750 | grep "Total PCP" | tr -d '*' | awk -F'|' '{print $(NF-1)}')
    echo "| $m | ${c:-(none: the defaults)} ${all#| Total PCP }${held} |"
  done
done
S="$DATA/real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session"
T="$S/S00_P01_MultiParticipants/S00_P01_T02_Participants1-2"
echo; echo "### Pose2Sim demo, generic model, against Pose2Sim's triangulation (median mm)"; echo
echo "| flags | P1 raw | P1 filtered | P2 raw | P2 filtered | poses per frame |"
echo "|---|---:|---:|---:|---:|---:|"
for c in "${CANDIDATES[@]}"; do
  # shellcheck disable=SC2086
  "$BIN" --quiet infer --calibration "$S/S00_Calibration/Calib_qualisys.toml" --detections "$T/pose" \
    --skeleton body25b --model models/generic.safetensors $c --fps 60 --out "$tmp/p.jsonl"
  row="| ${c:-(none: the defaults)} --fps 60"
  for p in P1 P2; do for f in "" _filt_butterworth; do
    r=$("$BIN" --quiet eval trc --pred "$tmp/p.jsonl" --reference "$T/pose-3d/S00_P01_T02_Participants1-2_${p}_0-100$f.trc" --y-up | tail -1)
    row="$row | $(echo "$r" | awk -F'|' '{gsub(/ /,"",$5); print $5}')"
    ppf=$(echo "$r" | awk -F'|' '{gsub(/ /,"",$8); print $8}')
  done; done
  echo "$row | $ppf |"
done
