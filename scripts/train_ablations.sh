#!/usr/bin/env bash
# Trains the network ablations of docs/results.md: the same short recipe on the
# Shelf rig with one thing changed per model (D, D_rel, person soft-argmax,
# score function), seed 1; the baseline and the Laplacian score also with seed 2.
# They are short runs (STEPS, default 1000), so compare them with each other,
# not with the shipped 5000-step models.
# Usage: scripts/train_ablations.sh OUT_DIR   (from the project root, `cargo build --release --features train`)
set -euo pipefail
BIN=${BIN:-target/release/sweeppose}
M=${MOCAP_ROOT:-../shared/data/mocap}
STEPS=${STEPS:-1000}
out=${1:?usage: scripts/train_ablations.sh OUT_DIR}
mkdir -p "$out"
train() { # name seed flags...
  local name=$1 seed=$2; shift 2
  [ -f "$out/$name.safetensors" ] && return 0
  "$BIN" train --quiet --calibration tests/data/calibration_shelf.json \
    --mocap "$M/cmu-asf-amc" "$M/cmu-bvh" "$M/cmu-more" "$M/other" --hold-out 13_ dataset- \
    --out "$out/$name.safetensors" --steps "$STEPS" --lr 1e-3 --final-lr-ratio 0.02 \
    --validate-every 0 --seed "$seed" "$@"
}
train base 1
train d16 1 --depth-planes 16
train drel16 1 --relative-planes 16
train sliding 1 --person-softargmax sliding
train plain 1 --person-softargmax plain
train laplacian 1 --score-function laplacian
# The one variant that beat the baseline, again with another seed.
train base-seed2 2
train laplacian-seed2 2 --score-function laplacian
