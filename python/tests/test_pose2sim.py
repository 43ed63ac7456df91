"""The Pose2Sim drop-in: a trial folder laid out as Pose2Sim lays it out, triangulated
from Python and by `sweeppose pose2sim`, into the same TRC files."""

import shutil
import subprocess
from pathlib import Path

import pytest

import sweeppose as sp

from conftest import OPENPOSE, QUALISYS_CALIB, ROOT

DEMO = (
    ROOT.parent
    / "shared/data/real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session"
)


def make_trial(root: Path) -> Path:
    """Session / participant / trial, as the Pose2Sim demo: settings in the session,
    multi_person in the trial, the calibration folder beside the participants."""
    session = root / "S00_Session"
    trial = session / "P01" / "T02_Two"
    (session / "S00_Calibration").mkdir(parents=True)
    shutil.copy(QUALISYS_CALIB, session / "S00_Calibration" / "Calib_qualisys.toml")
    (session / "Config.toml").write_text(
        "[project]\nframe_rate = 60\nframe_range = []\n[pose]\npose_model = 'BODY_25B'\n"
    )
    shutil.copytree(OPENPOSE, trial / "pose")
    (trial / "Config.toml").write_text("[project]\nmulti_person = true\n")
    return trial


def test_the_trial_settings_are_merged_as_pose2sim_merges_them(tmp_path):
    trial = sp.Pose2SimTrial(make_trial(tmp_path))
    assert trial.name == "T02_Two"
    assert trial.pose_model == "BODY_25B" and trial.skeleton == "body25b"
    assert trial.frame_rate == 60.0 and trial.frame_range is None
    assert trial.multi_person
    assert trial.calibration.endswith("S00_Calibration/Calib_qualisys.toml")
    assert [Path(c).parent.name for c in trial.configs] == ["S00_Session", "T02_Two"]
    assert "BODY_25B" in repr(trial)


@pytest.mark.parametrize(
    "flags, kwargs",
    [([], {}), (["--no-smooth-offline", "--fusion-threshold", "150"], dict(smooth_offline=False, fusion_threshold=150.0))],
    ids=["defaults", "options"],
)
def test_python_writes_what_the_command_writes(tmp_path, run_cli, flags, kwargs):
    ours = make_trial(tmp_path / "py")
    theirs = make_trial(tmp_path / "cli")
    out = sp.pose2sim.triangulate(ours, min_track_frames=1, **kwargs)
    run_cli("pose2sim", str(theirs), "--min-track-frames", "1", *flags)
    py_files = sorted((ours / "pose-3d").glob("*.trc"))
    cli_files = sorted((theirs / "pose-3d").glob("*.trc"))
    assert [f.name for f in py_files] == [f.name for f in cli_files]
    assert py_files, "no person written"
    # The first track is confirmed in frame 1; its file starts at its first
    # sighting, frame 0.
    assert py_files[0].name == "T02_Two_P0_0-2.trc"
    for a, b in zip(py_files, cli_files):
        assert a.read_bytes() == b.read_bytes(), a.name
    assert out["frames"] == 3 and out["fps"] == 60.0
    assert [Path(p["file"]).name for p in out["persons"]] == [f.name for f in py_files]
    header = py_files[0].read_text().splitlines()
    rate, _, rows, markers, units, _, first, _ = header[2].split("\t")
    assert (rate, rows, units, first) == ("60", "3", "m", "0")
    assert 13 <= int(markers) <= 21, markers  # BODY_25B's 21, less any never seen
    assert header[3].split("\t")[2] == "RHip"


def test_the_step_needs_tracking_and_says_so(tmp_path, cli):
    trial = make_trial(tmp_path)
    with pytest.raises(sp.Error, match="without tracking"):
        sp.pose2sim.triangulate(trial, track=False)
    proc = subprocess.run([str(cli), "pose2sim", str(trial), "--per-frame"], capture_output=True, text=True)
    assert proc.returncode == 1 and "without tracking" in proc.stderr, proc.stderr
    assert not (trial / "pose-3d").exists(), "nothing written"


def test_bad_trials_raise_naming_the_file(tmp_path):
    trial = make_trial(tmp_path)
    (trial / "Config.toml").write_text("[pose]\npose_model = 'COCO_133'\n")
    with pytest.raises(sp.Error, match=r"T02_Two/Config.toml.*COCO_133"):
        sp.Pose2SimTrial(trial)
    with pytest.raises(FileNotFoundError):
        sp.Pose2SimTrial(tmp_path / "nowhere")
    (trial / "Config.toml").write_text("[project]\nmulti_person = true\n")
    t = sp.Pose2SimTrial(trial)
    untracked = sp.Pipeline(sp.Rig.load(t.calibration), track=False).run(
        sp.read_detections(t.pose_dir, sp.Rig.load(t.calibration), skeleton=t.skeleton)
    )
    with pytest.raises(sp.Error, match="not tracked"):
        t.write_trcs(untracked)


@pytest.mark.skipif(not DEMO.is_dir(), reason="skipped: ../shared/data (the Pose2Sim demo) is absent")
def test_the_demo_trial_gives_one_file_per_lasting_person(tmp_path):
    session = tmp_path / "S00_Demo_Session"
    shutil.copytree(DEMO, session, ignore=shutil.ignore_patterns("pose-3d", "pose-associated", "*.qca.txt"))
    trial = session / "S00_P01_MultiParticipants" / "S00_P01_T02_Participants1-2"
    out = sp.pose2sim.triangulate(trial)
    assert out["frames"] == 100
    names = [Path(p["file"]).name for p in out["persons"]]
    # Both participants last the whole trial; shorter tracks are listed, not written.
    assert len(names) >= 2, out
    assert all(n.startswith("S00_P01_T02_Participants1-2_P") and n.endswith(".trc") for n in names)
    assert all(p["frames"] >= 50 for p in out["persons"])
    # BODY_25B: 21 Pose2Sim markers, feet included (the input's own joints).
    header = Path(out["persons"][0]["file"]).read_text().splitlines()[3].split("\t")
    assert {"RHeel", "LBigToe", "RShoulder"} <= set(header), header
    assert all(frames < 50 or dup is not None for _, frames, dup in out["left_out"])


def test_the_input_joint_set_from_python_equals_infer(tmp_path, run_cli):
    rig = sp.Rig.load(QUALISYS_CALIB)
    det = sp.read_detections(OPENPOSE, rig, skeleton="body25b")
    pipe = sp.Pipeline(rig, model="generic")
    full = pipe.run(det, output_skeleton="input")
    assert full[0].skeleton == "body25b" and full[0].poses.shape[1:] == (25, 4)
    coco = pipe.run(det)
    assert coco[0].skeleton == "coco17" and coco[0].poses.shape[1:] == (17, 4)
    # The first 17 BODY_25B joints are COCO-17's, as the method made them.
    assert (full[0].poses[:, :17] == coco[0].poses).all()
    sp.write(tmp_path / "py.jsonl", full)
    run_cli(
        "infer", "--calibration", str(QUALISYS_CALIB), "--detections", str(OPENPOSE),
        "--skeleton", "body25b", "--model", "generic", "--out", str(tmp_path / "cli.jsonl"),
    )
    assert (tmp_path / "py.jsonl").read_bytes() == (tmp_path / "cli.jsonl").read_bytes()
    back = sp.read_poses(tmp_path / "py.jsonl")
    assert back[0].skeleton == "body25b" and back[0].poses.shape[1:] == (25, 4)
    with pytest.raises(sp.Error, match="needs the Detections"):
        pipe.run(list(det), output_skeleton="input")
    with pytest.raises(sp.Error, match="unknown output skeleton 'all'"):
        pipe.run(det, output_skeleton="all")
