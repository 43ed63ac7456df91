#!/usr/bin/env bash
# The bounded-frame figures of docs/reliability.md ("A frame's work, bounded"):
#
# 1. One hostile frame: 999 poses in each of two views of the Shelf rig, every one
#    within 40 px of one person (each is a candidate match for every other), through
#    `stream` with the default bound (100 poses a view), with --max-latency-ms 50,
#    and with the bound lifted (--max-poses-per-view 1000).
# 2. 16 cameras x 8 people of the CMU Panoptic dome (`bench --scale-write`: 500
#    frames, looped and renumbered up to N), through `stream` with default flags and
#    with --max-latency-ms 50: stream's own latency line, and peak memory at 1,000
#    and at 10,000 frames (flat if equal).
#
#   scripts/stream_budget.sh [N ...]      (default: 1000 10000)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=$PWD/target/release/sweeppose
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
[ $# -gt 0 ] || set -- 1000 10000
lscpu | grep -m1 'Model name' || true

"$bin" --quiet demo --frames 1 --out "$tmp/demo" > /dev/null
python3 - "$tmp/demo/detections.jsonl" "$tmp/hostile.jsonl" <<'PY'
import json, random, sys
src, dst = sys.argv[1], sys.argv[2]
line = json.loads(open(src).readline())
views = line["views"]
random.seed(0)
hostile = {}
for cam in ("0", "1"):
    person = views[cam][0]["keypoints"]
    poses = []
    for _ in range(999):
        dx, dy = random.uniform(-40, 40), random.uniform(-40, 40)
        poses.append({"keypoints": [[x + dx, y + dy, c] for x, y, c in person]})
    hostile[cam] = poses
json.dump({"frame": 0, "views": hostile}, open(dst, "w"))
open(dst, "a").write("\n")
PY
for flags in "" "--max-latency-ms 50" "--max-poses-per-view 1000"; do
    echo "hostile frame, stream ${flags:-(default)}:"
    "$bin" stream --calibration tests/data/calibration_shelf.json $flags \
        < "$tmp/hostile.jsonl" 2>&1 > /dev/null | grep -E '^(stream|warning)'
done

"$bin" --quiet bench --scale --scale-cells 16,8 --scale-frames 500 --scale-write "$tmp/cells"
cell="$tmp/cells/16-cameras-8-people"
for n in "$@"; do
    python3 - "$cell/detections.jsonl" "$tmp/in.jsonl" "$n" <<'PY'
import sys
src, dst, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
lines = open(src).read().splitlines()
with open(dst, "w") as out:
    for i in range(n):
        # Frame numbers go on rising: a loop is a jump, not time going back.
        rest = lines[i % len(lines)].split(",", 1)[1]
        out.write('{"frame":%d,%s\n' % (i, rest))
PY
    for flags in "" "--max-latency-ms 50"; do
        /usr/bin/time -v "$bin" stream --calibration "$cell/calibration.toml" $flags \
            < "$tmp/in.jsonl" > "$tmp/out.jsonl" 2> "$tmp/err.txt"
        rss=$(grep 'Maximum resident' "$tmp/err.txt" | awk '{print $NF}')
        echo "| $n | ${flags:-(default)} | $(wc -l < "$tmp/out.jsonl") | $((rss / 1024)) MiB | $(grep '^stream:' "$tmp/err.txt" | tr '\n' ' ')|"
    done
done
