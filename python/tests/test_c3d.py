"""C3D export (`sp.write("poses.c3d", ...)`, as `sweeppose infer --out poses.c3d`), read
back with the independent `c3d` package from PyPI: labels, rate, frames, and the points
themselves against the poses the pipeline gave, missing joints flagged invalid."""

import shutil
from pathlib import Path

import numpy as np
import pytest

import sweeppose as sp

from conftest import ROOT

DEMO = ROOT.parent / "shared/data/real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session"

c3d = pytest.importorskip(
    "c3d", reason="the `c3d` package (pip install c3d), the independent reader, is absent"
)

# The reader warns about the absence of analog data, which is what these files hold.
pytestmark = pytest.mark.filterwarnings("ignore:No analog data found in file")

COCO17 = ["nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder",
          "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
          "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle"]


def read_c3d(path):
    """(labels, rate, [(frame number, (N, 5) points)]) through the `c3d` package."""
    with open(path, "rb") as f:
        reader = c3d.Reader(f)
        labels = [s.strip() for s in reader.point_labels]
        frames = [(n, points) for n, points, _analog in reader.read_frames()]
        assert reader.frame_count == len(frames)
        return labels, reader.point_rate, frames


def joint_names(tmp_path, results):
    """The joint names in the writers' order, from the CSV writer's first pose."""
    (csv,) = sp.write(tmp_path / "names.csv", [r for r in results if len(r)][:1])
    rows = [line.split(",") for line in Path(csv).read_text().splitlines()[1:]]
    return [r[3] for r in rows if r[1] == "0"]


def assert_points_are_the_pose(points, pose):
    """`points` (J, 5) from the file against `pose` (J, 4) from the pipeline: the same
    float32 coordinates where the joint was placed, (0, 0, 0) and residual -1 where not."""
    placed = (pose[:, 3] > 0) & np.isfinite(pose[:, :3]).all(axis=1)
    np.testing.assert_array_equal(points[placed, :3], pose[placed, :3].astype(np.float32))
    assert (points[placed, 3] == 0).all(), "a placed joint is valid: residual 0 (computed)"
    assert (points[~placed, 3] == -1).all(), "a missing joint is invalid: residual -1"
    assert (points[~placed, :3] == 0).all()


def assert_all_invalid(points):
    assert (points[:, 3] == -1).all() and (points[:, :3] == 0).all()


def test_untracked_c3d_holds_the_best_pose_of_each_frame(tmp_path, shelf_pipeline, shelf_detections):
    results = shelf_pipeline.run(shelf_detections)
    assert any(len(r) for r in results)
    (path,) = sp.write(tmp_path / "poses.c3d", results, fps=25.0)
    assert Path(path) == tmp_path / "poses.c3d"
    labels, rate, frames = read_c3d(path)
    assert labels == COCO17 == joint_names(tmp_path, results)
    assert rate == 25.0
    assert [n for n, _ in frames] == [r.number + 1 for r in results], "C3D frames are 1-based"
    # The JSON Lines file of the same results gives the same points.
    (jsonl,) = sp.write(tmp_path / "poses.jsonl", results)
    for r, back, (_, points) in zip(results, sp.read_poses(jsonl), frames):
        assert points.shape == (17, 5)
        if len(r) == 0:
            assert_all_invalid(points)
            continue
        # The highest score; of equal ones the last, as the writer takes it.
        best = len(r) - 1 - int(np.argmax(r.scores[::-1]))
        assert_points_are_the_pose(points, r.poses[best])
        np.testing.assert_allclose(points[:, :3][points[:, 3] == 0],
                                   back.poses[best][back.poses[best][:, 3] > 0, :3],
                                   rtol=1e-6, atol=1e-3)


def test_a_joint_with_confidence_zero_is_flagged_not_written_as_zero(tmp_path, shelf_pipeline,
                                                                     shelf_detections):
    results = shelf_pipeline.run(shelf_detections)
    missing = [(i, p, j) for i, r in enumerate(results) for p, pose in enumerate(r.poses)
               for j in range(pose.shape[0]) if pose[j, 3] == 0]
    if not missing:
        # The Shelf fixtures place every joint: take one out through the detections.
        frame = shelf_detections[0]
        views = {c: kp.copy() for c, kp in frame.views.items()}
        for kp in views.values():
            kp[..., 9, 2] = 0.0  # left wrist unseen in every view
        results = [shelf_pipeline.estimate(views, frame=frame.number)]
        assert (results[0].poses[:, 9, 3] == 0).all()
    (path,) = sp.write(tmp_path / "m.c3d", results, per_track=False)
    _, _, frames = read_c3d(path)
    flagged = 0
    for r, (_, points) in zip(results, frames):
        if len(r):
            best = len(r) - 1 - int(np.argmax(r.scores[::-1]))
            assert_points_are_the_pose(points, r.poses[best])
            flagged += int((r.poses[best][:, 3] == 0).sum())
    assert flagged > 0, "no missing joint reached the file"


def test_tracked_results_write_one_c3d_per_track(tmp_path, shelf_rig, shelf_detections):
    pipe = sp.Pipeline(shelf_rig, model="shelf", track=True, track_birth=1)
    results = pipe.run(shelf_detections)
    ids = sorted({t for r in results for t in r.track_ids if t is not None})
    assert len(ids) > 1
    written = sp.write(tmp_path / "p.c3d", results)
    assert [Path(w).name for w in written] == [f"p_track{i}.c3d" for i in ids]
    for track, path in zip(ids, written):
        labels, rate, frames = read_c3d(path)
        assert labels == COCO17 and rate == 30.0
        assert len(frames) == len(results), "every frame, the track's absence included"
        for r, (n, points) in zip(results, frames):
            assert n == r.number + 1
            if track in r.track_ids:
                assert_points_are_the_pose(points, r.poses[r.track_ids.index(track)])
            else:
                assert_all_invalid(points)


@pytest.mark.skipif(not DEMO.is_dir(), reason="skipped: ../shared/data (the Pose2Sim demo) is absent")
def test_the_pose2sim_demo_as_c3d_keeps_its_body25b_points_and_rate(tmp_path):
    session = tmp_path / "S00_Demo_Session"
    shutil.copytree(DEMO, session, ignore=shutil.ignore_patterns("pose-3d", "pose-associated", "*.qca.txt"))
    trial = sp.Pose2SimTrial(session / "S00_P01_MultiParticipants" / "S00_P01_T02_Participants1-2")
    rig = sp.Rig.load(trial.calibration)
    det = sp.read_detections(trial.pose_dir, rig, skeleton=trial.skeleton)
    results = sp.Pipeline(rig, model="generic", track=True).run(det, output_skeleton="input")
    assert results[0].skeleton == "body25b" and results[0].poses.shape[1] == 25
    fps = trial.frame_rate or 30.0
    written = sp.write(tmp_path / "demo.c3d", results, fps=fps)
    ids = sorted({t for r in results for t in r.track_ids if t is not None})
    assert len(written) == len(ids) >= 2, "both participants are tracked"
    names = joint_names(tmp_path, results)
    assert len(names) == 25 and {"left_heel", "neck"} <= set(names), names
    for track, path in zip(ids, written):
        labels, rate, frames = read_c3d(path)
        assert labels == names
        assert rate == np.float32(fps)
        assert [n for n, _ in frames] == [r.number + 1 for r in results]
        for r, (_, points) in zip(results, frames):
            if track in r.track_ids:
                assert_points_are_the_pose(points, r.poses[r.track_ids.index(track)])
            else:
                assert_all_invalid(points)
