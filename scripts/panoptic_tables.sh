#!/usr/bin/env bash
# The Panoptic development tables of docs/results.md: 160906_band1 and
# band2 from ../shared/data/panoptic, ground truth projected into the
# release's five HD cameras (00_03, 00_06, 00_12, 00_13, 00_23) with noise
# standing in for detections; every method on the same inputs.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${BIN:-}" ]; then cargo build --release --quiet --features train; fi
bin=${BIN:-./target/release/sweeppose}
data=${PANOPTIC:-../shared/data/panoptic}
for variant in "--noise 1" "--noise 1 --detector-failures" "--noise 3 --detector-failures" \
               "--noise fitted:models/detector-noise.json"; do
    echo
    echo "$variant:"
    first=1
    for seq in 160906_band1 160906_band2; do
        for method in "--model models/generic.safetensors" "--model models/shelf.safetensors" \
                      "--model models/campus.safetensors" "--no-model" "--triangulate"; do
            # shellcheck disable=SC2086
            "$bin" --quiet eval panoptic --data "$data/$seq" $variant $method | tail -n +$((first ? 1 : 3))
            first=0
        done
    done
done
