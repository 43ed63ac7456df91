#!/usr/bin/env bash
# The network ablations of docs/results.md: trains the variants
# (scripts/train_ablations.sh, skipped where OUT_DIR has them), scores each on
# the synthetic Shelf test set of scripts/ablations.sh, and draws their person
# depth recall (with the shipped models and the learning-free reading).
# Usage: scripts/network_ablations.sh OUT_DIR [PNG]   (from the project root, `cargo build --release --features train`)
set -euo pipefail
BIN=${BIN:-target/release/sweeppose}
MOCAP=${MOCAP:-../shared/data/mocap/cmu-more/daz/13}
FRAMES=${FRAMES:-200}
out=${1:?usage: scripts/network_ablations.sh OUT_DIR [PNG]}
png=${2:-docs/depth_recall.png}
BIN=$BIN scripts/train_ablations.sh "$out"
scene=(--calibration tests/data/calibration_shelf.json --mocap "$MOCAP" --hold-out 13_
       --frames "$FRAMES" --region=-1000..2000,-1600..1600 --detector-failures)
variants=(base d16 drel16 sliding plain laplacian)
labels=("D 64, D_rel 64, fixed windows, release Gaussian" "D 16" "D_rel 16" "sliding window (paper)" "plain soft-argmax" "Laplacian score")
echo "| variant | frames | people | MPJPE (mm) | found within 500 mm | PCP (%) | ghosts per frame |"
echo "|---|---:|---:|---:|---:|---:|---:|"
for i in "${!variants[@]}"; do
  r=$("$BIN" eval synthetic --quiet "${scene[@]}" --model "$out/${variants[$i]}.safetensors" | tail -1)
  # | rig | method | frames | people | MPJPE | found | PCP | ghosts | fps |
  echo "$r" | awk -F'|' -v l="${labels[$i]}" '{printf "| %s |%s|%s|%s|%s|%s|%s|\n", l, $4, $5, $6, $7, $8, $9}'
done
echo
echo "| seed 2 | frames | people | MPJPE (mm) | found within 500 mm | PCP (%) | ghosts per frame |"
echo "|---|---:|---:|---:|---:|---:|---:|"
for v in base-seed2 laplacian-seed2; do
  r=$("$BIN" eval synthetic --quiet "${scene[@]}" --model "$out/$v.safetensors" | tail -1)
  echo "$r" | awk -F'|' -v l="$v" '{printf "| %s |%s|%s|%s|%s|%s|%s|\n", l, $4, $5, $6, $7, $8, $9}'
done
echo
models=(); for v in "${variants[@]}" base-seed2 laplacian-seed2; do models+=("$out/$v.safetensors"); done
"$BIN" eval depth-recall --quiet "${scene[@]}" \
  --models "${models[@]}" models/shelf.safetensors models/generic.safetensors \
  --names "D 64 D_rel 64 (1000 steps),D 16,D_rel 16,sliding window,plain soft-argmax,Laplacian,base seed 2,Laplacian seed 2,shipped Shelf (5000 steps),shipped generic" \
  --learning-free --png "$png" --max-mm 200
