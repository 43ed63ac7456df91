#!/usr/bin/env bash
# The speed figures of docs/performance.md, measured in one run on this
# machine: `sweeppose bench --json` (every kernel, cost curves) and the ONNX
# Runtime anchor (../shared/bench/ort_baseline.py; needs
# `pip install onnxruntime onnx numpy`). Prints markdown tables with the
# ratios; writes docs/cost_curves.png.
#
#   scripts/bench.sh [SECONDS_PER_MEASUREMENT]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-1}
ort=${ORT_BASELINE:-../shared/bench/ort_baseline.py}
cargo build --release --quiet --features train
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python3 "$ort" > "$tmp/ort.json"
./target/release/sweeppose bench --quiet --json --seconds "$seconds" \
    --curves docs/cost_curves.png > "$tmp/sweeppose.json"
python3 - "$tmp/ort.json" "$tmp/sweeppose.json" <<'PY'
import json, sys
ort = json.load(open(sys.argv[1]))
sp = json.load(open(sys.argv[2]))
batches = ["1", "15", "64"]
cpu = sp["cpu"]
print(f"CPU: {cpu['model']} (family {cpu['family']}, model {cpu['model_number']}; {' '.join(cpu['flags'])})\n")
print(f"ONNX Runtime {ort.get('onnxruntime', '?')}, {ort.get('threads', '?')} threads; default kernel: {sp['kernel']}\n")
for net in ["jointnet", "posenet"]:
    key = f"{net}_poses_per_s"
    print(f"| {net} poses/s | " + " | ".join(f"batch {b}" for b in batches) + " |")
    print("|---|" + "---:|" * len(batches))
    print("| ONNX Runtime | " + " | ".join(f"{ort[key][b]:.0f}" for b in batches) + " |")
    for name, k in sp["kernels"].items():
        cells = [f"{k[key][b]:.0f} ({k[key][b] / ort[key][b]:.1f}x)" for b in batches]
        print(f"| sweeppose {name} | " + " | ".join(cells) + " |")
    print()
# A reduced-precision kernel against the fp32 kernel of its instruction set.
for reduced, fp32 in [("avx2int8", "avx2"), ("avx512bf16", "avx512")]:
    if reduced in sp["kernels"] and fp32 in sp["kernels"]:
        r, f = sp["kernels"][reduced], sp["kernels"][fp32]
        cells = ", ".join(f"{r['jointnet_poses_per_s'][b] / f['jointnet_poses_per_s'][b]:.2f}x at batch {b}" for b in batches)
        print(f"JointNet {reduced} against {fp32}: {cells}\n")
print("| kernel | frames | stream fps | batched fps | score volumes | PoseNet | JointNet | fusion |")
print("|---|---|---:|---:|---:|---:|---:|---:|")
for name, k in sp["kernels"].items():
    for frames, label in [("fps_shelf", "Shelf-like (5 cameras, 4 people)"), ("fps_campus", "Campus-like (3 cameras, 3 people)")]:
        f = k[frames]
        s = f["stream_shares"]
        shares = " | ".join(f"{100 * s[x]:.0f} %" for x in ["score_volumes", "posenet", "jointnet", "fusion"])
        print(f"| {name} | {label} | {f['stream']:.0f} | {f['batched']:.0f} | {shares} |")
fast = sp.get("fast")
if fast:
    for frames, label in [("fps_shelf", "Shelf-like (5 cameras, 4 people)"), ("fps_campus", "Campus-like (3 cameras, 3 people)")]:
        f = fast[frames]
        s = f["stream_shares"]
        shares = " | ".join(f"{100 * s[x]:.0f} %" for x in ["score_volumes", "posenet", "jointnet", "fusion"])
        base = sp["kernels"][sp["kernel"]][frames]
        print(f"| {sp['kernel']}, --fast ({fast['model']}) | {label} | {f['stream']:.0f} ({f['stream'] / base['stream']:.1f}x) | {f['batched']:.0f} ({f['batched'] / base['batched']:.1f}x) | {shares} |")
print()
for key, label in [("ms_per_frame_by_persons_5_cameras", "persons (5 cameras)"), ("ms_per_frame_by_cameras_4_persons", "cameras (4 persons)")]:
    if key in sp:
        print(f"| {label} | " + " | ".join(sp[key]) + " |")
        print("|---|" + "---:|" * len(sp[key]))
        print("| ms per frame | " + " | ".join(f"{v:.2f}" for v in sp[key].values()) + " |")
        if fast and key in fast:
            print("| ms per frame, --fast | " + " | ".join(f"{v:.2f}" for v in fast[key].values()) + " |")
        print()
PY
