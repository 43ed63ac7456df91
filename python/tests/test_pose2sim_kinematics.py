"""Pose2Sim's own filtering and kinematics (OpenSim scaling + inverse kinematics) on
what `sweeppose pose2sim` writes for the Pose2Sim demo trial, beside the same steps on
Pose2Sim's own triangulation (the demo's reference TRC files).

Slow (about 80 s here) and needs `pip install pose2sim` (0.10.49: OpenSim 4.6, about
5 minutes to install), so `.ci/run` does not run it; it skips without Pose2Sim or
../shared/data. Run it with:

    pip install pose2sim && pip install . && pytest python/tests/test_pose2sim_kinematics.py
"""

import importlib.util
import shutil
import statistics
from pathlib import Path

import pytest

from conftest import ROOT
from test_pose2sim import DEMO

pytest.importorskip("Pose2Sim", reason="skipped: Pose2Sim is not installed (pip install pose2sim)")
if not DEMO.is_dir():
    pytest.skip("skipped: ../shared/data (the Pose2Sim demo) is absent", allow_module_level=True)

TRIAL = "S00_P01_MultiParticipants/S00_P01_T02_Participants1-2"


def example():
    spec = importlib.util.spec_from_file_location(
        "pose2sim_kinematics", ROOT / "examples/python/pose2sim_kinematics.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def kinematics(trial: Path) -> dict:
    """Pose2Sim.filtering + kinematics on trial/pose-3d; mean IK marker RMS (mm) per
    .mot file stem."""
    from Pose2Sim import Pose2Sim

    ex = example()
    config = ex.merged_config(trial)
    Pose2Sim.filtering(config)
    Pose2Sim.kinematics(config)
    runs = ex.marker_errors(trial / "kinematics" / "opensim_logs.txt")
    mots = sorted((trial / "kinematics").glob("*.mot"))
    assert mots, "no .mot files"
    return {m.stem: 1000 * statistics.mean(runs[m.stem]) for m in mots}


def centre(trc: Path) -> tuple:
    rows = [
        [float(v) for v in line.split("\t")[2:] if v.strip()]
        for line in trc.read_text().splitlines()[5:]
        if line.strip()
    ]
    return tuple(statistics.mean(statistics.mean(r[i::3]) for r in rows) for i in range(3))


def test_pose2sim_kinematics_run_on_our_files_and_fit_as_on_theirs(tmp_path, run_cli):
    ours = tmp_path / "ours" / "S00_Demo_Session"
    theirs = tmp_path / "theirs" / "S00_Demo_Session"
    shutil.copytree(DEMO, ours, ignore=shutil.ignore_patterns("pose-3d", "pose-associated"))
    shutil.copytree(DEMO, theirs, ignore=shutil.ignore_patterns("pose-associated", "*_filt_*"))
    run_cli("pose2sim", str(ours / TRIAL))
    trcs = sorted((ours / TRIAL / "pose-3d").glob("*.trc"))
    assert len(trcs) >= 2
    for trc in trcs:
        markers = trc.read_text().splitlines()[3].split("\t")
        assert {"LHeel", "LBigToe", "Neck"} <= set(markers), (trc.name, markers)
    rms_ours = kinematics(ours / TRIAL)
    rms_theirs = kinematics(theirs / TRIAL)
    # Each of Pose2Sim's participants is the file of ours whose markers lie nearest.
    for ref in sorted((theirs / TRIAL / "pose-3d").glob("*_P[0-9]_0-100.trc")):
        c = centre(ref)
        mine = min(trcs, key=lambda t: sum((a - b) ** 2 for a, b in zip(centre(t), c)))
        got = next(v for k, v in rms_ours.items() if k.startswith(mine.stem))
        want = next(v for k, v in rms_theirs.items() if k.startswith(ref.stem.rsplit("_", 1)[0]))
        print(f"{ref.name}: Pose2Sim {want:.1f} mm, sweeppose ({mine.name}) {got:.1f} mm")
        # Measured (docs/python.md): 12.6 against 12.1 and 28.9 against 32.2 mm.
        assert got <= 1.25 * want, (ref.name, got, want)
