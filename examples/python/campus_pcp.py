"""The real Campus HRNet detections through Python, scored with the CLI's PCP protocol.

    python examples/python/campus_pcp.py [CAMPUS_DIR [SWEEPPOSE_BINARY]]

CAMPUS_DIR holds `pred_campus_maskrcnn_hrnet_coco.testframes.json` and `actorsGT.mat`
(default ../shared/data/campus beside the repository); the calibration is the shipped
tests/data/calibration_campus.json. The options are the library's defaults with the
shipped Campus model, those of `sweeppose infer --model campus` (people tracked and each
track smoothed over the run). Writes campus_py.jsonl and prints `sweeppose eval pcp` of it
(docs/python.md).
"""

import subprocess
import sys
import time
from pathlib import Path

import sweeppose as sp

root = Path(__file__).resolve().parents[2]
data = Path(sys.argv[1]) if len(sys.argv) > 1 else root.parent / "shared/data/campus"
cli = sys.argv[2] if len(sys.argv) > 2 else str(root / "target/release/sweeppose")

rig = sp.Rig.load(root / "tests/data/calibration_campus.json")
frames = sp.read_detections(data / "pred_campus_maskrcnn_hrnet_coco.testframes.json", rig)
pipe = sp.Pipeline(rig, model="campus")
started = time.perf_counter()
results = pipe.run(frames)
seconds = time.perf_counter() - started
out = Path("campus_py.jsonl")
sp.write(out, results)
print(f"{len(frames)} frames, {sum(len(r) for r in results)} poses in {seconds:.2f} s -> {out}")
subprocess.run(
    [cli, "eval", "pcp", "--dataset", "campus", "--gt", str(data / "actorsGT.mat"), "--pred", str(out)],
    check=True,
)
