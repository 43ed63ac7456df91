"""Per-frame cost of the Python call against `sweeppose stream` on the same frames.

    python examples/python/bench_overhead.py [SWEEPPOSE_BINARY [REPEATS]]

Shelf size: the 3 frames of tests/data/shelf_pred.pkl (5 cameras, 3 to 5 people per
view) repeated REPEATS times (default 100) with increasing frame numbers, the shipped
Shelf model. `sweeppose stream` reads them as detection JSON Lines on stdin and reports
its latency per frame (line read -> parsed -> estimated -> JSON line written and
flushed; p50). The Python side times, per frame, `pipe.estimate(views)` on numpy arrays
plus reading `.poses` back as an array (numpy in, numpy out), and the same through a
live `pipe.stream()` (`push`, the stream's own work buffers, as `sweeppose stream` keeps). Rounds alternate between
the two so that a loaded machine slows both alike; the best round of each is reported.
"""

import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import sweeppose as sp

root = Path(__file__).resolve().parents[2]
cli = sys.argv[1] if len(sys.argv) > 1 else str(root / "target/release/sweeppose")
repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 100
rounds = 3

calibration = root / "tests/data/calibration_shelf.json"
rig = sp.Rig.load(calibration)
base = sp.read_detections(root / "tests/data/shelf_pred.pkl", rig)
frames = [(i * len(base) + f.number, f.views) for i in range(repeats) for f in base]

with tempfile.TemporaryDirectory() as tmp:
    lines = Path(tmp) / "frames.jsonl"
    with open(lines, "w") as out:
        for number, views in frames:
            record = {
                "frame": number,
                "views": {c: [{"keypoints": kp.tolist()} for kp in v] for c, v in views.items()},
            }
            out.write(json.dumps(record) + "\n")

    def stream_p50():
        with open(lines, "rb") as stdin:
            proc = subprocess.run(
                [cli, "stream", "--calibration", str(calibration), "--model",
                 str(root / "models/shelf.safetensors")],
                stdin=stdin, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, check=True,
            )
        m = re.search(r"p50 ([0-9.]+) ms", proc.stderr)
        if m is None:
            raise SystemExit(f"no latency line from sweeppose stream: {proc.stderr}")
        return float(m.group(1))

    pipe = sp.Pipeline(rig, model="shelf")

    def p50(call):
        """Median ms of `call(views, frame=number)` plus reading `.poses`, per frame."""
        ms = []
        for number, views in frames:
            started = time.perf_counter()
            call(views, frame=number).poses
            ms.append((time.perf_counter() - started) * 1e3)
        return statistics.median(ms)

    def python_p50():
        return p50(pipe.estimate)

    def push_p50():
        return p50(pipe.stream().push)

    python_p50()  # warm up (first-touch allocations)
    cli_best, py_best, push_best = float("inf"), float("inf"), float("inf")
    for r in range(rounds):
        c, p, q = stream_p50(), python_p50(), push_p50()
        cli_best, py_best, push_best = min(cli_best, c), min(py_best, p), min(push_best, q)
        print(f"round {r + 1}: stream p50 {c:.2f} ms, Python estimate p50 {p:.2f} ms, Stream.push p50 {q:.2f} ms")

print(
    f"{len(frames)} frames, best of {rounds}: stream {cli_best:.2f} ms/frame, "
    f"Python estimate {py_best:.2f} ms/frame ({100 * (py_best / cli_best - 1):+.1f} %), "
    f"Stream.push {push_best:.2f} ms/frame ({100 * (push_best / cli_best - 1):+.1f} %)"
)
