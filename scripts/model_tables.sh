#!/usr/bin/env bash
# The tables of docs/models.md: every shipped model and both baselines on
# synthetic test sets of the held-out CMU subject 13 (Shelf and Campus rigs,
# the release's regions), on Campus with real HRNet detections, and against
# Pose2Sim's own triangulation of its demo. From the project root, after
# `cargo build --release --features train`, with ../shared/data beside the project.
set -euo pipefail
BIN=${BIN:-target/release/sweeppose}
DATA=${DATA:-../shared/data}
FRAMES=${FRAMES:-200}
MODELS=(models/shelf.safetensors models/campus.safetensors models/generic.safetensors)
methods() { for m in "${MODELS[@]}"; do echo "--model $m"; done; echo "--no-model"; echo "--triangulate"; }
synthetic() { # rig region extra...
  local rig=$1 region=$2; shift 2
  echo "| rig | method | frames | people | MPJPE (mm) | found within 500 mm | PCP (%) | ghosts per frame | frames/s |"
  echo "|---|---|---:|---:|---:|---:|---:|---:|---:|"
  methods | while read -r m; do
    # shellcheck disable=SC2086
    "$BIN" eval synthetic --quiet --calibration "$rig" --mocap "$DATA/mocap/cmu-more/daz/13" --hold-out 13_ \
      --frames "$FRAMES" --region="$region" $m "$@" | tail -1
  done
}
echo "### Shelf rig, 1 px noise"; echo
synthetic tests/data/calibration_shelf.json -1000..2000,-1600..1600 --persons 1..5
echo; echo "### Shelf rig, 1 px noise and detector failures"; echo
synthetic tests/data/calibration_shelf.json -1000..2000,-1600..1600 --persons 1..5 --detector-failures
echo; echo "### Campus rig, 1 px noise and detector failures"; echo
synthetic tests/data/calibration_campus.json -2500..8500,-1000..10000 --persons 1..4 --detector-failures
echo; echo "### Shelf rig, the fitted detector noise (models/detector-noise.json)"; echo
synthetic tests/data/calibration_shelf.json -1000..2000,-1600..1600 --persons 1..5 --noise fitted:models/detector-noise.json
echo; echo "### Campus rig, the fitted detector noise (models/detector-noise.json)"; echo
synthetic tests/data/calibration_campus.json -2500..8500,-1000..10000 --persons 1..4 --noise fitted:models/detector-noise.json
echo; echo "### Campus, real HRNet detections (222 test frames), fusion threshold 50 mm"; echo
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cp "$DATA/campus/actorsGT.mat" "$DATA/campus/pred_campus_maskrcnn_hrnet_coco.testframes.json" tests/data/calibration_campus.json "$tmp/"
echo "| method | Actor 1 | Actor 2 | Actor 3 | Average |"; echo "|---|---:|---:|---:|---:|"
methods | while read -r m; do for r in "--no-refine" "--refine"; do
  # shellcheck disable=SC2086
  total=$("$BIN" eval campus --quiet --data "$tmp" --fusion-threshold 50 $m $r | grep "Total PCP" | tr -d '*')
  echo "| ${m#--model } $r ${total#| Total PCP }"
done; done
echo; echo "### Pose2Sim demo (4 cameras, OpenPose BODY_25B), against Pose2Sim's own triangulation"; echo
S="$DATA/real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session"
T="$S/S00_P01_MultiParticipants/S00_P01_T02_Participants1-2"
echo "| method | reference | frames compared | frames without a pose | median (mm) | mean (mm) | p90 (mm) | poses per frame |"
echo "|---|---|---:|---:|---:|---:|---:|---:|"
methods | while read -r m; do
  # shellcheck disable=SC2086
  "$BIN" infer --quiet --calibration "$S/S00_Calibration/Calib_qualisys.toml" --detections "$T/pose" --skeleton body25b $m --out "$tmp/p.jsonl"
  for p in P1 P2; do
    echo "| ${m#--model } $("$BIN" eval trc --quiet --pred "$tmp/p.jsonl" --reference "$T/pose-3d/S00_P01_T02_Participants1-2_${p}_0-100.trc" --y-up | tail -1)"
  done
done
