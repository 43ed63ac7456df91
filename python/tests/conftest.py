"""Shared fixtures: the repository's test data, the shipped Shelf rig, and the
`sweeppose` command line binary (for the comparisons with `sweeppose infer`)."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

import sweeppose as sp

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
SHELF_CALIB = DATA / "calibration_shelf.json"
SHELF_PRED = DATA / "shelf_pred.pkl"
QUALISYS_CALIB = DATA / "Calib_qualisys.toml"
OPENPOSE = DATA / "openpose_pose2sim"


@pytest.fixture(scope="session")
def shelf_rig():
    return sp.Rig.load(SHELF_CALIB)


@pytest.fixture(scope="session")
def shelf_detections(shelf_rig):
    return sp.read_detections(SHELF_PRED, shelf_rig)


@pytest.fixture(scope="session")
def shelf_pipeline(shelf_rig):
    # Each frame on its own (a run is then estimate, frame by frame); the default
    # pipeline, tracked and smoothed, has tests of its own (test_api.py).
    return sp.Pipeline(shelf_rig, model="shelf", track=False)


def _cargo_target() -> Path:
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


@pytest.fixture(scope="session")
def cli():
    """The `sweeppose` binary: $SWEEPPOSE_CLI, else the newest of target/{release,debug},
    else a debug build made here (cargo waits for the target dir's lock)."""
    given = os.environ.get("SWEEPPOSE_CLI")
    if given:
        return Path(given)
    built = [_cargo_target() / p / "sweeppose" for p in ("release", "debug")]
    built = [b for b in built if b.is_file()]
    if not built:
        cargo = shutil.which("cargo")
        if cargo is None:
            pytest.skip("no sweeppose binary and no cargo to build one")
        subprocess.run([cargo, "build", "--bin", "sweeppose"], cwd=ROOT, check=True)
        built = [_cargo_target() / "debug" / "sweeppose"]
    return max(built, key=lambda b: b.stat().st_mtime)


@pytest.fixture()
def run_cli(cli):
    def run(*args):
        proc = subprocess.run(
            [str(cli), "--quiet", *map(str, args)], cwd=ROOT, capture_output=True, text=True
        )
        assert proc.returncode == 0, f"sweeppose {' '.join(map(str, args))}: {proc.stderr}"
        return proc

    return run


def ticks_during(work):
    """Runs `work()` while another thread counts about once per millisecond; returns
    (ticks counted during the work, its seconds). A call that holds the GIL lets the
    counter tick only between the calls inside it; one that releases it, all along."""
    import threading
    import time

    ticks = 0
    stop = threading.Event()

    def count():
        nonlocal ticks
        while not stop.is_set():
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        time.sleep(0.02)
        before = ticks
        started = time.perf_counter()
        work()
        seconds = time.perf_counter() - started
        during = ticks - before
    finally:
        stop.set()
        t.join()
    return during, seconds
