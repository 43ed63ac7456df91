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

from ._sweeppose import Pipeline, Pose2SimTrial, Rig, read_detections

__all__ = ["Pose2SimTrial", "triangulate"]


def triangulate(
    trial_dir: Union[str, "os.PathLike[str]"],
    model: Optional[str] = "generic",
    *,
    fps: Optional[float] = None,
    min_track_frames: Optional[int] = None,
    out_dir: Optional[Union[str, "os.PathLike[str]"]] = None,
    **options: Any,
) -> dict:
    """Triangulates a Pose2Sim trial folder into its ``pose-3d/`` TRC files.

    Args:
        trial_dir: the trial folder (with ``pose/``).
        model: as ``Pipeline`` takes it (default: the shipped generic model).
        fps: the frame rate, Hz (default: the settings' ``frame_rate``; 30
            where that is 'auto').
        min_track_frames: poses a track needs to be written as a person
            (default: half the trial's frames); shorter ones are listed in
            the result's "left_out".
        out_dir: where to write (default: the trial's ``pose-3d/``).
        **options: further ``Pipeline`` keyword options (``fusion_threshold``,
            ``kernel``, tracking settings, ...); tracking is always on, and
            ``refine`` is on unless given (as ``sweeppose pose2sim``, whose
            ``--no-refine`` is ``refine=False``).

    Returns:
        dict: "trial" (the ``Pose2SimTrial``), "frames", "persons" (a dict
        per file: "track_id", "frames", "file", "missing_markers",
        "interpolated", "filled", "empty"; see ``Pose2SimTrial.write_trcs``),
        "left_out" ([(track_id, frames, duplicate_of)]), "fps".

    Raises:
        sweeppose.Error: a setting, the calibration or the detections are
            wrong (the message names the file and the place).
        OSError: a file cannot be read or written.
    """
    trial = Pose2SimTrial(trial_dir)
    rig = Rig.load(trial.calibration)
    frames_range = None
    if trial.frame_range is not None:
        start, end = trial.frame_range
        frames_range = (start, end - 1)
    frames = read_detections(trial.pose_dir, rig, skeleton=trial.skeleton, frames=frames_range)
    options["track"] = True
    options.setdefault("refine", True)
    # The detector's own joints (heels, toes, neck, head): Pose2Sim's markers.
    results = Pipeline(rig, model=model, **options).run(frames, output_skeleton="input")
    written = trial.write_trcs(results, fps=fps, min_track_frames=min_track_frames, out_dir=out_dir)
    written["trial"] = trial
    written["frames"] = len(results)
    return written
