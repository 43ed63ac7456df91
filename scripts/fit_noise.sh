#!/usr/bin/env bash
# Refits models/detector-noise.json and docs/detector-noise.png, and prints the
# tables of docs/models.md ("The detector error model"): real Campus HRNet
# detections (fitted on test frames 350-470, held out 650-750) and the Pose2Sim
# demo's real OpenPose BODY_25B balancing trial (fitted on frames 0-49, held out
# 50-99). From the project root, after `cargo build --release`, with ../shared/data.
set -euo pipefail
BIN=${BIN:-target/release/sweeppose}
DATA=${DATA:-../shared/data}
T=$DATA/real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session
B=$T/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial
"$BIN" fit-noise \
  --calibration tests/data/calibration_campus.json \
  --detections "$DATA/campus/pred_campus_maskrcnn_hrnet_coco.testframes.json" \
  --truth "$DATA/campus/actorsGT.mat" --skeleton auto --fit-frames 350..470 \
  --calibration "$T/S00_Calibration/Calib_qualisys.toml" --detections "$B/pose" \
  --truth "$B/pose-3d/S00_P00_T01_BalancingTrial_0-100.trc" --skeleton body25b --fit-frames 0..49 \
  --trc-y-up --out models/detector-noise.json --plot docs/detector-noise.png "$@"
