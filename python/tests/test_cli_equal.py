"""Python and `sweeppose infer` give the same bytes for the same input."""

import json
from pathlib import Path

import numpy as np
import pytest

import sweeppose as sp
from conftest import OPENPOSE, QUALISYS_CALIB, SHELF_CALIB, SHELF_PRED

GENERIC = "models/generic.safetensors"
SHELF = "models/shelf.safetensors"


def openpose_views(frame):
    """Frame `frame` of the Pose2Sim fixture as numpy arrays, read here with `json` alone:
    camera name -> (N, 25, 3) BODY_25B keypoints (people without keypoints left out)."""
    views = {}
    for folder in sorted(OPENPOSE.iterdir()):
        cam = folder.name.removesuffix("_json")  # cam01_json -> cam01 -> rig name cam_01
        name = f"cam_{cam[3:]}"
        data = json.loads((folder / f"{cam}.{frame:04d}.json").read_text())
        people = [p["pose_keypoints_2d"] for p in data["people"] if p["pose_keypoints_2d"]]
        views[name] = np.asarray(people, dtype=np.float64).reshape(len(people), 25, 3)
    return views


def test_frames_estimated_from_numpy_equal_infer_byte_for_byte(tmp_path, run_cli):
    cli_out = tmp_path / "cli.jsonl"
    run_cli(
        "infer", "--calibration", QUALISYS_CALIB, "--detections", OPENPOSE,
        "--skeleton", "body25b", "--model", GENERIC, "--output-skeleton", "coco17", "--per-frame",
        "--out", cli_out,
    )
    # estimate gives COCO-17 (the contract); infer's default is the input's joint set.
    pipe = sp.Pipeline(sp.Rig.load(QUALISYS_CALIB), model="generic")
    results = [pipe.estimate(openpose_views(f), skeleton="body25b", frame=f) for f in range(3)]
    assert sum(len(r) for r in results) > 0
    py_out = tmp_path / "py.jsonl"
    sp.write(py_out, results)
    assert py_out.read_bytes() == cli_out.read_bytes()


@pytest.mark.parametrize(
    "flags, kwargs",
    [
        (["--model", SHELF, "--per-frame"], dict(model="shelf", track=False)),
        (["--model", SHELF, "--smooth", "--no-smooth-offline"], dict(model="shelf", smooth=True, smooth_offline=False)),
        (["--model", SHELF], dict(model="shelf")),
        (["--model", SHELF, "--no-refine", "--fusion-threshold", "60", "--per-frame"], dict(model="shelf", refine=False, fusion_threshold=60.0, track=False)),
        (["--no-model", "--depth-planes", "48", "--per-frame"], dict(model=None, depth_planes=48, track=False)),
        (["--triangulate", "--per-frame"], dict(model=None, method="triangulation", track=False)),
        (["--model", SHELF, "--per-frame"], dict(options=sp.Options(model="shelf", track=False))),
    ],
    ids=["shelf", "tracked", "infer-defaults", "unrefined", "learning-free", "triangulation", "options"],
)
@pytest.mark.parametrize("ext", ["jsonl", "csv", "trc"])
def test_a_run_writes_what_infer_writes(tmp_path, run_cli, shelf_rig, shelf_detections, flags, kwargs, ext):
    cli_out = tmp_path / f"cli.{ext}"
    run_cli("infer", "--calibration", SHELF_CALIB, "--detections", SHELF_PRED, *flags, "--out", cli_out)
    pipe = sp.Pipeline(shelf_rig, **kwargs)
    py_out = tmp_path / f"py.{ext}"
    written = sp.write(py_out, pipe.run(shelf_detections))
    cli_files = sorted(tmp_path.glob(f"cli*.{ext}"))
    py_files = sorted(Path(w) for w in written)
    assert len(py_files) == len(cli_files) >= 1
    for p, c in zip(py_files, cli_files):
        # TRC names its own file in its header: compare with the names swapped.
        want = c.read_bytes().replace(c.name.encode(), p.name.encode())
        assert p.read_bytes() == want, f"{p.name} differs from {c.name}"
