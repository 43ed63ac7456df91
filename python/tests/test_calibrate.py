"""sweeppose.calibrate and sweeppose.check_calibration: the rig and report that
`sweeppose calibrate` gives for the same request, the command's argument checks, and
the rig found written and read back.

The Campus tests need ../shared/data (the Campus calibration and HRNet detections) and
are skipped, saying so, without it; the argument checks run on the repository's
fixtures alone."""

import json
import math
import re
import subprocess

import numpy as np
import pytest

import sweeppose as sp
from conftest import ROOT, SHELF_CALIB, ticks_during

SHARED = ROOT.parent / "shared" / "data"
CAMPUS_CALIB = SHARED / "calibration" / "voxelpose" / "calibration_campus.json"
CAMPUS_PRED = SHARED / "campus" / "pred_campus_maskrcnn_hrnet_coco.testframes.json"

needs_campus = pytest.mark.skipif(
    not (CAMPUS_CALIB.is_file() and CAMPUS_PRED.is_file()),
    reason=f"skipped: the Campus calibration and detections are not in {SHARED} (../shared/data)",
)


def timeless(report):
    """A report without its wall-clock seconds (which differ run to run) or the
    CLI's --reference additions."""
    return {k: v for k, v in report.items() if k != "seconds" and not k.startswith("reference")}


@pytest.fixture(scope="module")
def campus_rig():
    return sp.Rig.load(CAMPUS_CALIB)


@pytest.fixture(scope="module")
def campus_calibration(campus_rig):
    """The defaults' calibration of Campus, from the detections file's path, timed with a
    counter thread beside it (the GIL test)."""
    found = {}
    during, seconds = ticks_during(lambda: found.setdefault("cal", sp.calibrate(campus_rig, str(CAMPUS_PRED))))
    return found["cal"], during, seconds


@pytest.fixture(scope="module")
def cli_calibrate(cli, tmp_path_factory):
    """`sweeppose calibrate` on Campus with extra flags: (its rig, its report); each set
    of flags run once."""
    done = {}

    def run(*flags):
        if flags in done:
            return done[flags]
        out = tmp_path_factory.mktemp("cli")
        args = [
            str(cli), "--quiet", "calibrate", "--calibration", str(CAMPUS_CALIB),
            "--detections", str(CAMPUS_PRED), "--out", str(out / "rig.toml"),
            "--report", str(out / "report.json"), "--reference", str(CAMPUS_CALIB), *map(str, flags),
        ]
        proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True)
        assert proc.returncode == 0, f"{' '.join(args)}: {proc.stderr}"
        done[flags] = sp.Rig.load(out / "rig.toml"), json.loads((out / "report.json").read_text())
        return done[flags]

    return run


def assert_report_passes(report):
    assert len(report["cameras"]) == 3
    for c in report["cameras"]:
        assert c["median_px"] is not None and math.isfinite(c["median_px"]), c
        assert c["median_px"] < report["limit_px"], c


# -- Campus: the same answer as the command line ----------------------------------


@needs_campus
def test_campus_gives_the_rig_and_report_of_the_cli(campus_calibration, cli_calibrate, campus_rig):
    cal, _, _ = campus_calibration
    cli_rig, cli_report = cli_calibrate()
    assert isinstance(cal, sp.Calibration) and isinstance(cal.rig, sp.Rig)
    assert cal.ok and cal.error is None and "ok" in repr(cal) and "NOT" not in repr(cal)
    # The defaults used are the library's (the CLI's help shows the same values).
    assert set(cal.options) == {"person_height", "distance", "min_confidence", "hypotheses", "seed", "refine", "refine_focal", "sync"}
    assert cal.options["distance"] is None and cal.options["refine"] is False
    assert cal.options["sync"] is None
    assert 0.5 <= cal.options["person_height"] <= 2.5 and 0 <= cal.options["min_confidence"] < 1
    # The start's names and intrinsics, the poses solved.
    assert cal.rig.cameras == campus_rig.cameras == cli_rig.cameras
    np.testing.assert_array_equal(cal.rig.K, campus_rig.K)
    np.testing.assert_array_equal(cal.rig.dist, campus_rig.dist)
    assert cal.rig.image_sizes == campus_rig.image_sizes
    assert cal.rig.format is None and "calibrated" in repr(cal.rig)
    np.testing.assert_allclose(cal.rig.R, cli_rig.R, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cal.rig.centers, cli_rig.centers, rtol=0, atol=1e-6)
    report = cal.report
    assert_report_passes(report)
    # The command's report, with its --reference additions left out: the same figures.
    assert timeless(report) == timeless(cli_report)
    assert cal.report is not report  # a new dict on each access


@needs_campus
def test_keywords_map_onto_the_cli_flags(campus_rig, cli_calibrate):
    # check=False returns what check=True would (this one passes), and says so.
    cal = sp.calibrate(
        campus_rig, CAMPUS_PRED, distance=("0", "2", 7.5), min_confidence=0.4, hypotheses=300, seed=7,
        check=False,
    )
    assert cal.ok and cal.error is None
    assert cal.options == dict(
        person_height=None, distance=("0", "2", 7.5), min_confidence=0.4, hypotheses=300, seed=7, refine=False,
        refine_focal=False, sync=None,
    )
    cli_rig, cli_report = cli_calibrate(
        "--distance", "0", "2", "7.5", "--min-confidence", "0.4", "--hypotheses", "300", "--seed", "7"
    )
    np.testing.assert_allclose(cal.rig.R, cli_rig.R, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cal.rig.centers, cli_rig.centers, rtol=0, atol=1e-6)
    c = np.asarray(cal.rig.centers)
    assert np.linalg.norm(c[0] - c[2]) == pytest.approx(7500.0, rel=1e-9)
    assert timeless(cal.report) == timeless(cli_report)


@needs_campus
def test_refine_focal_is_the_cli_flag(campus_rig, cli_calibrate):
    cal = sp.calibrate(campus_rig, CAMPUS_PRED, refine_focal=True)
    assert cal.options["refine_focal"] is True
    cli_rig, cli_report = cli_calibrate("--refine-focal")
    # The focal lengths moved (and were written), the same in both.
    k, k0 = np.asarray(cal.rig.K), np.asarray(campus_rig.K)
    assert not np.allclose(k[:, 0, 0], k0[:, 0, 0])
    np.testing.assert_allclose(k, np.asarray(cli_rig.K), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(cal.rig.R, cli_rig.R, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cal.rig.centers, cli_rig.centers, rtol=0, atol=1e-6)
    for c, cli_c in zip(cal.report["cameras"], cli_report["cameras"]):
        assert c["focal_scale"] == cli_c["focal_scale"] and c["focal_sigma"] == cli_c["focal_sigma"]
        assert c["focal_sigma"] is not None and 0 < c["focal_sigma"] < 0.05
    assert timeless(cal.report) == timeless(cli_report)


@needs_campus
def test_check_calibration_is_the_cli_reference_residuals(campus_rig, cli_calibrate):
    _, cli_report = cli_calibrate()
    report = sp.check_calibration(campus_rig, sp.read_detections(CAMPUS_PRED, campus_rig))
    assert report == cli_report["reference_residuals"]
    assert_report_passes(report)
    assert report["scale_from"] == "the calibration checked"


@needs_campus
def test_in_memory_detections_give_the_same_rig(campus_rig, campus_calibration):
    cal, _, _ = campus_calibration
    dets = sp.read_detections(CAMPUS_PRED, campus_rig)
    from_dicts = sp.calibrate(campus_rig, [f.views for f in dets])
    np.testing.assert_array_equal(from_dicts.rig.R, cal.rig.R)
    np.testing.assert_array_equal(from_dicts.rig.t, cal.rig.t)
    assert timeless(from_dicts.report) == timeless(cal.report)


@needs_campus
def test_calibrate_releases_the_gil(campus_calibration):
    _, during, seconds = campus_calibration
    assert during >= max(5, 0.02 * seconds * 1000), (during, seconds)


@needs_campus
def test_the_defaults_are_the_cli_help_s(campus_calibration, cli):
    cal, _, _ = campus_calibration
    text = subprocess.run([str(cli), "calibrate", "--help"], capture_output=True, text=True, check=True).stdout
    shown = dict(re.findall(r"--([a-z-]+) <[A-Z_]+>\n\s+[^\n]*\[default: ([^\]]+)\]", text))
    assert float(shown["min-confidence"]) == cal.options["min_confidence"]
    assert int(shown["hypotheses"]) == cal.options["hypotheses"]
    assert int(shown["seed"]) == cal.options["seed"]
    assert f"{cal.options['person_height']:.2f} m" in text


# -- Campus: the rig found written and read back ----------------------------------


@needs_campus
def test_the_rig_found_saves_and_loads_back(campus_calibration, tmp_path):
    cal, _, _ = campus_calibration
    path = tmp_path / "found.toml"
    assert cal.rig.save(path) == "pose2sim"
    back = sp.Rig.load(path)
    assert back.cameras == cal.rig.cameras and back.image_sizes == cal.rig.image_sizes
    np.testing.assert_allclose(back.centers, cal.rig.centers, rtol=0, atol=1e-6)
    np.testing.assert_allclose(back.R, cal.rig.R, rtol=0, atol=1e-12)


# -- bad input: the command's checks, by the keywords' names ----------------------


@pytest.fixture(scope="module")
def shelf_rig_only():
    return sp.Rig.load(SHELF_CALIB)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(person_height=3.0), r"person_height 3(\.0)?: give the height in metres \(0\.5 to 2\.5\)"),
        (dict(person_height=float("nan")), "person_height"),
        (dict(person_height=1.7, distance=("0", "1", 2.0)), "person_height and distance"),
        (dict(refine=True, person_height=1.7), "refine .* person_height"),
        (dict(refine=True, distance=("0", "1", 2.0)), "refine .* distance"),
        (dict(distance=("0", "nope", 2.0)), r"distance: no camera 'nope' in the rig \(0, 1, 2, 3, 4\)"),
        (dict(distance=("0", "0", 2.0)), "distance: the two cameras must differ"),
        (dict(distance=("0", "1", -2.0)), "distance: .* is not a positive length in metres"),
        (dict(distance=("0", "1")), r"distance: give \(camera_a, camera_b, metres\)"),
        (dict(distance="0 1 2"), r"distance: give \(camera_a, camera_b, metres\)"),
        (dict(hypotheses=0), "hypotheses 0: give at least 1"),
        (dict(hypotheses=-5), "hypotheses -5: give at least 1"),
        (dict(min_confidence=1.0), r"min_confidence 1(\.0)?: give a value in \[0, 1\)"),
    ],
)
def test_bad_arguments_raise_naming_them(shelf_rig_only, kwargs, match):
    with pytest.raises(ValueError, match=match) as raised:
        sp.calibrate(shelf_rig_only, [], **kwargs)
    assert isinstance(raised.value, sp.Error)


def test_bad_input_raises(shelf_rig_only):
    with pytest.raises(sp.Error, match="no frames of detections"):
        sp.calibrate(shelf_rig_only, [])
    with pytest.raises(sp.Error, match='camera "nope" is not in the rig'):
        sp.calibrate(shelf_rig_only, [{"nope": np.zeros((1, 17, 3))}])
    with pytest.raises(TypeError, match="detections"):
        sp.calibrate(shelf_rig_only, 3)
    with pytest.raises(FileNotFoundError):
        sp.calibrate(shelf_rig_only, ROOT / "no" / "such.json")
    with pytest.raises(sp.Error, match="min_confidence"):
        sp.check_calibration(shelf_rig_only, [], min_confidence=-0.1)


def test_a_rig_of_one_camera_raises(shelf_rig_only):
    a = shelf_rig_only.to_arrays()
    one = sp.Rig.from_arrays(**{k: v[:1] for k, v in a.items()})
    assert len(one) == 1
    views = [{one.cameras[0]: np.zeros((1, 17, 3))}]
    with pytest.raises(sp.Error, match="at least 2 cameras; the rig has 1"):
        sp.calibrate(one, views)
    with pytest.raises(sp.Error, match="at least 2 cameras; the rig has 1"):
        sp.check_calibration(one, views)


def test_detections_read_for_another_rig_are_refused(shelf_rig_only, shelf_detections):
    a = shelf_rig_only.to_arrays()
    other = sp.Rig.from_arrays(**{k: v[:3] for k, v in a.items()})
    with pytest.raises(sp.Error, match="read for a rig of cameras"):
        sp.calibrate(other, shelf_detections)


def test_calibrate_is_documented_and_stubbed():
    import ast
    from pathlib import Path

    for f in (sp.calibrate, sp.check_calibration, sp.Calibration):
        assert (f.__doc__ or "").strip()
    for member in ("rig", "report", "ok", "error"):
        assert (getattr(sp.Calibration, member).__doc__ or "").strip(), member
    tree = ast.parse((Path(sp.__file__).parent / "_sweeppose.pyi").read_text())
    top = {n.name: n for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    stub = {n.name for n in top["Calibration"].body if isinstance(n, ast.FunctionDef)}
    assert {"rig", "report", "ok", "error"} <= stub
    # The stub's keywords are the function's.
    import inspect

    for name in ("calibrate", "check_calibration"):
        args = top[name].args
        stubbed = [a.arg for a in args.args + args.kwonlyargs]
        assert stubbed == list(inspect.signature(getattr(sp, name)).parameters), name
