"""The API of issue 17 on the shipped Shelf rig and the test fixtures."""

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

import sweeppose as sp
from conftest import QUALISYS_CALIB, ROOT, ticks_during

# BODY_25's index of each COCO-17 joint (sweeppose_core::skeleton::COCO17_FROM_BODY25).
BODY25_OF_COCO17 = [0, 16, 15, 18, 17, 5, 2, 6, 3, 7, 4, 12, 9, 13, 10, 14, 11]


def as_body25(coco):
    """COCO-17 keypoints (N, 17, 3) laid out as BODY_25 (N, 25, 3); the other joints missing."""
    out = np.zeros((coco.shape[0], 25, 3), dtype=coco.dtype)
    out[:, BODY25_OF_COCO17] = coco
    return out


def test_rig_load_names_cameras_in_order(shelf_rig):
    assert len(shelf_rig) == 5
    assert shelf_rig.cameras == ["0", "1", "2", "3", "4"]
    assert shelf_rig.format == "voxelpose"
    assert "3" in shelf_rig and "cam01" not in shelf_rig
    assert len(shelf_rig.image_sizes) == 5 and len(shelf_rig.centers) == 5
    # As the stub says: sizes are tuples, centres lists of three floats.
    assert isinstance(shelf_rig.image_sizes[0], tuple) and isinstance(shelf_rig.centers[0], list)
    assert "5 cameras" in repr(shelf_rig)


def test_rig_load_decides_the_format_by_content():
    rig = sp.Rig.load(str(QUALISYS_CALIB))  # a str path too
    assert rig.format == "pose2sim"
    assert rig.cameras == ["cam_01", "cam_02", "cam_03", "cam_04"]
    easymocap = sp.Rig.load(ROOT / "tests" / "data" / "easymocap")
    assert easymocap.format == "opencv-yaml" and len(easymocap) > 1
    assert easymocap.notes, "the estimated image size is a note"


def test_detections_are_frames_of_coco17_arrays(shelf_detections, shelf_rig):
    d = shelf_detections
    assert len(d) == 3 and d.numbers == [0, 1, 2]
    assert d.source_skeleton == "coco17" and d.cameras == shelf_rig.cameras
    frame = d[0]
    assert frame.number == 0 and d[-1].number == 2
    views = frame.views
    assert list(views) == shelf_rig.cameras
    for kp in views.values():
        assert kp.dtype == np.float64 and kp.ndim == 3 and kp.shape[1:] == (17, 3)
    assert sum(len(v) for v in views.values()) == len(frame) > 0
    assert [f.number for f in d] == [0, 1, 2]
    with pytest.raises(IndexError):
        d[3]


def test_estimate_gives_poses_in_world_mm(shelf_pipeline, shelf_detections):
    out = shelf_pipeline.estimate(shelf_detections[0].views, frame=7)
    assert out.number == 7
    assert isinstance(out.poses, np.ndarray) and out.poses.dtype == np.float64
    p = len(out)
    assert p >= 3 and out.poses.shape == (p, 17, 4)
    assert out.track_ids == [None] * p
    assert out.scores.shape == (p,) and np.all((out.scores >= 0) & (out.scores <= 1))
    # Shelf people stand on the floor inside the shelf room: metres, not pixels.
    present = out.poses[..., 3] > 0
    z = out.poses[..., 2][present]
    assert z.min() > -300 and z.max() < 2500
    assert np.all(out.poses[..., 3] >= 0) and np.all(out.poses[..., 3] <= 1)


def test_float32_and_float64_give_the_same_poses(shelf_pipeline, shelf_detections):
    views64 = {c: kp.astype(np.float32).astype(np.float64) for c, kp in shelf_detections[1].views.items()}
    views32 = {c: kp.astype(np.float32) for c, kp in views64.items()}
    a = shelf_pipeline.estimate(views64)
    b = shelf_pipeline.estimate(views32)
    np.testing.assert_array_equal(a.poses, b.poses)


def test_non_contiguous_arrays_are_read_by_their_strides(shelf_pipeline, shelf_detections):
    views = shelf_detections[1].views
    base = shelf_pipeline.estimate(views).poses
    fortran = {c: np.asfortranarray(kp) for c, kp in views.items()}
    np.testing.assert_array_equal(shelf_pipeline.estimate(fortran).poses, base)
    strided = {}
    for c, kp in views.items():
        wide = np.full(kp.shape[:2] + (5,), -1.0)
        wide[..., :3] = kp
        strided[c] = wide[..., :3]  # a view with a stride of 5 values
        assert not strided[c].flags.c_contiguous or kp.shape[0] == 0
    np.testing.assert_array_equal(shelf_pipeline.estimate(strided).poses, base)


def test_cameras_left_out_see_nobody(shelf_pipeline, shelf_detections):
    views = shelf_detections[0].views
    empty = {c: np.zeros((0, 17, 3)) for c in views}
    partial = {c: views[c] for c in ["0", "1"]}
    with_empty = {**empty, "0": views["0"], "1": views["1"]}
    np.testing.assert_array_equal(
        shelf_pipeline.estimate(partial).poses, shelf_pipeline.estimate(with_empty).poses
    )
    assert len(shelf_pipeline.estimate({})) == 0


def test_body25_keypoints_convert_to_coco17(shelf_pipeline, shelf_detections):
    views = shelf_detections[2].views
    body25 = {c: as_body25(kp) for c, kp in views.items()}
    a = shelf_pipeline.estimate(views, skeleton="coco17")
    b = shelf_pipeline.estimate(body25, skeleton="body25")
    np.testing.assert_array_equal(a.poses, b.poses)


def test_run_is_estimate_frame_by_frame(shelf_pipeline, shelf_detections):
    results = shelf_pipeline.run(shelf_detections)
    assert [r.number for r in results] == [0, 1, 2]
    for frame, r in zip(shelf_detections, results):
        np.testing.assert_array_equal(shelf_pipeline.estimate(frame.views, frame=frame.number).poses, r.poses)
    # estimate takes a Frame too, keeping its number unless told.
    np.testing.assert_array_equal(shelf_pipeline.estimate(shelf_detections[1]).poses, results[1].poses)
    assert shelf_pipeline.estimate(shelf_detections[1]).number == 1
    assert shelf_pipeline.estimate(shelf_detections[1], frame=9).number == 9
    assert shelf_pipeline.estimate(shelf_detections[1].views).number == 0
    # Frames and dicts go in too (dicts are numbered by position).
    as_frames = shelf_pipeline.run(list(shelf_detections))
    as_dicts = shelf_pipeline.run([f.views for f in shelf_detections])
    for r, f, d in zip(results, as_frames, as_dicts):
        np.testing.assert_array_equal(r.poses, f.poses)
        np.testing.assert_array_equal(r.poses, d.poses)
    assert [d.number for d in as_dicts] == [0, 1, 2]


def test_tracking_gives_ids_from_the_first_frame_in_a_run(shelf_rig, shelf_detections):
    pipe = sp.Pipeline(shelf_rig, model="shelf", track=True, smooth=True)
    assert pipe.tracking
    results = pipe.run(shelf_detections)
    # A track is born after 2 frames; a run then labels its first frame too.
    assert results[0].track_ids and all(isinstance(t, int) for t in results[0].track_ids)
    later = [t for r in results[1:] for t in r.track_ids if t is not None]
    assert later and all(isinstance(t, int) for t in later)
    assert set(results[0].track_ids) <= set(later)
    first = pipe.stream().push(shelf_detections[0].views)
    assert all(t is None for t in first.track_ids), "a stream cannot go back"


def test_offline_smoothing_moves_tracked_joints_only_and_is_refused_by_a_stream(
    shelf_rig, shelf_detections
):
    plain = sp.Pipeline(shelf_rig, model="shelf", track_birth=1, smooth_offline=False)
    smoothed = sp.Pipeline(
        shelf_rig, model="shelf", track=True, track_birth=1, smooth_offline=True, limb_lengths=True
    )
    a, b = plain.run(shelf_detections), smoothed.run(shelf_detections)
    assert [r.track_ids for r in a] == [r.track_ids for r in b], "the same tracks"
    placed = [r.poses[..., 3] > 0 for r in a]
    assert [p.tolist() for p in placed] == [(r.poses[..., 3] > 0).tolist() for r in b]
    moved = max(np.abs(x.poses[..., :3] - y.poses[..., :3]).max() for x, y in zip(a, b))
    assert 0 < moved < 200, moved
    with pytest.raises(sp.Error, match="stream"):
        smoothed.stream()
    with pytest.raises(sp.Error, match="^smooth_offline: needs track"):
        sp.Pipeline(shelf_rig, model="shelf", track=False, smooth_offline=True)
    with pytest.raises(sp.Error, match="^limb_lengths: needs offline smoothing"):
        sp.Pipeline(shelf_rig, model="shelf", smooth_offline=False, limb_lengths=True)
    # The default smooths offline for run; a stream leaves it out rather than refuse.
    default = sp.Pipeline(shelf_rig, model="shelf", track_birth=1)
    for x, y in zip(default.run(shelf_detections), b):
        assert x.track_ids == y.track_ids
    assert len(default.stream().push(shelf_detections[0].views)) > 0


def test_joint_views_find_everyone_with_less_work(shelf_rig, shelf_detections):
    full = sp.Pipeline(shelf_rig, model="shelf").run(shelf_detections)
    fewer = sp.Pipeline(shelf_rig, model="shelf", joint_views=2).run(shelf_detections)
    # The same people: every pose of the faster run lies near one of the full run's.
    for a, b in zip(full, fewer):
        assert len(b) > 0
        for pose in b.poses:
            placed = (pose[:, 3] > 0)[None, :] & (a.poses[:, :, 3] > 0)
            d = np.linalg.norm(a.poses[:, :, :3] - pose[None, :, :3], axis=2)
            mean = (d * placed).sum(axis=1) / np.maximum(placed.sum(axis=1), 1)
            assert mean.min() < 300, mean.min()
    assert any(
        a.poses.shape != b.poses.shape or not np.array_equal(a.poses, b.poses)
        for a, b in zip(full, fewer)
    )
    with pytest.raises(sp.Error, match="joint_views"):
        sp.Pipeline(shelf_rig, model="shelf", joint_views=0)


def test_seed_cameras_find_everyone_and_are_the_clis(shelf_rig, shelf_detections):
    full = sp.Pipeline(shelf_rig, model="shelf").run(shelf_detections)
    seeded = sp.Pipeline(shelf_rig, model="shelf", target_views=2)
    assert seeded.options["target_views"] == 2
    # The same people: each pose near one of the full run's, and nearly all of them
    # (on 5 cameras, 2 seeds miss the odd person the other 3 see alone).
    runs = list(zip(full, seeded.run(shelf_detections)))
    assert sum(len(b) for _, b in runs) >= 0.9 * sum(len(a) for a, _ in runs)
    for a, b in runs:
        assert len(b) > 0
        for pose in b.poses:
            placed = (pose[:, 3] > 0)[None, :] & (a.poses[:, :, 3] > 0)
            d = np.linalg.norm(a.poses[:, :, :3] - pose[None, :, :3], axis=2)
            mean = (d * placed).sum(axis=1) / np.maximum(placed.sum(axis=1), 1)
            assert mean.min() < 100, mean.min()
    with pytest.raises(sp.Error, match="target_views"):
        sp.Pipeline(shelf_rig, model="shelf", target_views=0)


def test_fast_swaps_in_the_models_fast_variant(shelf_rig, shelf_detections):
    fast = sp.Pipeline(shelf_rig, model="shelf", fast=True)
    assert fast.model == "shelf-fast"
    assert fast.config["relative_planes"] == 32
    by_path = sp.Pipeline(shelf_rig, model=ROOT / "models" / "shelf.safetensors", fast=True)
    assert by_path.model.endswith("shelf-fast.safetensors")
    views = shelf_detections[0].views
    np.testing.assert_array_equal(fast.estimate(views).poses, by_path.estimate(views).poses)
    with pytest.raises(sp.Error, match="^fast: the learning-free method does not use it"):
        sp.Pipeline(shelf_rig, model=None, fast=True)


def test_run_releases_the_gil(shelf_pipeline, shelf_detections):
    frames = list(shelf_detections) * 8
    during, seconds = ticks_during(lambda: shelf_pipeline.run(frames))
    # Holding the GIL, run would let the counter thread tick at most once or twice; with
    # it released, the thread ticks about once per ms (less on a loaded machine).
    assert during >= max(5, 0.02 * seconds * 1000), (during, seconds)


def test_models_by_name_path_and_learning_free(shelf_rig, shelf_detections):
    views = shelf_detections[0].views
    by_name = sp.Pipeline(shelf_rig, model="shelf")
    by_path = sp.Pipeline(shelf_rig, model=ROOT / "models" / "shelf.safetensors")
    np.testing.assert_array_equal(by_name.estimate(views).poses, by_path.estimate(views).poses)
    generic = sp.Pipeline(shelf_rig)
    assert generic.model == "generic" and generic.method == "sweep"
    assert sp.Pipeline(shelf_rig, model="campus").model == "campus"
    free = sp.Pipeline(shelf_rig, model=None, depth_planes=32, sigmas=(12.0, 6.0))
    assert free.method == "learning-free" and free.model is None
    assert free.config["depth_planes"] == 32 and free.config["pose_sigma"] == 12.0
    assert len(free.estimate(views)) > 0
    tri = sp.Pipeline(shelf_rig, method="triangulation")
    assert tri.method == "triangulation" and tri.config is None
    assert len(tri.estimate(views)) > 0


def test_options_reach_the_pipeline(shelf_rig):
    pipe = sp.Pipeline(
        shelf_rig, model="shelf", refine=True, fusion_threshold=50.0, min_views=3,
        depth_range=(1000.0, 9000.0), kernel="portable",
    )
    c = pipe.config
    assert c["refine"] is True and c["fusion_threshold"] == 50.0 and c["min_views"] == 3
    assert c["depth_range"] == (1000.0, 9000.0)
    assert pipe.kernel == "portable" and "portable" in sp.kernels()
    assert pipe.rig.cameras == shelf_rig.cameras and pipe.cameras == shelf_rig.cameras


def test_the_int8_kernel_places_joints_near_fp32(shelf_rig, shelf_detections):
    if "avx2int8" not in sp.kernels():
        pytest.skip("this CPU has no AVX2, so no avx2int8 kernel")
    views = shelf_detections[1].views
    fp32 = sp.Pipeline(shelf_rig, model="shelf", kernel="avx2").estimate(views)
    int8 = sp.Pipeline(shelf_rig, model="shelf", kernel="avx2int8").estimate(views)
    assert len(int8) == len(fp32) > 0
    # Per-view joints move 0.07 mm on average over the Shelf test set
    # (docs/performance.md); this frame's fused joints measured 0.15 mm on
    # average and 2.0 mm at most.
    moves = np.linalg.norm(int8.poses[..., :3] - fp32.poses[..., :3], axis=-1)
    assert moves.mean() < 0.3 and moves.max() < 5.0, (moves.mean(), moves.max())


def test_write_by_extension_and_read_back(tmp_path, shelf_pipeline, shelf_detections):
    results = shelf_pipeline.run(shelf_detections)
    (jsonl,) = sp.write(tmp_path / "p.jsonl", results)
    back = sp.read_poses(jsonl)
    assert [b.number for b in back] == [0, 1, 2]
    for r, b in zip(results, back):
        np.testing.assert_allclose(b.poses, r.poses, rtol=0, atol=1e-3)
    (csv,) = sp.write(str(tmp_path / "p.csv"), results)
    lines = Path(csv).read_text().splitlines()
    assert len(lines) == 1 + 17 * sum(len(r) for r in results)
    (trc,) = sp.write(tmp_path / "p.trc", results, fps=25.0, trc_units="m")
    text = Path(trc).read_text()
    assert "DataRate" in text and "\tm\t" in text
    (one,) = sp.write(tmp_path / "one.jsonl", results[0])
    assert len(Path(one).read_text().splitlines()) == 1


def test_tracked_results_write_one_trc_per_track(tmp_path, shelf_rig, shelf_detections):
    pipe = sp.Pipeline(shelf_rig, model="shelf", track=True, track_birth=1)
    results = pipe.run(shelf_detections)
    ids = {t for r in results for t in r.track_ids if t is not None}
    written = sp.write(tmp_path / "p.trc", results)
    assert len(written) == len(ids) > 1
    assert all(Path(w).is_file() for w in written)
    assert len(sp.write(tmp_path / "q.trc", results, per_track=False)) == 1


def test_the_defaults_are_the_librarys_and_a_run_is_tracked_and_smoothed(shelf_rig, shelf_detections):
    defaults = sp.Options().to_dict()
    pipe = sp.Pipeline(shelf_rig)
    # Python writes no default of its own: a pipeline made with no option holds the
    # library's Options::default(), every field of it.
    assert pipe.options == defaults
    assert sp.Pipeline(shelf_rig, options=sp.Options()).options == defaults
    assert defaults["track"] is True and defaults["smooth_offline"] is None
    assert pipe.tracking and pipe.method == "sweep" and pipe.model == "generic"
    # Every value `method` returns, the constructor takes.
    for method in ["sweep", "learning-free", "triangulation"]:
        assert sp.Pipeline(shelf_rig, method=method).method == method
    results = pipe.run(shelf_detections)
    assert all(t is not None for r in results for t in r.track_ids), "a run labels every frame"
    per_frame = sp.Pipeline(shelf_rig, track=False).run(shelf_detections)
    assert any(not np.array_equal(a.poses, b.poses) for a, b in zip(results, per_frame)), "smoothed"
    # Options and keywords are one: a keyword on top of options changes its field alone.
    opts = sp.Options(fusion_threshold=60.0, track=False)
    both = sp.Pipeline(shelf_rig, options=opts, refine=False).options
    assert both == {**defaults, "fusion_threshold": 60.0, "track": False, "refine": False}
    assert opts.replace(track=True).to_dict()["track"] is True
    assert repr(opts) == "Options(fusion_threshold=60.0, track=false)"


def test_module_constants():
    assert sp.MODELS[:3] == ["generic", "shelf", "campus"]
    assert all(m.endswith("-fast") and m[:-5] in sp.MODELS for m in sp.MODELS[3:])
    assert "body25" in sp.SKELETONS and "tum14" not in sp.SKELETONS
    assert sp.__version__.count(".") == 2


# -- documentation and stubs --------------------------------------------------

PUBLIC_CLASSES = [sp.Rig, sp.Options, sp.Pipeline, sp.Frame, sp.Detections, sp.Frame3d, sp.Stream, sp.Pose2SimTrial]


def public_members(cls):
    return [n for n in vars(cls) if not n.startswith("_")]


def test_every_public_name_has_a_docstring():
    for name in sp.__all__:
        obj = getattr(sp, name)
        if isinstance(obj, (list, str)):
            continue
        assert (obj.__doc__ or "").strip(), name
    for cls in PUBLIC_CLASSES:
        assert cls.__module__ == "sweeppose", cls
        for member in public_members(cls):
            assert (getattr(cls, member).__doc__ or "").strip(), f"{cls.__name__}.{member}"
    assert "model='generic'" in str(inspect.signature(sp.Pipeline))


def test_the_stubs_cover_every_public_name():
    pkg = Path(sp.__file__).parent
    assert (pkg / "py.typed").is_file()
    tree = ast.parse((pkg / "_sweeppose.pyi").read_text())
    top = {}
    for node in tree.body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            top[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            top[node.target.id] = node
    for name in sp.__all__:
        assert name in top, f"{name} missing from _sweeppose.pyi"
    for cls in PUBLIC_CLASSES:
        stub = {n.name for n in top[cls.__name__].body if isinstance(n, ast.FunctionDef)}
        for member in public_members(cls):
            assert member in stub, f"{cls.__name__}.{member} missing from _sweeppose.pyi"


def test_the_stubs_list_every_option_and_no_other():
    tree = ast.parse((Path(sp.__file__).parent / "_sweeppose.pyi").read_text())
    typed = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef) and n.name.startswith("_")}
    fields = lambda cls: [a.target.id for a in typed[cls].body if isinstance(a, ast.AnnAssign)]
    keywords = fields("_PipelineOptions")
    # The library's options, read from the library: the stub restates names, not defaults.
    assert sorted(keywords + fields("_Options")) == sorted(sp.Options().to_dict())
    assert "model" not in keywords, "Pipeline takes the model as its second argument"
