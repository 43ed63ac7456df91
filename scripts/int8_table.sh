#!/usr/bin/env bash
# The int8 kernel (avx2int8) against fp32 AVX2, for docs/performance.md: how
# far per-view joints move on the synthetic Shelf and Campus test sets
# (`eval synthetic --compare-kernel`), and real Campus PCP with `infer`'s
# defaults under each kernel. From the project root, after
# `cargo build --release --features train`, with ../shared/data beside the project.
set -euo pipefail
BIN=${BIN:-target/release/sweeppose}
DATA=${DATA:-../shared/data}
FRAMES=${FRAMES:-200}
compare() { # rig region model extra...
  local rig=$1 region=$2 model=$3; shift 3
  SWEEPPOSE_KERNEL=avx2 "$BIN" eval synthetic --quiet --calibration "$rig" \
    --mocap "$DATA/mocap/cmu-more/daz/13" --hold-out 13_ --frames "$FRAMES" --region="$region" \
    --model "$model" --compare-kernel avx2int8 "$@" | tail -1 | sed "s/^| avx2 → avx2int8 /| $(basename "$rig" .json), $(basename "$model" .safetensors)${*:+, $*} /"
}
echo "| test set, model | per-view joints | mean move (mm) | 99th / 99.9th percentile (mm) | max (mm) | over 0.5 mm | MPJPE (mm) | PCP (%) |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|"
compare tests/data/calibration_shelf.json -1000..2000,-1600..1600 models/shelf.safetensors
compare tests/data/calibration_shelf.json -1000..2000,-1600..1600 models/generic.safetensors
compare tests/data/calibration_campus.json -2500..8500,-1000..10000 models/campus.safetensors --persons 1..4 --detector-failures
echo
echo "| Campus, real HRNet detections, \`infer\` defaults | avx2 PCP (%) | avx2int8 PCP (%) |"
echo "|---|---:|---:|"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
for model in models/campus.safetensors models/generic.safetensors; do
  row="| $(basename "$model" .safetensors)"
  for kernel in avx2 avx2int8; do
    SWEEPPOSE_KERNEL=$kernel "$BIN" infer --quiet --calibration tests/data/calibration_campus.json \
      --detections "$DATA/campus/pred_campus_maskrcnn_hrnet_coco.testframes.json" --model "$model" \
      --out "$tmp/$kernel.jsonl"
    total=$("$BIN" --quiet eval pcp --dataset campus --gt "$DATA/campus/actorsGT.mat" --pred "$tmp/$kernel.jsonl" \
      | grep "Total PCP" | tr -d '*' | awk -F'|' '{print $(NF-1)}')
    row="$row | ${total// /}"
  done
  echo "$row |"
done
