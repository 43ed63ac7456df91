"""sweeppose: multi-view multi-person 3D human pose by plane sweep stereo.

Calibrated 2D detections in (numpy arrays, or any detections format the
``sweeppose`` command reads), fused 3D poses out (COCO-17, world millimetres)::

    import numpy as np, sweeppose as sp
    rig = sp.Rig.load("Calib.toml")
    pipe = sp.Pipeline(rig, model="generic")
    out = pipe.estimate({"cam01": kp1, "cam02": kp2}, skeleton="body25")
    out.poses        # (P, 17, 4): x, y, z (mm), confidence
    frames = sp.read_detections("pose/", rig, skeleton="body25")
    sp.write("poses.jsonl", pipe.run(frames))
    sp.pose2sim.triangulate("Session/Participant/Trial")  # pose-3d/*.trc for Pose2Sim
    cal = sp.calibrate(rig, "pose/", skeleton="body25")  # camera poses from the people
    cal.rig.save("Calib_found.toml"); cal.report["cameras"]

The work is done by the Rust library (``sweeppose-core``, ``sweeppose-io``,
``sweeppose-calib``)
through the extension module ``sweeppose._sweeppose``. Errors:
``sweeppose.Error`` (a ``ValueError``) for bad values and file content,
``OSError`` for files that cannot be read or written. See docs/python.md.

``sweeppose.batch`` runs many trials as Ray tasks (``pip install sweeppose[ray]``);
it is imported on first use, and Ray only when ``batch.run`` is called.
"""

import numpy as _numpy  # noqa: F401  (the extension needs numpy loaded; a clear ImportError first)

from ._sweeppose import (
    MODELS,
    SKELETONS,
    Calibration,
    Detections,
    Error,
    Frame,
    Frame3d,
    Options,
    Pipeline,
    Pose2SimTrial,
    Rig,
    Stream,
    __version__,
    calibrate,
    check_calibration,
    kernels,
    read_detections,
    read_poses,
    write,
)
from . import pose2sim  # noqa: F401  (sp.pose2sim without a separate import)

__all__ = [
    "MODELS",
    "SKELETONS",
    "Calibration",
    "Detections",
    "Error",
    "Frame",
    "Frame3d",
    "Options",
    "Pipeline",
    "Pose2SimTrial",
    "Rig",
    "Stream",
    "__version__",
    "calibrate",
    "check_calibration",
    "kernels",
    "read_detections",
    "read_poses",
    "write",
]


def __getattr__(name: str):
    """``sweeppose.batch`` on first use (PEP 562), so ``import sweeppose`` stays as light."""
    if name == "batch":
        import importlib

        return importlib.import_module(".batch", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
