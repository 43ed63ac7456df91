"""sweeppose.batch (issue 17): trials as Ray tasks, the same files as a run by hand, the
failures reported with their file. The Ray tests skip when Ray is not installed."""

import subprocess
import sys
from pathlib import Path

import pytest

import sweeppose as sp
from conftest import OPENPOSE, QUALISYS_CALIB, SHELF_CALIB, SHELF_PRED
from sweeppose import batch

RAY_INIT = dict(include_dashboard=False, log_to_driver=False)


def _ray():
    return pytest.importorskip("ray", reason="Ray is not installed (pip install sweeppose[ray])")


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray of 2 CPUs for this module's tests, shut down after them."""
    ray = _ray()
    if ray.is_initialized():
        ray.shutdown()
    ray.init(num_cpus=2, **RAY_INIT)
    yield ray
    ray.shutdown()


@pytest.fixture()
def broken_calibration(tmp_path):
    """A Pose2Sim TOML whose camera has a 1x2 'matrix'."""
    path = tmp_path / "broken_calib.toml"
    path.write_text(
        '[cam_01]\nname = "cam_01"\nsize = [1920.0, 1080.0]\nmatrix = [[1.0, 0.0]]\n'
        "distortions = [0.0, 0.0, 0.0, 0.0]\nrotation = [0.0, 0.0, 0.0]\n"
        "translation = [0.0, 0.0, 0.0]\nfisheye = false\n"
    )
    return path


def by_hand(calibration, detections, output, *, skeleton=None, **options):
    """What a batch trial should write: the four calls made here, in this process."""
    rig = sp.Rig.load(calibration)
    results = sp.Pipeline(rig, **options).run(sp.read_detections(detections, rig, skeleton=skeleton))
    sp.write(output, results)
    return results


def test_trials_come_as_trials_dicts_or_tuples():
    a = batch.Trial.of(("c.toml", "pose", "out.jsonl"))
    assert (a.calibration, a.detections, a.output, a.skeleton) == ("c.toml", "pose", "out.jsonl", None)
    b = batch.Trial.of(["c.toml", "pose", "out.trc", "body25b"])
    assert b.skeleton == "body25b"
    c = batch.Trial.of({"calibration": "c.toml", "detections": "pose", "output": "o.csv", "options": {"track": True}})
    assert c.options == {"track": True} and c.skeleton is None
    assert batch.Trial.of(c) is c
    with pytest.raises(TypeError, match="unknown field.*calib"):
        batch.Trial.of({"calib": "c.toml", "detections": "pose", "output": "o.csv"})
    with pytest.raises(TypeError, match="missing output"):
        batch.Trial.of({"calibration": "c.toml", "detections": "pose"})
    with pytest.raises(TypeError, match="calibration, detections, output"):
        batch.Trial.of(("c.toml", "pose"))


def test_sweeppose_batch_comes_on_first_use_and_ray_only_with_run(tmp_path):
    code = (
        "import sys, sweeppose as sp\n"
        "assert 'sweeppose.batch' not in sys.modules and 'ray' not in sys.modules\n"
        "assert sp.batch.run and sp.batch.Trial and 'ray' not in sys.modules\n"
        "import sweeppose.batch\n"
        "assert sweeppose.batch is sp.batch\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path)


def test_two_trials_writing_one_file_are_refused_before_any_runs(tmp_path):
    out = tmp_path / "same.jsonl"
    with pytest.raises(ValueError, match="both write .*same.jsonl"):
        batch.run([(SHELF_CALIB, SHELF_PRED, out), (QUALISYS_CALIB, OPENPOSE, str(out))])


def test_without_ray_the_error_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(ImportError, match=r"pip install sweeppose\[ray\]"):
        batch.run([(SHELF_CALIB, SHELF_PRED, tmp_path / "a.jsonl")])


def test_run_starts_ray_when_none_is_running_and_stops_it(tmp_path):
    ray = _ray()
    if ray.is_initialized():
        pytest.skip("a Ray is already running in this process")
    summary = batch.run(
        [(SHELF_CALIB, SHELF_PRED, tmp_path / "shelf.jsonl")],
        model="shelf", num_cpus=2, ray_init=RAY_INIT, progress=False,
    )
    assert summary.ok, str(summary)
    assert not ray.is_initialized(), "run shuts down the Ray it started"
    by_hand(SHELF_CALIB, SHELF_PRED, tmp_path / "direct.jsonl", model="shelf")
    assert (tmp_path / "shelf.jsonl").read_bytes() == (tmp_path / "direct.jsonl").read_bytes()


def test_batch_writes_what_a_run_by_hand_writes_and_reports_the_broken_trial(
    local_ray, tmp_path, broken_calibration
):
    out = tmp_path / "batch"
    trials = [
        batch.Trial(SHELF_CALIB, SHELF_PRED, out / "shelf" / "poses.jsonl", options={"model": "shelf"}),
        {
            "calibration": QUALISYS_CALIB, "detections": OPENPOSE, "output": out / "qualisys" / "poses.csv",
            "skeleton": "body25b", "options": {"track": True, "smooth": True},
        },
        (broken_calibration, OPENPOSE, out / "broken" / "poses.jsonl", "body25b"),
    ]
    summary = batch.run(trials, model="generic", progress=False)

    assert ray_still_running(local_ray), "run leaves a Ray it did not start running"
    assert len(summary) == 3 and [r.name for r in summary] == ["shelf/poses", "qualisys/poses", "broken/poses"]
    shelf = by_hand(SHELF_CALIB, SHELF_PRED, tmp_path / "shelf.jsonl", model="shelf")
    qualisys = by_hand(
        QUALISYS_CALIB, OPENPOSE, tmp_path / "qualisys.csv", skeleton="body25b",
        model="generic", track=True, smooth=True,
    )
    for result, direct, name in ((summary[0], shelf, "shelf.jsonl"), (summary[1], qualisys, "qualisys.csv")):
        assert result.ok, result.message
        assert result.files == [str(result.trial.output)] and Path(result.files[0]).is_file()
        assert Path(result.files[0]).read_bytes() == (tmp_path / name).read_bytes()
        assert result.frames == 3 and result.persons == sum(len(r) for r in direct) > 0
        assert result.seconds > 0
    assert summary.persons == summary[0].persons + summary[1].persons

    (failed,) = summary.failures
    assert failed is summary[2] and not failed.ok and failed.files == []
    assert failed.error_type == "Error"
    assert "broken_calib.toml" in failed.error and "matrix" in failed.error
    assert not (out / "broken").exists()
    table = str(summary)
    assert "broken/poses" in table and "FAILED Error: " in table and "broken_calib.toml" in table
    assert "3 trials: 2 written, 1 failed" in table


def ray_still_running(ray):
    return ray.is_initialized() and ray.cluster_resources().get("CPU") == 2


def test_raise_on_failure_raises_after_every_trial_with_the_summary(local_ray, tmp_path, broken_calibration):
    trials = [
        (broken_calibration, OPENPOSE, tmp_path / "a.jsonl"),
        (SHELF_CALIB, tmp_path / "no_such_detections.pkl", tmp_path / "b.jsonl"),
        (SHELF_CALIB, SHELF_PRED, tmp_path / "c.jsonl"),
    ]
    with pytest.raises(batch.BatchError, match="2 of 3 trials failed") as caught:
        batch.run(trials, model="shelf", progress=False, raise_on_failure=True)
    summary = caught.value.summary
    assert [r.ok for r in summary] == [False, False, True]
    assert (tmp_path / "c.jsonl").is_file(), "a failed trial does not stop the others"
    assert summary[1].error_type == "FileNotFoundError" and "no_such_detections.pkl" in summary[1].error
    assert "broken_calib.toml" in str(caught.value) and "no_such_detections.pkl" in str(caught.value)


def test_a_task_whose_worker_dies_is_reported_and_the_others_go_on(local_ray, tmp_path, monkeypatch):
    real = batch._run_trial

    def dies_on_crash(calibration, *args):  # local: Ray ships it by value to the worker
        import os

        if calibration.endswith("crash.json"):
            os._exit(3)  # the worker process dies, as a segfault or an OOM kill would make it
        return real(calibration, *args)

    monkeypatch.setattr(batch, "_run_trial", dies_on_crash)
    summary = batch.run(
        [(tmp_path / "crash.json", SHELF_PRED, tmp_path / "a.jsonl"), (SHELF_CALIB, SHELF_PRED, tmp_path / "b.jsonl")],
        model="shelf", progress=False,
    )
    died, fine = summary
    assert not died.ok and died.error_type == "WorkerCrashedError" and died.error, died
    assert fine.ok and (tmp_path / "b.jsonl").is_file()
    assert "FAILED" in str(summary)
