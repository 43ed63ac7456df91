"""Synchronised videos to 3D poses: rtmlib's 2D detector on every camera, sweeppose to fuse them.

Needs: sweeppose (`pip install .` in the repository) and rtmlib with its ONNX runtime
and OpenCV (`pip install rtmlib onnxruntime opencv-python`; `onnxruntime-gpu` and
`--device cuda` for a GPU). rtmlib downloads its detector and pose models (ONNX, tens of
MB) on first use, so this example is not run in CI.

    python examples/python/rtmlib_to_3d.py --calibration Calib.toml \\
        cam01.mp4 cam02.mp4 cam03.mp4 cam04.mp4 --out poses.trc
    python examples/python/rtmlib_to_3d.py --calibration Calib.toml \\
        cam_01=videos/a.mp4 cam_02=videos/b.mp4 --solution body-with-feet --track --smooth --out poses.trc

Videos: one per camera of the rig, either in the rig's camera order or as NAME=VIDEO
(the names `sp.Rig.load(CALIB).cameras` lists). They must be synchronised (frame i of
every video is one instant) and of the size the cameras were calibrated at; reading stops
at the end of the shortest.

Per frame and camera, rtmlib gives keypoints (N, K, 2) in pixels and scores (N, K);
stacked to (N, K, 3) they are what `Pipeline.estimate` takes. --solution body is
rtmlib's `Body` (COCO-17), body-with-feet its `BodyWithFeet` (Halpe-26), wholebody its
`Wholebody` (COCO-WholeBody 133, of which the first 17 joints are COCO-17). rtmlib's
scores are SimCC maxima, not probabilities: clipped here to [0, 1], and a joint below
--kpt-thr gets confidence 0 (missing).

Without --track each frame is estimated as it is read (`Pipeline.estimate`) and the
poses are written at the end; with --track the 2D detections are kept and
`Pipeline.run` estimates and tracks them all (one TRC file per track).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

import sweeppose as sp

SOLUTIONS = {
    # name: (rtmlib class, sweeppose skeleton, joints kept)
    "body": ("Body", "coco17", None),
    "body-with-feet": ("BodyWithFeet", "halpe26", None),
    "wholebody": ("Wholebody", "coco17", 17),
}


def camera_videos(rig: sp.Rig, videos: List[str]) -> Dict[str, Path]:
    """Rig camera name -> video, from NAME=VIDEO arguments or videos in rig order."""
    if all("=" in v for v in videos):
        pairs = dict(v.split("=", 1) for v in videos)
        unknown = [n for n in pairs if n not in rig]
        if unknown:
            sys.exit(f"unknown camera(s) {', '.join(unknown)}; the rig has {', '.join(rig.cameras)}")
        return {name: Path(pairs[name]) for name in rig.cameras if name in pairs}
    if any("=" in v for v in videos):
        sys.exit("give every video as NAME=VIDEO, or none")
    if len(videos) != len(rig):
        sys.exit(f"{len(videos)} videos for {len(rig)} cameras ({', '.join(rig.cameras)}); "
                 "give one per camera or name them NAME=VIDEO")
    return dict(zip(rig.cameras, map(Path, videos)))


def as_views(raw: Dict[str, Tuple[np.ndarray, np.ndarray]], keep: Optional[int], thr: float) -> Dict[str, np.ndarray]:
    """rtmlib's (keypoints (N, K, 2), scores (N, K)) per camera -> (N, K, 3) float64."""
    views = {}
    for name, (keypoints, scores) in raw.items():
        keypoints = np.asarray(keypoints, dtype=np.float64)
        scores = np.asarray(scores, dtype=np.float64)
        if keypoints.size == 0:
            views[name] = np.zeros((0, keep or 17, 3))
            continue
        if keypoints.ndim == 2:  # one person, without the person axis
            keypoints, scores = keypoints[None], scores[None]
        if keep is not None:
            keypoints, scores = keypoints[:, :keep], scores[:, :keep]
        confidence = np.clip(scores, 0.0, 1.0)
        confidence[confidence < thr] = 0.0
        views[name] = np.concatenate([keypoints, confidence[..., None]], axis=-1)
    return views


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("videos", nargs="+", help="one video per camera: VIDEO (rig order) or NAME=VIDEO")
    ap.add_argument("--calibration", required=True, help="any calibration sweeppose reads (Calib.toml, ...)")
    ap.add_argument("--out", required=True, help="poses file: .trc, .jsonl or .csv")
    ap.add_argument("--solution", choices=sorted(SOLUTIONS), default="body", help="rtmlib's model family (default body)")
    ap.add_argument("--mode", default="balanced", choices=["lightweight", "balanced", "performance"], help="rtmlib's mode")
    ap.add_argument("--backend", default="onnxruntime", help="rtmlib's backend: onnxruntime, opencv, openvino")
    ap.add_argument("--device", default="cpu", help="rtmlib's device: cpu, cuda, mps")
    ap.add_argument("--kpt-thr", type=float, default=0.3, help="joints scored below this are missing (default 0.3)")
    ap.add_argument("--model", default="generic", help="sweeppose model: generic | a model file's path")
    ap.add_argument("--track", action="store_true", help="track people over frames (Pipeline.run)")
    ap.add_argument("--smooth", action="store_true", help="One-Euro smoothing of the tracked poses")
    ap.add_argument("--fps", type=float, help="frame rate (default: the first video's)")
    ap.add_argument("--max-frames", type=int, help="stop after this many frames")
    args = ap.parse_args(argv)

    import cv2
    import rtmlib

    rig = sp.Rig.load(args.calibration)
    videos = camera_videos(rig, args.videos)
    captures = {name: cv2.VideoCapture(str(path)) for name, path in videos.items()}
    for name, cap in captures.items():
        if not cap.isOpened():
            sys.exit(f"{videos[name]}: cannot be opened")
    sizes = dict(zip(rig.cameras, rig.image_sizes))
    for name, cap in captures.items():
        size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        if tuple(sizes[name]) != size:
            print(f"warning: {videos[name]} is {size[0]}x{size[1]}, camera {name} was calibrated at "
                  f"{sizes[name][0]}x{sizes[name][1]}", file=sys.stderr)
    fps = args.fps or captures[next(iter(captures))].get(cv2.CAP_PROP_FPS) or 30.0

    class_name, skeleton, keep = SOLUTIONS[args.solution]
    detector = getattr(rtmlib, class_name)(mode=args.mode, backend=args.backend, device=args.device, to_openpose=False)
    pipe = sp.Pipeline(rig, model=args.model, track=args.track, smooth=args.smooth, fps=fps)

    results: List[sp.Frame3d] = []
    kept: List[Dict[str, np.ndarray]] = []  # the 2D detections, for run() when tracking
    start = time.perf_counter()
    frame = 0
    while args.max_frames is None or frame < args.max_frames:
        images = {}
        for name, cap in captures.items():
            ok, image = cap.read()
            if not ok:
                break
            images[name] = image
        if len(images) < len(captures):
            break  # the shortest video ended
        views = as_views({name: detector(image) for name, image in images.items()}, keep, args.kpt_thr)
        if args.track:
            kept.append(views)
        else:
            out = pipe.estimate(views, skeleton=skeleton, frame=frame)
            results.append(out)
            print(f"\rframe {frame}: {len(out)} people", end="", file=sys.stderr)
        frame += 1
    print(file=sys.stderr)
    for cap in captures.values():
        cap.release()
    if args.track:
        results = pipe.run(kept, skeleton=skeleton)  # frames numbered 0, 1, ... by position

    written = sp.write(args.out, results, fps=fps)
    seconds = time.perf_counter() - start
    poses = sum(len(r) for r in results)
    print(f"{frame} frames, {poses} poses in {seconds:.1f} s; wrote {', '.join(map(str, written))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
