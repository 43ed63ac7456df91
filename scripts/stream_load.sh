#!/usr/bin/env bash
# The stream load figures of docs/reliability.md: `sweeppose stream` fed N
# frames of the demo's detections (Shelf rig, 4 people) with every 20th line
# malformed (5 %), with the shipped Shelf model. Checks that every good frame
# is answered and every bad line reported by number, and prints peak RSS.
#
#   scripts/stream_load.sh [N ...]      (default: 1000 10000)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --features train
bin=./target/release/sweeppose
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
[ $# -gt 0 ] || set -- 1000 10000
for n in "$@"; do
    # The demo's clips loop, so any number of frames up to its cap of 10,000.
    "$bin" --quiet demo --frames "$n" --out "$tmp/demo" > /dev/null
    python3 - "$tmp/demo/detections.jsonl" "$tmp/in.jsonl" <<'PY'
import sys
src, dst = sys.argv[1], sys.argv[2]
bad_kinds = [
    lambda l: l[: len(l) // 2].encode(),                      # cut short
    lambda l: b"{\xff\xfe}",                                  # not UTF-8
    lambda l: b'{"frame": "seven", "views": {}}',             # wrong type
    lambda l: b'{"frame": 1, "views": {"nope": []}}',         # unknown camera
    lambda l: b'{"frame": 1, "views": {"0": [{"keypoints": [[1, 2]]}]}}',
    lambda l: b"[1, 2, 3]",
]
with open(src) as f, open(dst, "wb") as out:
    for i, line in enumerate(f, start=1):
        line = line.rstrip("\n")
        out.write(bad_kinds[(i // 20) % 6](line) if i % 20 == 7 else line.encode())
        out.write(b"\n")
PY
    /usr/bin/time -v "$bin" stream --calibration tests/data/calibration_shelf.json \
        --model models/shelf.safetensors < "$tmp/in.jsonl" > "$tmp/out.jsonl" 2> "$tmp/err.txt"
    lines=$(wc -l < "$tmp/in.jsonl")
    bad=$(awk 'NR % 20 == 7' "$tmp/in.jsonl" | wc -l)
    answered=$(wc -l < "$tmp/out.jsonl")
    reported=$(grep -c '^error:' "$tmp/err.txt" || true)
    # Every reported line number is one of the malformed ones, in order.
    want=$(seq 7 20 "$lines" | tr '\n' ' ')
    got=$(grep '^error:' "$tmp/err.txt" | sed -E 's/.*line ([0-9]+).*/\1/' | tr '\n' ' ')
    [ "$want" = "$got" ] && numbers=ok || numbers=MISMATCH
    rss=$(grep 'Maximum resident' "$tmp/err.txt" | awk '{print $NF}')
    summary=$(grep '^stream:' "$tmp/err.txt" || true)
    echo "| $n | $lines | $bad | $answered | $reported ($numbers) | $((rss / 1024)) MiB | $summary |"
done
