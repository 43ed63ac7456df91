"""Pipeline.stream(): frames pushed one at a time give what Pipeline.run gives for the
sequence (poses, scores, track ids), and what `sweeppose stream` writes."""

import ast
import json
import re
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import sweeppose as sp
from conftest import QUALISYS_CALIB, ROOT, SHELF_CALIB, ticks_during

SHELF = "models/shelf.safetensors"


@pytest.fixture(scope="module")
def views(shelf_detections):
    """The Shelf fixture's 3 frames as dicts, three times over: 9 frames for the tracker,
    numbered 0..8 by position (run) and by the stream's counter alike."""
    return [f.views for f in shelf_detections] * 3


def assert_same_frames(got, want, before_birth=0):
    """`got` (a stream's) is `want` (a run's), but for the track ids of the first
    `before_birth` frames: the stream cannot label a track's sightings before its birth,
    the run can."""
    assert len(got) == len(want)
    for i, (g, w) in enumerate(zip(got, want)):
        assert g.number == w.number
        np.testing.assert_array_equal(g.poses, w.poses)
        np.testing.assert_array_equal(g.scores, w.scores)
        if i < before_birth:
            assert all(t is None for t in g.track_ids), f"frame {w.number} is tentative"
            assert all(t is not None for t in w.track_ids), f"frame {w.number} is labelled"
        else:
            assert g.track_ids == w.track_ids, f"frame {w.number}"


@pytest.mark.parametrize(
    "options",
    [
        dict(),
        dict(smooth=True),
        dict(track_birth=1, track_max_gap=2),
        dict(track=False),
    ],
    ids=["tracked", "smoothed", "born-at-once", "untracked"],
)
def test_pushing_frames_one_by_one_gives_what_run_gives(shelf_rig, views, options):
    # A stream runs the causal stages of the pipeline (by default the same
    # pipeline that smooths each track offline in a run): a run without the
    # offline smoothing, frame by frame.
    stream = sp.Pipeline(shelf_rig, model="shelf", **options).stream()
    pipe = sp.Pipeline(shelf_rig, model="shelf", smooth_offline=False, **options)
    want = pipe.run(views)
    got = [stream.push(v) for v in views]
    tracked = options.get("track", True)
    birth = options.get("track_birth", 2) if tracked else 1
    assert_same_frames(got, want, before_birth=birth - 1)
    assert stream.frames_pushed == len(views) and stream.next_frame == len(views)
    ids = {t for r in got for t in r.track_ids if t is not None}
    if tracked:
        assert len(ids) >= 3, "the Shelf people are tracked"
        assert all(r.track_ids[0] is not None for r in got[2:])
    else:
        assert not ids


def test_frames_of_detections_keep_their_numbers(shelf_rig, shelf_detections):
    pipe = sp.Pipeline(shelf_rig, model="shelf", track_birth=1, smooth_offline=False)
    want = pipe.run(shelf_detections)
    stream = pipe.stream()
    got = [stream.push(f) for f in shelf_detections]
    assert_same_frames(got, want)
    assert [g.number for g in got] == shelf_detections.numbers


def test_frame_numbers_count_on_from_the_frame_before(shelf_pipeline, views):
    stream = shelf_pipeline.stream()
    assert stream.frames_pushed == 0 and stream.next_frame == 0
    assert [stream.push(v).number for v in views[:3]] == [0, 1, 2]
    assert stream.push(views[0], frame=10).number == 10
    assert stream.next_frame == 11 and stream.push(views[1]).number == 11
    assert stream.frames_pushed == 5
    # Errors name the frame number the frame would have had.
    with pytest.raises(sp.Error, match=r'^frame 12: camera "nope"'):
        stream.push({"nope": views[0]["0"]})
    with pytest.raises(sp.Error, match=r'^frame 3: camera "nope"'):
        stream.push({"nope": views[0]["0"]}, frame=3)


def test_a_frame_keeps_its_number_and_frame_overrides_it(shelf_pipeline, shelf_detections):
    stream = shelf_pipeline.stream()
    assert stream.push(shelf_detections[2]).number == 2
    assert stream.next_frame == 3
    assert stream.push(shelf_detections[0], frame=7).number == 7
    assert stream.push(shelf_detections[1].views).number == 8


def test_streams_of_one_pipeline_are_independent(shelf_rig, views):
    pipe = sp.Pipeline(shelf_rig, model="shelf", track_birth=1, smooth_offline=False)
    a, b = pipe.stream(), pipe.stream()
    first = [a.push(v) for v in views[:4]]
    # b starts with no tracks, however far a has gone, and a goes on unchanged.
    assert_same_frames([b.push(v) for v in views[:4]], first)
    assert_same_frames([a.push(v) for v in views[4:]], pipe.run(views)[4:])
    assert a.frames_pushed == len(views) and b.frames_pushed == 4
    assert a.pipeline is pipe


def test_a_refused_frame_is_not_counted_and_leaves_the_tracks(shelf_rig, views):
    pipe = sp.Pipeline(shelf_rig, model="shelf", track_birth=1, smooth_offline=False)
    want = pipe.run(views)
    stream = pipe.stream()
    got = []
    for i, v in enumerate(views):
        if i == 3:
            with pytest.raises(sp.Error, match=r'camera "nope" is not in the rig'):
                stream.push({**v, "nope": v["0"]})
            with pytest.raises(sp.Error, match=r'camera "1": keypoints have shape \[2, 17\]'):
                stream.push({"1": np.zeros((2, 17))})
            with pytest.raises(sp.Error, match="dtype int64"):
                stream.push({"1": np.zeros((1, 17, 3), dtype=np.int64)})
            with pytest.raises(sp.Error, match="not finite"):
                stream.push({"1": np.full((1, 17, 3), np.nan)})
            with pytest.raises(sp.Error, match="unknown skeleton"):
                stream.push(v, skeleton="body99")
            with pytest.raises(TypeError, match="views: a dict"):
                stream.push([v["0"]])
            assert stream.frames_pushed == 3 and stream.next_frame == 3
        got.append(stream.push(v))
    assert_same_frames(got, want)


def test_a_frame_of_another_rig_is_refused(shelf_detections):
    pipe = sp.Pipeline(sp.Rig.load(QUALISYS_CALIB), model="generic")
    with pytest.raises(sp.Error, match="read for a rig of cameras"):
        pipe.stream().push(shelf_detections[0])


def test_a_stream_can_be_pushed_from_another_thread(shelf_rig, views):
    pipe = sp.Pipeline(shelf_rig, model="shelf", smooth_offline=False)
    stream = pipe.stream()
    got = []
    worker = threading.Thread(target=lambda: got.extend(stream.push(v) for v in views))
    worker.start()
    worker.join()
    # Born after 2 frames: the run labels frame 0, the stream cannot.
    assert_same_frames(got, pipe.run(views), before_birth=1)


def test_push_releases_the_gil(shelf_pipeline, views):
    stream = shelf_pipeline.stream()
    pushes = views * 2

    def push_all():
        for v in pushes:
            stream.push(v)

    during, seconds = ticks_during(push_all)
    # As for run (test_api): holding the GIL through each push, the counter could tick
    # only between pushes, about once per push; released, about once per ms.
    assert during >= max(2 * len(pushes) + 5, 0.02 * seconds * 1000), (during, seconds)


def test_stream_is_documented_and_stubbed(shelf_pipeline):
    stream = shelf_pipeline.stream()
    assert isinstance(stream, sp.Stream) and sp.Stream.__module__ == "sweeppose"
    assert "Stream" in sp.__all__
    members = [n for n in vars(sp.Stream) if not n.startswith("_")]
    assert set(members) >= {"push", "frames_pushed", "next_frame", "pipeline"}
    for name in members:
        assert (getattr(sp.Stream, name).__doc__ or "").strip(), name
    assert "Pipeline.run" in sp.Stream.__doc__ and "track" in sp.Pipeline.stream.__doc__
    tree = ast.parse((Path(sp.__file__).parent / "_sweeppose.pyi").read_text())
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    stub = {n.name for n in classes["Stream"].body if isinstance(n, ast.FunctionDef)}
    assert set(members) <= stub
    assert "stream" in {n.name for n in classes["Pipeline"].body if isinstance(n, ast.FunctionDef)}
    with pytest.raises(TypeError):
        sp.Stream()  # made by Pipeline.stream() only
    stream.push({})
    assert repr(stream) == f"Stream({shelf_pipeline!r}, frames_pushed=1, next_frame=1)"


def detections_jsonl(views):
    """Frames of views as the detection JSON Lines `sweeppose stream` reads: every float
    written by repr, so that it reads back to the same bits."""
    lines = []
    for number, v in enumerate(views):
        line = {
            "frame": number,
            "views": {c: [{"keypoints": kp.tolist()} for kp in poses] for c, poses in v.items()},
        }
        lines.append(json.dumps(line))
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    "flags, options",
    [
        ([], dict()),
        (["--track"], dict(track=True)),
        (["--track", "--smooth", "--track-birth", "1"], dict(track=True, smooth=True, track_birth=1)),
    ],
    ids=["defaults", "tracked", "smoothed"],
)
def test_the_stream_writes_what_sweeppose_stream_writes(tmp_path, cli, shelf_rig, views, flags, options):
    proc = subprocess.run(
        [str(cli), "--quiet", "stream", "--calibration", str(SHELF_CALIB), "--model", SHELF, *flags],
        cwd=ROOT, input=detections_jsonl(views), capture_output=True, text=True,
    )
    assert proc.returncode == 0 and not proc.stderr, proc.stderr
    stream = sp.Pipeline(shelf_rig, model="shelf", **options).stream()
    out = tmp_path / "py.jsonl"
    sp.write(out, [stream.push(v) for v in views])
    cli_lines = proc.stdout.splitlines()
    assert len(cli_lines) == len(views)
    assert any(re.search(r'"track_id": ?\d', line) for line in cli_lines), "the CLI tracked"
    for number, (p, c) in enumerate(zip(out.read_text().splitlines(), cli_lines)):
        assert p == c, f"frame {number}"


def test_a_view_over_the_pose_bound_sweeps_its_most_confident_and_says_so(shelf_rig, views):
    # Frame 0 with its most crowded view holding two weak copies beside its people:
    # bound at that view's count, the copies are left out, and the frame is the frame
    # without them.
    frame = {c: np.asarray(p, dtype=np.float64) for c, p in views[0].items()}
    cam = max(frame, key=lambda c: len(frame[c]))
    people = frame[cam]
    weak = people[:2].copy()
    weak[:, :, :2] += 7.0
    weak[:, :, 2] *= 0.01
    crowded = dict(frame, **{cam: np.concatenate([weak, people])})
    bound = len(people)
    stream = sp.Pipeline(shelf_rig, model="shelf").stream(max_poses_per_view=bound)
    got = stream.push(crowded)
    assert stream.dropped == {"fast_model": False, "poses": {cam: 2}, "planned_ms": None}
    want = sp.Pipeline(shelf_rig, model="shelf").stream().push(frame)
    np.testing.assert_array_equal(got.poses, want.poses)
    stream.push(frame)
    assert stream.dropped == {"fast_model": False, "poses": {}, "planned_ms": None}
    with pytest.raises(sp.Error, match="max_poses_per_view"):
        sp.Pipeline(shelf_rig, model="shelf").stream(max_poses_per_view=0)
    with pytest.raises(sp.Error, match="max_latency_ms"):
        sp.Pipeline(shelf_rig, model="shelf").stream(max_latency_ms=-1.0)


def test_a_latency_budget_says_what_each_line_left_out_as_the_cli_does(cli, shelf_rig, views):
    # A budget no frame can meet: every frame runs on the fast model with one pose a
    # view, in Python and in `sweeppose stream` alike.
    proc = subprocess.run(
        [str(cli), "stream", "--calibration", str(SHELF_CALIB), "--model", SHELF,
         "--max-latency-ms", "0.001"],
        cwd=ROOT, input=detections_jsonl(views), capture_output=True, text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert "not run whole" in proc.stderr and f"{len(views)} frames not run whole" in proc.stderr
    stream = sp.Pipeline(shelf_rig, model="shelf").stream(max_latency_ms=0.001)
    for number, (v, line) in enumerate(zip(views, proc.stdout.splitlines())):
        out = stream.push(v)
        cli_line = json.loads(line)
        dropped = dict(stream.dropped)
        assert dropped.pop("planned_ms") > 0 and cli_line["dropped"].pop("planned_ms") > 0
        assert cli_line["dropped"] == dropped and dropped["fast_model"], f"frame {number}"
        assert all(n == len(v[c]) - 1 for c, n in dropped["poses"].items()), dropped
        cli_poses = np.array([p["keypoints"] for p in cli_line["poses"]]).reshape(-1, 17, 4)
        np.testing.assert_allclose(cli_poses, out.poses, rtol=0, atol=1e-9)
