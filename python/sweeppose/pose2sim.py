"""Pose2Sim's triangulation step, done by the plane sweep.

``triangulate(trial_dir)`` reads a Pose2Sim trial as Pose2Sim lays it out (the
``Config.toml`` files of session, participant and trial; the session's
calibration folder; the trial's ``pose/`` OpenPose JSON) and writes
``pose-3d/*.trc`` named as Pose2Sim's triangulation names them, so that
``Pose2Sim.filtering()``, ``markerAugmentation()`` and ``kinematics()`` run on
them unchanged. The same as ``sweeppose pose2sim TRIAL_DIR``.
"""

from __future__ import annotations

import os
from typing import Any, Optional, Union

from ._sweeppose import Options, Pose2SimTrial

__all__ = ["Pose2SimTrial", "triangulate"]


def triangulate(
    trial_dir: Union[str, "os.PathLike[str]"],
    model: Optional[str] = "generic",
    *,
    options: Optional[Options] = None,
    fps: Optional[float] = None,
    min_track_frames: Optional[int] = None,
    out_dir: Optional[Union[str, "os.PathLike[str]"]] = None,
    **kwargs: Any,
) -> dict:
    """Triangulates a Pose2Sim trial folder into its ``pose-3d/`` TRC files.

    The library's workflow (``Pose2SimTrial.triangulate``), the one
    ``sweeppose pose2sim`` runs: the same options give the same files.

    Args:
        trial_dir: the trial folder (with ``pose/``).
        model: as ``Pipeline`` takes it (default: the shipped generic model).
        options: an ``Options`` to start from (default: the library's: people
            tracked and each track smoothed over the trial).
        fps: the frame rate, Hz (default: the settings' ``frame_rate``; 30
            where that is 'auto').
        min_track_frames: poses a track needs to be written as a person
            (default: half the trial's frames); shorter ones are listed in
            the result's "left_out".
        out_dir: where to write (default: the trial's ``pose-3d/``).
        **kwargs: further options by name, as ``Pipeline`` takes them
            (``fusion_threshold``, ``kernel``, ``refine``, ...).

    Returns:
        dict: "trial" (the ``Pose2SimTrial``), "frames", "persons" (a dict
        per file: "track_id", "frames", "file", "missing_markers",
        "interpolated", "filled", "empty"; see ``Pose2SimTrial.write_trcs``),
        "left_out" ([(track_id, frames, duplicate_of)]), "fps".

    Raises:
        sweeppose.Error: a setting, the calibration, the detections or an
            option are wrong (the message names the file and the place).
        OSError: a file cannot be read or written.
    """
    trial = Pose2SimTrial(trial_dir)
    written = trial.triangulate(
        model, options=options, fps=fps, min_track_frames=min_track_frames, out_dir=out_dir, **kwargs
    )
    written["trial"] = trial
    return written
