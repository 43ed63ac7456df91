"""Pose2Sim's filtering and kinematics (OpenSim scaling + inverse kinematics)
on the TRC files in a trial's pose-3d/ folder, headless, and the marker
errors OpenSim reports for each file.

Needs: ``pip install pose2sim`` (0.10.49 was used: it brings OpenSim 4.6;
about 5 minutes on the 2-core machine). Typical use, on a copy of a trial:

    sweeppose pose2sim TRIAL            # writes TRIAL/pose-3d/*.trc
    python examples/python/pose2sim_kinematics.py TRIAL

It prints one line per TRC file: frames solved and the inverse-kinematics
marker RMS (mean over frames, mm), from OpenSim's log. Run it the same way on
a copy of the trial holding Pose2Sim's own triangulation to compare.
"""

from __future__ import annotations

import argparse
import copy
import os
import re
import statistics
import sys
import tomllib
from pathlib import Path

# Pose2Sim's filtering opens plot windows through Qt unless told otherwise.
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
os.environ.setdefault("MPLBACKEND", "Agg")


def merged_config(trial: Path) -> dict:
    """The session's, participant's and trial's Config.toml, inner keys
    overriding outer ones table by table (as Pose2Sim merges them)."""

    def merge(into: dict, new: dict) -> dict:
        for k, v in new.items():
            if isinstance(v, dict) and isinstance(into.get(k), dict):
                merge(into[k], v)
            else:
                into[k] = copy.deepcopy(v)
        return into

    config: dict = {}
    for level in reversed([trial, trial.parent, trial.parent.parent]):
        f = level / "Config.toml"
        if f.is_file():
            with open(f, "rb") as fh:
                merge(config, tomllib.load(fh))
    config.setdefault("project", {})["project_dir"] = str(trial.resolve())
    filt = config.setdefault("filtering", {})
    filt["display_figures"] = False
    filt["save_filt_plots"] = False
    # One OpenSim run at a time, so that its log reads file by file.
    config.setdefault("kinematics", {})["parallel_workers_kinematics"] = 1
    return config


RMS = re.compile(r"marker error: RMS = ([0-9.eE+-]+)")
SCALED = re.compile(r"Loaded model \S+ from file (\S+)\.osim")


def marker_errors(log: Path) -> dict[str, list[float]]:
    """Per inverse-kinematics run in OpenSim's log, keyed by the scaled model's
    file stem (the TRC file's), the per-frame marker RMS (m)."""
    runs: dict[str, list[float]] = {}
    model = None
    for line in log.read_text(errors="replace").splitlines():
        m = SCALED.search(line)
        if m:
            model = Path(m.group(1)).name
            continue
        m = RMS.search(line)
        if m and model is not None:
            runs.setdefault(model, []).append(float(m.group(1)))
    return runs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trial", type=Path, help="a trial folder with pose-3d/*.trc")
    args = ap.parse_args()
    from Pose2Sim import Pose2Sim

    config = merged_config(args.trial)
    Pose2Sim.filtering(config)
    Pose2Sim.kinematics(config)
    kin = args.trial / "kinematics"
    runs = marker_errors(kin / "opensim_logs.txt")
    mots = sorted(kin.glob("*.mot"))
    print(f"{len(mots)} .mot files in {kin}")
    for mot in mots:
        rms = runs.get(mot.stem, [])
        if rms:
            print(f"{mot.name}: {len(rms)} frames, marker RMS {1000 * statistics.mean(rms):.1f} mm")
        else:
            print(f"{mot.name}: no marker errors in the log")
    return 0


if __name__ == "__main__":
    sys.exit(main())
