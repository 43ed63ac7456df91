#!/usr/bin/env bash
# Runs every fuzz target (or those named) for SECONDS each, JOBS at a time,
# seeded from the project's fixtures and, where present, ../shared/data.
# Prints one markdown row per target: seconds, executions, corpus size,
# crashes (artifacts). Needs the nightly toolchain and cargo-fuzz
# (`cargo install cargo-fuzz`).
#
#   fuzz/run.sh SECONDS [JOBS] [TARGET ...]
set -uo pipefail
cd "$(dirname "$0")"
seconds=${1:?seconds per target}; shift
jobs=${1:-2}; [ $# -gt 0 ] && shift
root=$(cd .. && pwd)
shared=$root/../shared/data
targets=("$@")
[ ${#targets[@]} -gt 0 ] || mapfile -t targets < <(ls fuzz_targets | sed 's/\.rs$//')

seeds=$(mktemp -d)
trap 'rm -rf "$seeds"' EXIT
seed() { # target, files...
    local t=$1; shift
    mkdir -p "$seeds/$t"
    for f in "$@"; do
        [ -f "$f" ] && head -c 65536 "$f" > "$seeds/$t/$(echo "$f" | md5sum | cut -c1-12)"
    done
    return 0
}
seed voxelpose_calibration "$root"/tests/data/calibration_{shelf,campus}.json "$shared"/mmpose-testdata/*/calibration_*.json
seed panoptic_calibration "$root"/tests/data/calibration_160906_band1_hd5.json
seed panoptic_pose $(ls "$shared"/panoptic/160906_band1/hdPose3d_stage1_coco19/*.json 2>/dev/null | head -5)
seed opencv_yaml "$root"/tests/data/easymocap/*.yml
seed pose2sim_toml "$root"/tests/data/Calib_qualisys.toml $(find "$shared"/real -name 'Calib*.toml' 2>/dev/null)
seed openpose_json $(ls "$root"/tests/data/openpose_pose2sim/cam01_json/*.json | head -5)
seed release_pickle "$root"/tests/data/release/*.pkl "$root"/tests/data/shelf_pred.pkl "$shared"/mmpose-testdata/*/*.pkl
seed matlab "$shared"/mmpose-testdata/*/actorsGT.mat
seed bvh $(find "$shared"/mocap -name '*.bvh' -size -100k 2>/dev/null | head -5) "$root"/assets/demo/13_11.bvh
seed asf_amc "$root"/tests/data/mocap/11.asf "$root"/tests/data/mocap/11_01.amc
seed trc $(find "$shared"/real -name '*.trc' 2>/dev/null | head -3)
# Inputs made here: JSON Lines, COCO results and a small model file.
"$root"/target/release/sweeppose --quiet demo --frames 3 --out "$seeds/demo" > /dev/null
seed jsonl "$seeds"/demo/detections.jsonl "$seeds"/demo/poses.jsonl
mkdir -p "$seeds/coco_results"
echo '[{"image_id": 1, "file_name": "0/12.jpg", "category_id": 1, "keypoints": [1,2,1,3,4,1], "score": 0.9}]' > "$seeds/coco_results/a"
"$root"/target/release/sweeppose --quiet train --calibration "$root"/tests/data/calibration_shelf.json \
    --mocap "$root"/tests/data/mocap --out "$seeds/tiny.safetensors" --steps 1 --hidden 4 --batch 2 \
    --validate-every 0 --validation-frames 1 > /dev/null 2>&1
seed model_file "$seeds/tiny.safetensors"

run_one() {
    local t=$1
    mkdir -p "corpus/$t" "artifacts/$t"
    local log="logs/$t.log"; mkdir -p logs
    cargo +nightly fuzz run -O "$t" "corpus/$t" "$seeds/$t" -- \
        -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=2048 -timeout=10 \
        -artifact_prefix="artifacts/$t/" -print_final_stats=1 > "$log" 2>&1
    local execs corpus crashes
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
    corpus=$(ls "corpus/$t" | wc -l)
    crashes=$(ls "artifacts/$t" | wc -l)
    echo "| $t | $seconds | ${execs:-?} | $corpus | $crashes |"
}
export -f run_one
export seconds seeds
echo "| target | seconds | executions | corpus | crashes |"
echo "|---|---:|---:|---:|---:|"
printf '%s\n' "${targets[@]}" | xargs -P "$jobs" -I{} bash -c 'run_one {}'
