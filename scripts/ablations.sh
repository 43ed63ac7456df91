#!/usr/bin/env bash
# Ablations of docs/results.md on the synthetic Shelf test set (held-out CMU
# subject 13, release Shelf region, 1 px noise plus detector failures).
# Usage: scripts/ablations.sh [MODEL...]   (from the project root, release build)
set -euo pipefail
BIN=${BIN:-target/release/sweeppose}
MOCAP=${MOCAP:-../shared/data/mocap/cmu-more/daz/13}
FRAMES=${FRAMES:-200}
base=(eval synthetic --quiet --calibration tests/data/calibration_shelf.json --mocap "$MOCAP"
      --hold-out 13_ --frames "$FRAMES" --region=-1000..2000,-1600..1600 --detector-failures)
row() { "$BIN" "${base[@]}" "$@" | tail -1; }
echo "| rig | method | frames | people | MPJPE (mm) | found within 500 mm | PCP (%) | ghosts per frame | frames/s | variant |"
echo "|---|---|---:|---:|---:|---:|---:|---:|---:|---|"
for m in "$@"; do
  echo "$(row --model "$m") $m |"
  echo "$(row --model "$m" --refine) $m, --refine |"
done
echo "$(row --triangulate) triangulation baseline |"
echo "$(row --no-model) learning-free, D 64, D_rel 64 |"
echo "$(row --no-model --refine) learning-free, --refine |"
echo "$(row --no-model --depth-planes 16) learning-free, D 16 |"
echo "$(row --no-model --relative-planes 16) learning-free, D_rel 16 |"
echo "$(row --no-model --score-function paper-gaussian) learning-free, paper Gaussian |"
echo "$(row --no-model --score-function laplacian) learning-free, Laplacian |"
for cams in 0,1 0,1,2 0,1,2,3 0,2,4 1,3; do
  echo "$(row --no-model --cameras "$cams") learning-free, cameras $cams |"
  for m in "$@"; do echo "$(row --model "$m" --cameras "$cams") $m, cameras $cams |"; done
  echo "$(row --triangulate --cameras "$cams") triangulation, cameras $cams |"
done
