"""Rigs from and to arrays (OpenCV's x_cam = R X + t, mm), and Rig.save in every format."""

import json

import numpy as np
import pytest

import sweeppose as sp
from conftest import QUALISYS_CALIB, SHELF_CALIB


def rotation(rvec):
    """Rodrigues vector -> rotation matrix (numpy only: no cv2 in the test venv)."""
    rvec = np.asarray(rvec, dtype=float)
    angle = np.linalg.norm(rvec)
    if angle == 0:
        return np.eye(3)
    k = rvec / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def arrays(fisheye=False):
    """Three cameras round a scene at the origin; lenses with and without k3, one skewed."""
    names = ["left", "right", "top"]
    K = np.array(
        [
            [[1402.5, 0.0, 955.125], [0.0, 1398.25, 541.0625], [0.0, 0.0, 1.0]],
            [[1100.0, 0.0, 640.5], [0.0, 1101.0, 360.25], [0.0, 0.0, 1.0]],
            [[900.0, 0.0, 512.0], [0.0, 900.0, 384.0], [0.0, 0.0, 1.0]],
        ]
    )
    dist = np.array(
        [
            [-0.28, 0.17, -2e-4, 2.5e-5, -0.037],
            [0.05, -0.01, 1e-5, -3e-6, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
        ]
    )
    R = np.stack([rotation(v) for v in ([1.7, 0.3, -0.2], [2.9, -0.8, 0.4], [3.1, 0.0, 0.05])])
    t = np.array([[120.5, 140.25, 5865.0], [-300.0, 80.0, 4200.5], [0.0, 10.0, 3500.0]])
    image_size = np.array([[1920, 1080], [1280, 720], [1024, 768]])
    flags = [False, False, False]
    if fisheye:
        dist[2] = [0.01, -0.002, 3e-4, -1e-5, 0.0]
        flags[2] = True
    return dict(names=names, K=K, dist=dist, R=R, t=t, image_size=image_size, fisheye=flags)


def assert_same_arrays(got, want):
    assert got["names"] == list(want["names"])
    assert got["fisheye"] == list(want["fisheye"])
    np.testing.assert_array_equal(got["image_size"], want["image_size"])
    for key in ("K", "dist", "R"):
        np.testing.assert_allclose(got[key], want[key], rtol=1e-9, atol=1e-12, err_msg=key)
    np.testing.assert_allclose(got["t"], want["t"], rtol=1e-9, atol=1e-9, err_msg="t")


def test_from_arrays_gives_the_arrays_back():
    a = arrays()
    rig = sp.Rig.from_arrays(**a)
    assert rig.cameras == a["names"] and len(rig) == 3 and "top" in rig
    assert rig.format is None and rig.notes == []
    assert "from arrays" in repr(rig)
    assert rig.image_sizes == [(1920, 1080), (1280, 720), (1024, 768)]
    assert rig.K.shape == (3, 3, 3) and rig.K.dtype == np.float64
    assert rig.dist.shape == (3, 5) and rig.R.shape == (3, 3, 3) and rig.t.shape == (3, 3)
    np.testing.assert_array_equal(rig.K, a["K"])
    np.testing.assert_array_equal(rig.dist, a["dist"])
    np.testing.assert_array_equal(rig.R, a["R"])
    out = rig.to_arrays()
    assert sorted(out) == sorted(a)
    assert out["image_size"].dtype == np.int64
    assert_same_arrays(out, a)
    # The centres are C = -R^T t.
    want = [-(r.T @ t) for r, t in zip(a["R"], a["t"])]
    np.testing.assert_allclose(rig.centers, want, rtol=1e-12)
    # Plain lists do as well as arrays.
    listed = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in a.items()}
    assert_same_arrays(sp.Rig.from_arrays(**listed).to_arrays(), a)


@pytest.mark.parametrize(
    "name, fmt",
    [
        ("Calib.toml", "pose2sim"),
        ("calibration.json", "voxelpose"),
        ("easymocap", "opencv-yaml"),
        ("yml/any_name.yml", "opencv-yaml"),
        ("pair/intri.yml", "opencv-yaml"),
    ],
)
def test_save_then_load_gives_the_same_arrays(tmp_path, name, fmt):
    a = arrays()
    path = tmp_path / name
    path.parent.mkdir(exist_ok=True)
    assert sp.Rig.from_arrays(**a).save(path) == fmt
    # intri.yml names the pair in its folder (read back from either); any
    # other .yml name is one file with both key sets, read back from itself.
    back = sp.Rig.load(path)
    if name.endswith("intri.yml"):
        assert (path.parent / "extri.yml").is_file()
    assert back.format == fmt and back.notes == []
    assert_same_arrays(back.to_arrays(), a)


def test_a_loaded_rig_round_trips_through_arrays_and_every_format(tmp_path):
    shelf = sp.Rig.load(SHELF_CALIB)
    a = shelf.to_arrays()
    assert_same_arrays(sp.Rig.from_arrays(**a).to_arrays(), a)
    for name in ("shelf.toml", "shelf.json", "shelf_yaml"):
        shelf.save(tmp_path / name)
        assert_same_arrays(sp.Rig.load(tmp_path / name).to_arrays(), a)
    qualisys = sp.Rig.load(QUALISYS_CALIB)
    qualisys.save(tmp_path / "q.toml")
    assert_same_arrays(sp.Rig.load(tmp_path / "q.toml").to_arrays(), qualisys.to_arrays())


def test_fisheye_is_saved_as_pose2sim_only(tmp_path):
    a = arrays(fisheye=True)
    rig = sp.Rig.from_arrays(**a)
    assert rig.fisheye == [False, False, True]
    np.testing.assert_array_equal(rig.dist[2], a["dist"][2])
    rig.save(tmp_path / "fish.toml")
    assert "fisheye = true" in (tmp_path / "fish.toml").read_text()
    assert_same_arrays(sp.Rig.load(tmp_path / "fish.toml").to_arrays(), a)
    for name in ("fish.json", "fish_yaml"):
        with pytest.raises(sp.Error, match='camera "top".*fisheye') as e:
            rig.save(tmp_path / name)
        assert str(tmp_path / name) in str(e.value)
        assert not (tmp_path / name).exists(), "nothing is written when a camera is refused"
    # A fisheye row of four, in a list of rows of different lengths.
    rows = [list(a["dist"][0]), list(a["dist"][1][:4]), list(a["dist"][2][:4])]
    assert_same_arrays(sp.Rig.from_arrays(**{**a, "dist": rows}).to_arrays(), a)


def test_save_format_and_file_errors(tmp_path):
    rig = sp.Rig.from_arrays(**arrays())
    assert rig.save(tmp_path / "calib.txt", format="toml") == "pose2sim"
    assert sp.Rig.load(tmp_path / "calib.txt").format == "pose2sim"
    with pytest.raises(sp.Error, match="names no calibration format"):
        rig.save(tmp_path / "calib.txt")
    with pytest.raises(sp.Error, match="unknown calibration format"):
        rig.save(tmp_path / "x.toml", format="nope")
    with pytest.raises(sp.Error, match="Panoptic"):
        rig.save(tmp_path / "x.json", format="panoptic")
    skewed = arrays()
    skewed["K"][1, 0, 1] = 0.5
    with pytest.raises(sp.Error, match='camera "right".*skew'):
        sp.Rig.from_arrays(**skewed).save(tmp_path / "skew.json")
    sp.Rig.from_arrays(**skewed).save(tmp_path / "skew.toml")
    assert sp.Rig.load(tmp_path / "skew.toml").K[1, 0, 1] == 0.5
    missing = tmp_path / "no" / "such" / "dir" / "calib.toml"
    with pytest.raises(FileNotFoundError) as e:
        rig.save(missing)
    assert str(missing) in str(e.value)


def test_the_command_line_reads_what_save_writes(tmp_path, run_cli):
    a = arrays()
    rig = sp.Rig.from_arrays(**a)
    for name in ("c.toml", "c.json", "c_yaml"):
        rig.save(tmp_path / name)
        summary = json.loads(run_cli("cameras", tmp_path / name).stdout)
        assert [c["name"] for c in summary["cameras"]] == a["names"]
        np.testing.assert_allclose([c["center"] for c in summary["cameras"]], rig.centers, rtol=1e-9)
        np.testing.assert_allclose([c["rotation"] for c in summary["cameras"]], a["R"], atol=1e-12)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(names=[]), "at least one camera"),
        (dict(names=["a", "b", "a"]), 'names\\[2\\]: "a" appears twice'),
        (dict(names=["a", "", "c"]), "must not be empty"),
        (dict(K=np.zeros((2, 3, 3))), r"K: shape \[2, 3, 3\], expected \[3, 3, 3\]"),
        (dict(t=np.zeros((3, 4))), r"t: shape \[3, 4\]"),
        (dict(R="abc"), "R: not an array of numbers"),
        (dict(K=[[["x"] * 3] * 3] * 3), "K: not an array of numbers"),
        (dict(dist=np.zeros((3, 6))), r"dist: shape \[3, 6\]"),
        (dict(dist=[[0.0] * 5, [0.0] * 4]), "dist: 2 rows for 3 cameras"),
        (dict(dist=[[0.0] * 5, [0.0] * 4, [0.0] * 3]), r"dist\[2\]: shape \[3\]"),
        (dict(image_size=[[1920, 1080], [1280, 720.5], [1, 1]]), r'image_size\[1\] \(camera "right"\)'),
        (dict(image_size=[[1920, 1080], [0, 720], [1, 1]]), "positive whole numbers"),
        (dict(fisheye=[True]), "fisheye: 1 flags for 3 cameras"),
    ],
)
def test_from_arrays_refuses_what_is_not_a_rig(change, message):
    with pytest.raises(sp.Error, match=message):
        sp.Rig.from_arrays(**{**arrays(), **change})


def test_from_arrays_refuses_bad_values_by_camera():
    a = arrays()
    bad = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in a.items()}
    bad["K"][0, 2, 1] = 0.1
    with pytest.raises(sp.Error, match=r'K\[0\] \(camera "left"\): not a camera matrix'):
        sp.Rig.from_arrays(**bad)
    bad = {**a, "K": a["K"].copy()}
    bad["K"][1, 1, 1] = -5.0
    with pytest.raises(sp.Error, match="focal lengths must be positive"):
        sp.Rig.from_arrays(**bad)
    bad = {**a, "R": a["R"] * 1.01}
    with pytest.raises(sp.Error, match=r'R\[0\] \(camera "left"\): not a rotation matrix'):
        sp.Rig.from_arrays(**bad)
    bad = {**a, "t": a["t"].copy()}
    bad["t"][2, 0] = np.nan
    with pytest.raises(sp.Error, match=r't\[2\] \(camera "top"\): a value is not finite'):
        sp.Rig.from_arrays(**bad)
    fish = arrays(fisheye=True)
    fish["dist"][2, 4] = 0.5
    with pytest.raises(sp.Error, match="fisheye lens has four coefficients"):
        sp.Rig.from_arrays(**fish)
    # A rotation printed to a few digits is snapped to the nearest one, with a note.
    rounded = sp.Rig.from_arrays(**{**a, "R": np.round(a["R"], 4)})
    assert rounded.notes and "nearest rotation" in rounded.notes[0]
    r = rounded.R[0]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(rounded.t, a["t"], rtol=1e-12)  # t is kept, not C
