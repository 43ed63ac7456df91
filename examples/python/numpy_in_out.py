"""numpy in, numpy out: 2D poses from a plain pickle to 3D poses, with sweeppose.

    python examples/python/numpy_in_out.py [CALIBRATION PICKLE]

The defaults are the repository's Shelf fixtures: VoxelPose's calibration and its
HRNet detections (a dict keyed "{camera}_{frame}" of lists of {"pred": (17, 3)}),
read here with `pickle` alone, to show the arrays a detector hands over.
"""

import pickle
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

import sweeppose as sp

root = Path(__file__).resolve().parents[2]
calibration = Path(sys.argv[1]) if len(sys.argv) > 1 else root / "tests/data/calibration_shelf.json"
detections = Path(sys.argv[2]) if len(sys.argv) > 2 else root / "tests/data/shelf_pred.pkl"

rig = sp.Rig.load(calibration)
with open(detections, "rb") as f:
    raw = pickle.load(f)

# frame -> camera -> (N, 17, 3) float64: x, y (pixels), confidence.
frames = defaultdict(dict)
for key, people in raw.items():
    camera, frame = key.rsplit("_", 1)
    frames[int(frame)][camera] = np.stack([p["pred"] for p in people]) if people else np.zeros((0, 17, 3))

pipe = sp.Pipeline(rig, model="shelf")
for number in sorted(frames):
    out = pipe.estimate(frames[number], skeleton="coco17", frame=number)
    poses = out.poses  # (P, 17, 4): x, y, z (world mm), confidence
    hips = poses[:, 11:13, :3].mean(axis=1)  # mid-hip of each person
    print(f"frame {number}: {len(out)} people; mid-hips (mm):")
    for p, (x, y, z) in enumerate(hips):
        print(f"  person {p}: ({x:7.0f}, {y:7.0f}, {z:5.0f})  score {out.scores[p]:.2f}")
