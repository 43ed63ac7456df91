"""Type stubs of the extension module `sweeppose._sweeppose` (re-exported by `sweeppose`).

Shapes: keypoints in are (N, K, 3) float32/float64 (x, y in pixels, confidence; K the
joints of the skeleton); poses out are (P, 17, 4) float64 (x, y, z in world mm,
confidence; COCO-17 order), or (P, K, 4) in the input's joint set with
Pipeline.run(..., output_skeleton="input").
"""

import os
from typing import Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, TypedDict, Union

from typing_extensions import Unpack

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Keypoints = Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]
_Views = Mapping[str, _Keypoints]

MODELS: List[str]
"""The shipped models, built into the package: "generic", "shelf", "campus"."""
SKELETONS: List[str]
"""The detector joint sets keypoints can come in: "coco17", "coco18", "body25", "body25b", "halpe26"."""
__version__: str
"""The package version (the Rust workspace's)."""

class Error(ValueError):
    """A bad value, argument or file content; the message is the Rust library's (file and place)."""

class _RigArrays(TypedDict):
    """What Rig.to_arrays gives: Rig.from_arrays's arguments."""

    names: List[str]
    K: npt.NDArray[np.float64]
    dist: npt.NDArray[np.float64]
    R: npt.NDArray[np.float64]
    t: npt.NDArray[np.float64]
    image_size: npt.NDArray[np.int64]
    fisheye: List[bool]

class Rig:
    """A calibrated camera rig: the cameras' names, intrinsics, distortion and poses in world mm."""

    @staticmethod
    def load(
        path: _Path,
        *,
        format: Optional[str] = None,
        image_size: Optional[Tuple[int, int]] = None,
        panoptic_cameras: Optional[Sequence[str]] = None,
        panoptic_keep_axes: bool = False,
        yaml_unit: Optional[str] = None,
        max_cameras: Optional[int] = None,
    ) -> "Rig":
        """Reads a calibration of any format the CLI reads, decided by content.

        Raises OSError when the file cannot be read, sweeppose.Error when its content is wrong.
        """
    @staticmethod
    def from_arrays(
        names: Sequence[str],
        K: npt.ArrayLike,
        dist: Union[npt.ArrayLike, Sequence[Sequence[float]]],
        R: npt.ArrayLike,
        t: npt.ArrayLike,
        image_size: npt.ArrayLike,
        *,
        fisheye: Optional[Sequence[bool]] = None,
    ) -> "Rig":
        """A rig from arrays in OpenCV's convention x_cam = R X + t (t in mm), n cameras.

        K (n, 3, 3) px; dist (n, 5) [k1, k2, p1, p2, k3], (n, 4), or a list of n rows of
        4 or 5 (a fisheye camera's: [k1, k2, k3, k4], a fifth must be 0); R (n, 3, 3)
        camera from world (a rotation to 1e-3, snapped to the nearest); t (n, 3) mm;
        image_size (n, 2) (width, height); fisheye: n flags (default all False).
        Raises sweeppose.Error naming the argument and camera for a bad shape or value.
        """
    def save(self, path: _Path, *, format: Optional[str] = None) -> str:
        """Writes the calibration; returns the format written ("pose2sim", "voxelpose", "opencv-yaml").

        By extension: .toml Pose2Sim TOML (metres), .json VoxelPose JSON (mm), a folder, a
        path without extension or a path named intri.yml/extri.yml: EasyMocap intri.yml +
        extri.yml in that folder; any other .yml/.yaml path: one file with both key sets. Raises OSError when a file cannot be written, sweeppose.Error when
        the format cannot hold a camera (fisheye outside TOML, skew in JSON); then nothing
        is written.
        """
    def to_arrays(self) -> "_RigArrays":
        """The arguments of from_arrays: Rig.from_arrays(**rig.to_arrays()) is the same rig."""
    @property
    def K(self) -> npt.NDArray[np.float64]:
        """(n, 3, 3) camera matrices [[fx, s, cx], [0, fy, cy], [0, 0, 1]], px."""
    @property
    def dist(self) -> npt.NDArray[np.float64]:
        """(n, 5) distortion [k1, k2, p1, p2, k3]; a fisheye camera's [k1, k2, k3, k4, 0]."""
    @property
    def fisheye(self) -> List[bool]:
        """Per camera, whether its lens is OpenCV's fisheye model."""
    @property
    def R(self) -> npt.NDArray[np.float64]:
        """(n, 3, 3) rotations, camera from world (x_cam = R X + t)."""
    @property
    def t(self) -> npt.NDArray[np.float64]:
        """(n, 3) translations in mm (t = -R C)."""
    @property
    def cameras(self) -> List[str]:
        """The camera names, in rig order."""
    @property
    def format(self) -> Optional[str]:
        """The format the file was read as ("voxelpose", "panoptic", "opencv-yaml", "pose2sim"); None from arrays."""
    @property
    def notes(self) -> List[str]:
        """What the reader had to decide (e.g. an estimated image size)."""
    @property
    def warnings(self) -> List[str]:
        """Problems of the rig's geometry that do not stop it."""
    @property
    def image_sizes(self) -> List[Tuple[int, int]]:
        """Each camera's (width, height) in pixels, in rig order."""
    @property
    def centers(self) -> List[List[float]]:
        """Each camera's centre in world mm, in rig order."""
    def __len__(self) -> int: ...
    def __contains__(self, name: str) -> bool: ...

class Frame:
    """One frame of 2D detections as read: per camera of the rig, COCO-17 poses."""

    @property
    def number(self) -> int:
        """The frame number the input gives."""
    @property
    def views(self) -> Dict[str, npt.NDArray[np.float64]]:
        """Camera name -> (N, 17, 3) float64 keypoints, every camera of the rig in order."""
    def __len__(self) -> int: ...

class Detections(Sequence[Frame]):
    """The frames of a detections file or folder, in frame order (a sequence of Frame)."""

    @property
    def source_skeleton(self) -> str:
        """The joint set found in the input (poses are converted to COCO-17)."""
    @property
    def camera_map(self) -> List[Tuple[str, str]]:
        """Input names (folders, keys) -> rig camera names, as used."""
    @property
    def cameras(self) -> List[str]:
        """The rig's camera names the frames are laid out for."""
    @property
    def numbers(self) -> List[int]:
        """The frame numbers, in order."""
    def __len__(self) -> int: ...
    def __getitem__(self, index: int) -> Frame: ...  # type: ignore[override]
    def __iter__(self) -> Iterator[Frame]: ...

class Frame3d:
    """One frame's 3D poses, as Pipeline.estimate and Pipeline.run return them."""

    @property
    def number(self) -> int:
        """The frame number."""
    @property
    def poses(self) -> npt.NDArray[np.float64]:
        """(P, J, 4) float64: x, y, z in world mm and confidence, in `skeleton`'s order (J = 17 for COCO-17; a new array each time)."""
    @property
    def skeleton(self) -> str:
        """The poses' joint set: "coco17", or the input's with run(output_skeleton="input")."""
    @property
    def scores(self) -> npt.NDArray[np.float64]:
        """(P,) float64: each pose's score in [0, 1]."""
    @property
    def track_ids(self) -> List[Optional[int]]:
        """Each pose's track id when tracked and confirmed, else None (run labels a
        track from its first sighting, a stream from its confirmation on)."""
    def __len__(self) -> int: ...

class _PipelineOptions(TypedDict, total=False):
    """The options Pipeline takes by keyword: Options' fields but the model (Pipeline's
    second argument). Their defaults are the library's: Options().to_dict()."""

    method: str
    fast: bool
    depth_planes: Optional[int]
    relative_planes: Optional[int]
    score_function: Optional[str]
    sigmas: Optional[Tuple[float, float]]
    depth_range: Optional[Tuple[float, float]]
    fusion_threshold: Optional[float]
    min_views: Optional[int]
    refine: Optional[bool]
    joint_views: Optional[int]
    reference_views: Optional[int]
    target_views: Optional[int]
    kernel: Optional[str]
    track: bool
    track_max_distance: float
    track_birth: int
    track_max_gap: int
    smooth: bool
    smooth_min_cutoff: float
    smooth_beta: float
    smooth_d_cutoff: float
    smooth_offline: Optional[bool]
    smooth_accel: Optional[float]
    smooth_noise: Optional[float]
    limb_lengths: bool
    fps: float
    output_skeleton: str

class _Options(_PipelineOptions, total=False):
    """Every field of Options."""

    model: Optional[_Path]

class Options:
    """The method's options, the library's own (`sweeppose_core::Options`): each a keyword
    of the same name as the command line's flag (with _ for -). Defaults are the
    library's, not restated here: Options().to_dict() lists them."""

    def __init__(self, **kwargs: Unpack[_Options]) -> None: ...
    def to_dict(self) -> Dict[str, object]:
        """Every option and its value."""
    def replace(self, **kwargs: Unpack[_Options]) -> "Options":
        """These options with some changed."""
    def check(self) -> None:
        """Raises Error for what a Pipeline would refuse."""

class Pipeline:
    """The method set up for one rig: 2D detections per camera in, fused 3D poses out.

    model: "generic" (default), "shelf", "campus", a model file's path, or None
    (learning-free). options: an Options to start from; the keywords are Options'
    (the command line's flags); the same options give the same poses as `sweeppose infer`.
    By default run tracks people and smooths each track over the run, as infer does.
    """

    def __init__(
        self,
        rig: Rig,
        model: Union[str, "os.PathLike[str]", None] = "generic",
        *,
        options: Optional[Options] = None,
        **kwargs: Unpack[_PipelineOptions],
    ) -> None: ...
    def estimate(
        self, views: Union[_Views, Frame], *, skeleton: Optional[str] = None, frame: Optional[int] = None
    ) -> Frame3d:
        """One frame: camera name -> (N, K, 3) keypoints of `skeleton`, or a Frame; untracked."""
    def run(
        self,
        frames: Union[Detections, Sequence[Union[Frame, _Views]]],
        *,
        skeleton: Optional[str] = None,
        output_skeleton: Optional[str] = None,
    ) -> List[Frame3d]:
        """Every frame, in parallel with the GIL released, then tracked and smoothed in order (by default);
        output_skeleton="input" keeps Detections' own joint set (default "coco17", unless the
        pipeline was given output_skeleton)."""
    def stream(
        self, *, max_latency_ms: Optional[float] = None, max_poses_per_view: Optional[int] = None
    ) -> "Stream":
        """A live stream: push frames one at a time, tracked over the pushes when the pipeline tracks.
        Refused for a pipeline given smooth_offline=True (it needs the whole run); by default
        a stream leaves run's offline smoothing out. A frame's work is bounded: at most
        max_poses_per_view poses of a view (default 100, the most confident), and within
        max_latency_ms the fast model, then fewer poses; Stream.dropped says what was left out."""
    @property
    def rig(self) -> Rig:
        """The rig this pipeline runs on."""
    @property
    def cameras(self) -> List[str]:
        """The rig's camera names, in rig order."""
    @property
    def method(self) -> str:
        """"sweep" (a model), "learning-free" or "triangulation", as method= takes it."""
    @property
    def model(self) -> Optional[str]:
        """The model's name or path; None without one."""
    @property
    def options(self) -> Dict[str, object]:
        """Every option the pipeline was made with (as Options().to_dict())."""
    @property
    def kernel(self) -> str:
        """The inference engine's kernel in use."""
    @property
    def tracking(self) -> bool:
        """Whether run tracks people over frames."""
    @property
    def config(self) -> Optional[Dict[str, object]]:
        """The sweep's settings (None for the triangulation baseline)."""

class Stream:
    """A live stream through a Pipeline (Pipeline.stream()): frames pushed one at a time.

    Tracked over the pushes when the pipeline tracks: pushing a sequence frame by frame
    gives what Pipeline.run gives for it. Frame numbers: frame= if given, else a Frame's
    own, else one more than the frame before (0 first).
    """

    def push(
        self, views: Union[_Views, Frame], *, skeleton: Optional[str] = None, frame: Optional[int] = None
    ) -> Frame3d:
        """The next frame (as Pipeline.estimate takes it), estimated with the GIL released and tracked."""
    @property
    def frames_pushed(self) -> int:
        """The number of frames pushed so far (refused frames not counted)."""
    @property
    def next_frame(self) -> int:
        """The number the next push of a dict without frame= gets."""
    @property
    def dropped(self) -> Dict[str, object]:
        """What the last frame left out: {"fast_model": bool, "poses": {camera: n}, "planned_ms": float | None}."""
    @property
    def pipeline(self) -> Pipeline:
        """The Pipeline the frames go through."""

class Pose2SimTrial:
    """A Pose2Sim trial folder: its merged Config.toml settings, calibration and pose/ folder."""

    def __init__(self, path: _Path) -> None: ...
    @property
    def dir(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def configs(self) -> List[str]: ...
    @property
    def calibration(self) -> str: ...
    @property
    def pose_dir(self) -> str: ...
    @property
    def pose_model(self) -> str:
        """`pose.pose_model` as the settings spell it ("BODY_25B")."""
    @property
    def skeleton(self) -> str:
        """The joint set of `pose_model`, as `read_detections` takes it ("body25b")."""
    @property
    def frame_rate(self) -> Optional[float]: ...
    @property
    def frame_range(self) -> Optional[Tuple[int, int]]: ...
    @property
    def multi_person(self) -> bool: ...
    @property
    def notes(self) -> List[str]: ...
    def write_trcs(
        self,
        results: Sequence[Frame3d],
        *,
        fps: Optional[float] = None,
        min_track_frames: Optional[int] = None,
        out_dir: Optional[_Path] = None,
    ) -> Dict[str, object]:
        """Writes tracked results as the trial's Pose2Sim TRC files (pose-3d/<trial>_P<n>_<first>-<last>.trc)."""
    def triangulate(
        self,
        model: Union[str, "os.PathLike[str]", None] = "generic",
        *,
        options: Optional[Options] = None,
        fps: Optional[float] = None,
        min_track_frames: Optional[int] = None,
        out_dir: Optional[_Path] = None,
        **kwargs: object,
    ) -> Dict[str, object]:
        """Pose2Sim's triangulation step on this trial (what `sweeppose pose2sim` runs); kwargs: Options'."""

def read_detections(
    path: _Path,
    rig: Rig,
    *,
    skeleton: Optional[str] = None,
    format: Optional[str] = None,
    camera_map: Optional[Sequence[Tuple[str, str]]] = None,
    coco_pattern: Optional[str] = None,
    frames: Optional[Tuple[int, int]] = None,
    max_persons: Optional[int] = None,
) -> Detections:
    """Reads 2D detections of any format the CLI reads, for `rig`."""

def read_poses(path: _Path) -> List[Frame3d]:
    """Reads 3D poses back from a sweeppose JSON Lines file."""

def write(
    path: _Path,
    results: Union[Frame3d, Sequence[Frame3d]],
    *,
    fps: Optional[float] = None,
    trc_units: Optional[str] = None,
    trc_y_up: Optional[bool] = None,
    trc_pose2sim_markers: bool = False,
    per_track: Optional[bool] = None,
) -> List[str]:
    """Writes 3D poses by the extension of `path` (.jsonl, .csv, .trc, .c3d); returns the files written."""

class _CameraReport(TypedDict):
    """One camera's figures in a calibration report."""

    name: str
    median_px: Optional[float]
    """Median reprojection error of its joints, px (None: no joints)."""
    p90_px: Optional[float]
    inlier_joints: int
    joints: int
    frames: int
    time_offset_frames: int
    """Its frame n + offset shows the first camera's frame n (0 without sync)."""
    focal_scale: float
    """Its focal length as solved over the starting one (1 without refine_focal)."""
    focal_sigma: Optional[float]
    """With refine_focal: the standard deviation of focal_scale (a lower bound on its error)."""
    poses: int
    poses_explained: int
    """Its poses that belong to a person triangulated with other cameras."""

class _StageSeconds(TypedDict):
    pairs: float
    placement: float
    adjustment: float

class _PairReport(TypedDict):
    """One camera pair's relative pose as RANSAC found it."""

    cameras: List[str]
    inlier_joints: int
    person_matches: int
    median_px: Optional[float]

class _CalibrationReport(TypedDict):
    """A calibration's report: `sweeppose calibrate --report`'s JSON."""

    cameras: List[_CameraReport]
    pairs: List[_PairReport]
    seed: List[str]
    people: int
    frames: int
    scale_from: str
    world_frame: str
    adjustment_rounds: int
    seconds: _StageSeconds
    limit_px: float
    """The median reprojection error (px) above which a camera fails."""
    min_explained: float
    """The share of its poses below which a camera fails."""
    warnings: List[str]

class _CalibrationOptions(TypedDict):
    """Calibration.options: calibrate's keywords as used, defaults filled in."""

    person_height: Optional[float]
    distance: Optional[Tuple[str, str, float]]
    min_confidence: float
    hypotheses: int
    seed: int
    refine: bool
    refine_focal: bool
    sync: Optional[int]

_DetectionsArg = Union[_Path, Detections, Sequence[Union[Frame, _Views]]]

class Calibration:
    """What calibrate found: the rig (the start's cameras, poses solved, world mm) and its report.

    ok: every camera's median reprojection error within report["limit_px"] and at least
    report["min_explained"] of its poses explained; only
    calibrate(..., check=False) returns one that is not (error then says why).
    """

    @property
    def rig(self) -> Rig:
        """The rig found: the starting rig's names and intrinsics, the camera poses solved."""
    @property
    def report(self) -> _CalibrationReport:
        """The report as a dict (a new one each access), as `sweeppose calibrate --report` writes it."""
    @property
    def ok(self) -> bool:
        """Whether every camera's median error is within the report's limit_px."""
    @property
    def error(self) -> Optional[str]:
        """Why the calibration is not trusted (naming the worst camera), or None when ok."""
    @property
    def options(self) -> "_CalibrationOptions":
        """The keywords it was made with, defaults filled in (the library's)."""

def calibrate(
    rig: Rig,
    detections: _DetectionsArg,
    *,
    person_height: Optional[float] = None,
    distance: Optional[Tuple[str, str, float]] = None,
    min_confidence: Optional[float] = None,
    hypotheses: Optional[int] = None,
    seed: Optional[int] = None,
    refine: bool = False,
    refine_focal: bool = False,
    sync: Optional[int] = None,
    check: bool = True,
    skeleton: Optional[str] = None,
) -> Calibration:
    """Every camera's pose from the people in the detections, no board (`sweeppose calibrate`).

    The rig gives the intrinsics; its poses are used only with refine=True. Keywords and
    defaults are the command's; None is the library's default (CalibrateOptions::default(),
    not restated here; Calibration.options lists the values used): person_height
    (metres, 0.5 to 2.5) or distance=(cam_a, cam_b, metres) set the scale; refine goes with
    neither; refine_focal=True also refines each camera's focal length (the report's
    focal_scale); sync=N also solves each camera's frame offset within N frames (the report's
    time_offset_frames). The same request gives the same rig as the command. Raises sweeppose.Error for
    a bad argument (named), input that cannot give a rig, and, with check=True (default),
    residuals past the limit naming the worst camera; check=False returns the Calibration
    with ok False instead. detections: a path, Detections, or Frames / dicts as Pipeline.run.
    """

def check_calibration(
    rig: Rig,
    detections: _DetectionsArg,
    *,
    min_confidence: Optional[float] = None,
    skeleton: Optional[str] = None,
) -> _CalibrationReport:
    """How well `rig` as it is explains the detections: the report calibrate gives, for these
    poses held (large residuals do not raise; compare median_px with limit_px)."""

def kernels() -> List[str]:
    """The inference engine's kernels this CPU can run."""
