"""Every error case of issue 17 raises the stated exception, with the Rust message."""

import subprocess
import sys

import numpy as np
import pytest

import sweeppose as sp
from conftest import ROOT, SHELF_CALIB, SHELF_PRED


@pytest.fixture(scope="module")
def views(shelf_detections):
    return shelf_detections[0].views


def test_error_is_a_value_error_of_the_package():
    assert issubclass(sp.Error, ValueError)
    assert sp.Error.__module__ == "sweeppose" and sp.Error.__name__ == "Error"
    assert sp.Error.__doc__


# -- files --------------------------------------------------------------------


def test_a_missing_calibration_is_file_not_found(tmp_path):
    missing = tmp_path / "nope.json"
    with pytest.raises(FileNotFoundError) as e:
        sp.Rig.load(missing)
    assert isinstance(e.value, OSError) and str(missing) in str(e.value)
    assert e.value.errno == 2


def test_a_broken_calibration_names_the_file_and_place(tmp_path):
    bad = tmp_path / "calibration.json"
    bad.write_text('{\n  "0": {"K": [1, 2,\n')
    with pytest.raises(sp.Error) as e:
        sp.Rig.load(bad)
    msg = str(e.value)
    assert str(bad) in msg and "line" in msg, msg
    assert isinstance(e.value, ValueError)


def test_an_unknown_calibration_format_name_is_an_error():
    with pytest.raises(sp.Error, match="unknown calibration format"):
        sp.Rig.load(SHELF_CALIB, format="nope")


def test_missing_and_broken_detections(tmp_path, shelf_rig):
    with pytest.raises(FileNotFoundError):
        sp.read_detections(tmp_path / "nope.pkl", shelf_rig)
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"frame": 0, "views": {"0": [[1, 2]]}}\n')
    with pytest.raises(sp.Error) as e:
        sp.read_detections(bad, shelf_rig)
    assert str(bad) in str(e.value)
    with pytest.raises(sp.Error, match="unknown skeleton"):
        sp.read_detections(SHELF_PRED, shelf_rig, skeleton="body99")


def test_model_files(tmp_path, shelf_rig):
    with pytest.raises(FileNotFoundError, match="not a shipped model"):
        sp.Pipeline(shelf_rig, model="genric")
    with pytest.raises(FileNotFoundError):
        sp.Pipeline(shelf_rig, model=tmp_path / "none.safetensors")
    with pytest.raises(sp.Error, match="safetensors"):
        sp.Pipeline(shelf_rig, model=SHELF_CALIB)  # not a model file
    with pytest.raises(TypeError):
        sp.Pipeline(shelf_rig, model=3)


def test_write_errors(tmp_path, shelf_pipeline, views):
    out = shelf_pipeline.estimate(views)
    with pytest.raises(sp.Error, match=r'unknown output extension "\.xlsx"'):
        sp.write(tmp_path / "p.xlsx", [out])
    with pytest.raises(FileNotFoundError):
        sp.write(tmp_path / "no" / "such" / "dir" / "p.jsonl", [out])
    with pytest.raises(TypeError):
        sp.write(tmp_path / "p.jsonl", [1, 2])
    with pytest.raises(sp.Error, match="TRC unit"):
        sp.write(tmp_path / "p.trc", [out], trc_units="inch")


# -- arrays -------------------------------------------------------------------


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((17, 3)), r"shape \[17, 3\]"),
        (np.zeros((1, 17, 2)), r"shape \[1, 17, 2\]"),
        (np.zeros((1, 17, 3, 1)), r"shape"),
        (np.zeros((1, 17, 3), dtype=np.int64), "dtype int64"),
        (np.zeros((1, 17, 3), dtype=">f8"), "dtype >f8"),
        (np.zeros((1, 17, 3), dtype=np.float16), "dtype float16"),
        ([[[0.0, 0.0, 0.0]] * 17], "numpy array"),
        (np.zeros((1, 16, 3)), "16 joints"),
        (np.zeros((1, 25, 3)), "BODY_25 or BODY_25B"),
    ],
)
def test_wrong_arrays_are_value_errors(shelf_pipeline, bad, match):
    with pytest.raises(sp.Error, match=match) as e:
        shelf_pipeline.estimate({"0": bad})
    assert isinstance(e.value, ValueError) and 'camera "0"' in str(e.value)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("column", [0, 1, 2])
def test_non_finite_keypoints_are_value_errors(shelf_pipeline, views, value, column):
    kp = views["2"].copy()
    kp[1, 5, column] = value
    with pytest.raises(sp.Error, match=r'camera "2", person 1, joint 5 \(left_shoulder\)'):
        shelf_pipeline.estimate({**views, "2": kp})
    with pytest.raises(sp.Error, match="not finite"):
        shelf_pipeline.run([{**views, "2": kp.astype(np.float32)}])


def test_unknown_cameras_and_skeletons(shelf_pipeline, views):
    with pytest.raises(sp.Error, match=r'camera "cam9" is not in the rig \(cameras: 0, 1, 2, 3, 4\)'):
        shelf_pipeline.estimate({"cam9": views["0"]})
    with pytest.raises(sp.Error, match="unknown skeleton 'body99'"):
        shelf_pipeline.estimate(views, skeleton="body99")
    with pytest.raises(sp.Error, match="not a 2D detector's joint set"):
        shelf_pipeline.estimate(views, skeleton="tum14")
    with pytest.raises(sp.Error, match="skeleton 'body25' has 25"):
        shelf_pipeline.estimate(views, skeleton="body25")
    with pytest.raises(ValueError):
        shelf_pipeline.estimate({0: views["0"]})


def test_frames_of_another_rig_are_refused(tmp_path, shelf_pipeline):
    from conftest import OPENPOSE, QUALISYS_CALIB

    other = sp.Rig.load(QUALISYS_CALIB)
    frames = sp.read_detections(OPENPOSE, other, skeleton="body25b")
    with pytest.raises(sp.Error, match="this pipeline's rig has"):
        shelf_pipeline.run(frames)
    with pytest.raises(sp.Error, match="this pipeline's rig has"):
        shelf_pipeline.run([frames[0]])
    with pytest.raises(sp.Error, match="this pipeline's rig has"):
        shelf_pipeline.estimate(frames[0])
    with pytest.raises(TypeError):
        shelf_pipeline.run([1])
    with pytest.raises(TypeError):
        shelf_pipeline.estimate([1])


# -- options ------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(method="voxels"), "^method=\"voxels\": unknown variant"),
        (dict(kernel="sse9"), "unknown kernel"),
        (dict(track=False, smooth=True), "^smooth: needs track"),
        (dict(fusion_treshold=60.0), "^unknown option 'fusion_treshold'"),
        (dict(fusion_threshold="sixty"), "^fusion_threshold=\"sixty\": invalid type"),
        (dict(fusion_threshold="é" * 80), "^fusion_threshold=\"é+\\.\\.\\.: invalid type"),
        (dict(depth_range=(5000.0, 1000.0)), "need 0 < lo < hi"),
        (dict(fusion_threshold=-1.0), "positive"),
        (dict(depth_planes=32), "fixed by the model"),
        (dict(model=None, depth_planes=1), "2..=1024"),
        (dict(model=None, score_function="cosine"), "unknown variant `cosine`"),
        (dict(model="shelf", method="triangulation"), "^model: the triangulation method does not use it"),
        (dict(model=None, method="triangulation", sigmas=(1.0, 1.0)), "^sigmas: the triangulation method"),
        (dict(method="triangulation", fusion_threshold=100.0), "^fusion_threshold: the triangulation method"),
        (dict(track=True, track_birth=0), "at least 1"),
    ],
)
def test_bad_options_are_value_errors(shelf_rig, kwargs, match):
    with pytest.raises(sp.Error, match=match):
        sp.Pipeline(shelf_rig, **kwargs)


def test_an_unavailable_kernel_is_named(shelf_rig):
    missing = [k for k in ["avx512", "avx512bf16"] if k not in sp.kernels()]
    if not missing:
        pytest.skip("this CPU has every kernel")
    with pytest.raises(sp.Error, match="lacks the features"):
        sp.Pipeline(shelf_rig, kernel=missing[0])


def test_a_bad_kernel_in_the_environment_is_named(shelf_rig, monkeypatch):
    monkeypatch.setenv("SWEEPPOSE_KERNEL", "sse9")
    with pytest.raises(sp.Error, match="SWEEPPOSE_KERNEL"):
        sp.Pipeline(shelf_rig)


# -- panics -------------------------------------------------------------------


def test_a_panic_is_a_runtime_error_not_an_abort():
    from sweeppose import _sweeppose

    assert not hasattr(sp, "_panic_for_tests") and "panic" not in dir(_sweeppose)
    with pytest.raises(RuntimeError, match="internal error.*boom"):
        _sweeppose._testing.panic("boom")
    # The interpreter goes on; and in a fresh one, it exits normally after.
    code = (
        "import sweeppose._sweeppose as m\n"
        "try:\n    m._testing.panic('boom')\nexcept RuntimeError as e:\n    print('caught', e)\n"
        "print('alive')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT.parent)
    assert proc.returncode == 0, proc.stderr
    assert "caught" in proc.stdout and "alive" in proc.stdout
