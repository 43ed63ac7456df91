"""Many trials to 3D poses on a Ray cluster, with sweeppose.batch: one Ray task per trial.

Needs: sweeppose with its `ray` extra (`pip install .[ray]` in the repository;
`pip install tqdm` too for a progress bar). On a cluster of several machines,
sweeppose must be installed on every node and the folders must be on a file system
every node sees under the same path.

    python examples/python/ray_batch.py SESSION [SESSION ...] [options]
    python examples/python/ray_batch.py --trial CALIB DETECTIONS OUT [--trial ...] [options]

A SESSION is a Pose2Sim-like folder: a calibration (`calibration/` or `Calibration/`
holding one calibration file, or one `Calib*.toml` / `calibration*.json` beside the
trials), and trials: every sub-folder with a `pose/` folder of per-camera OpenPose JSON
folders (or the session itself when it has `pose/`). Each trial writes
`TRIAL/pose-3d/TRIAL_sweeppose.EXT` (EXT from --format: trc, jsonl or csv).

    SESSION/
      Calibration/Calib_board.toml
      Trial_1/pose/cam01_json/*.json, cam02_json/*.json, ...
      Trial_2/pose/...

Ray: with --address (or RAY_ADDRESS set) the tasks go to that cluster (`ray start
--head` on one machine, `ray start --address=HEAD:6379` on the others, then
`--address auto` here); otherwise Ray is started on this machine with --num-cpus CPUs.
The summary is printed at the end; the exit status is 1 when a trial failed.

Try it on the repository's Pose2Sim fixture, laid out as a session of two trials:

    mkdir -p /tmp/session/Calibration /tmp/session/Trial_1 /tmp/session/Trial_2
    cp tests/data/Calib_qualisys.toml /tmp/session/Calibration/
    cp -r tests/data/openpose_pose2sim /tmp/session/Trial_1/pose
    cp -r tests/data/openpose_pose2sim /tmp/session/Trial_2/pose
    python examples/python/ray_batch.py /tmp/session --skeleton body25b --track --smooth
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import List, Optional

import sweeppose as sp
from sweeppose import batch

CALIBRATION_SUFFIXES = (".toml", ".json", ".yml", ".yaml")


def find_calibration(session: Path) -> Path:
    """The session's one calibration file (see the module's docstring)."""
    for folder in ("calibration", "Calibration"):
        d = session / folder
        if d.is_dir():
            found = sorted(p for p in d.iterdir() if p.suffix.lower() in CALIBRATION_SUFFIXES)
            if len(found) == 1:
                return found[0]
            if found:
                sys.exit(f"{d}: {len(found)} calibration files ({', '.join(p.name for p in found)}); keep one")
            # an EasyMocap/OpenCV YAML calibration is a folder (intri.yml, extri.yml)
            return d
    beside = sorted(session.glob("Calib*.toml")) + sorted(session.glob("calibration*.json"))
    if len(beside) == 1:
        return beside[0]
    sys.exit(f"{session}: no calibration (a calibration/ folder, or one Calib*.toml beside the trials)")


def session_trials(session: Path, ext: str, skeleton: Optional[str]) -> List[batch.Trial]:
    """The trials of one session folder, each with its output under pose-3d/."""
    calibration = find_calibration(session)
    folders = [session] if (session / "pose").is_dir() else sorted(
        d for d in session.iterdir() if (d / "pose").is_dir()
    )
    if not folders:
        sys.exit(f"{session}: no trial (a sub-folder with a pose/ folder)")
    return [
        batch.Trial(
            calibration=calibration,
            detections=d / "pose",
            output=d / "pose-3d" / f"{d.name}_sweeppose.{ext}",
            skeleton=skeleton,
            name=f"{session.name}/{d.name}" if d != session else d.name,
        )
        for d in folders
    ]


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sessions", nargs="*", type=Path, help="Pose2Sim-like session folders")
    ap.add_argument("--trial", nargs=3, action="append", default=[], metavar=("CALIB", "DETECTIONS", "OUT"),
                    help="one trial given by hand (repeat for more)")
    ap.add_argument("--skeleton", choices=sp.SKELETONS, help="the detector's joint set (needed for BODY_25/BODY_25B)")
    ap.add_argument("--model", default="generic", help="generic | shelf | campus | a model file's path")
    ap.add_argument("--format", default="trc", choices=["trc", "jsonl", "csv"], help="output format (default trc)")
    ap.add_argument("--track", action="store_true", help="track people over frames (one TRC file per track)")
    ap.add_argument("--smooth", action="store_true", help="One-Euro smoothing of tracked poses")
    ap.add_argument("--fps", type=float, default=30.0, help="frame rate for smoothing and TRC (default 30)")
    ap.add_argument("--trc-m-y-up", action="store_true", help="TRC in metres with Y up (OpenSim's convention)")
    ap.add_argument("--address", default=os.environ.get("RAY_ADDRESS"),
                    help="the Ray cluster to use ('auto' for the one `ray start` made here); default: start Ray here")
    ap.add_argument("--num-cpus", type=int, help="CPUs of the Ray started here (default: all)")
    ap.add_argument("--cpus-per-trial", type=float, default=1, help="CPUs each trial reserves (default 1)")
    args = ap.parse_args(argv)

    trials: List[batch.Trial] = [batch.Trial(*t, skeleton=args.skeleton) for t in args.trial]
    for session in args.sessions:
        trials += session_trials(session, args.format, args.skeleton)
    if not trials:
        ap.error("no trials: give session folders or --trial CALIB DETECTIONS OUT")

    import ray

    if args.address:
        ray.init(address=args.address)  # a cluster: run() uses it and leaves it running
    write_options = dict(fps=args.fps)
    if args.trc_m_y_up:
        write_options.update(trc_units="m", trc_y_up=True)
    summary = batch.run(
        trials,
        model=args.model,
        track=args.track,
        smooth=args.smooth,
        fps=args.fps,
        write_options=write_options,
        num_cpus=args.num_cpus,
        cpus_per_trial=args.cpus_per_trial,
        ray_init=dict(include_dashboard=False),
    )
    print(summary)
    return 1 if summary.failures else 0


if __name__ == "__main__":
    sys.exit(main())
