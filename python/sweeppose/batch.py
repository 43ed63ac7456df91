"""Many trials at once on a Ray cluster: one Ray task per trial (``pip install sweeppose[ray]``).

A trial is a calibration, its detections and the file to write::

    import sweeppose as sp
    from sweeppose import batch

    summary = batch.run(
        [
            batch.Trial("s01/Calib.toml", "s01/pose", "s01/poses.jsonl", skeleton="body25b"),
            ("s02/Calib.toml", "s02/pose", "s02/poses.trc"),              # a tuple
            {"calibration": "s03/Calib.toml", "detections": "s03/pose",    # a dict
             "output": "s03/poses.csv", "options": {"track": False}},
        ],
        model="generic", fusion_threshold=150.0,     # Pipeline options for every trial
    )
    print(summary)            # a table: trial, frames, poses, seconds, files or the error
    summary.failures          # the trials that failed, each with its error message

Each task does what a script would do by hand: ``Rig.load(calibration)``,
``read_detections(detections, rig, skeleton=...)``, ``Pipeline(rig, model=...,
**options).run(frames)`` and ``write(output, results)``; the same options give the
same files, byte for byte. Ray does the distribution: the trials run wherever the
cluster ``ray.init()`` connects to has a free CPU. A trial that fails (a missing file,
a bad calibration, a bad option) is reported in the summary with its error's type and
message (the Rust library's message names the file and the place) and does not stop
the others.

Paths are made absolute on the driver; on a cluster of several machines they must name
the same files on every node (a shared file system), and ``sweeppose`` must be
installed on every node (or given through Ray's ``runtime_env``).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field, fields
from typing import (
    Any,
    Dict,
    Iterable,
    Iterator,
    List,
    Mapping,
    Optional,
    Sequence,
    Union,
)

__all__ = ["BatchError", "Summary", "Trial", "TrialResult", "run"]

_Path = Union[str, "os.PathLike[str]"]

_RAY_MISSING = (
    "sweeppose.batch needs Ray: pip install sweeppose[ray] (or pip install 'ray>=2.9')"
)


@dataclass
class Trial:
    """One trial: a calibration, its 2D detections and the output file.

    calibration: any calibration ``Rig.load`` reads. detections: any detections file
    or folder ``read_detections`` reads. output: the file to write, by extension
    (.jsonl, .csv, .trc; a TRC of tracked results is one file per track); its folder is
    made when missing. skeleton: the detector's joint set (``read_detections``'
    ``skeleton``). name: the trial's name in the summary (default: the output's stem,
    or its parent folder's name when the stem is not unique). options: ``Pipeline``
    keyword options for this trial, over those given to ``run`` (``model`` included).
    rig_options, read_options, write_options: keyword options of ``Rig.load``,
    ``read_detections`` and ``write`` for this trial, over those given to ``run``.
    """

    calibration: _Path
    detections: _Path
    output: _Path
    skeleton: Optional[str] = None
    name: Optional[str] = None
    options: Mapping[str, Any] = field(default_factory=dict)
    rig_options: Mapping[str, Any] = field(default_factory=dict)
    read_options: Mapping[str, Any] = field(default_factory=dict)
    write_options: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, value: Union["Trial", Mapping[str, Any], Sequence[Any]]) -> "Trial":
        """A Trial from a Trial, a dict of its fields, or a tuple
        ``(calibration, detections, output[, skeleton])``."""
        if isinstance(value, Trial):
            return value
        if isinstance(value, Mapping):
            known = {f.name for f in fields(cls)}
            unknown = sorted(set(value) - known)
            if unknown:
                raise TypeError(
                    f"trial {dict(value)!r}: unknown field(s) {', '.join(unknown)}; "
                    f"a trial has {', '.join(f.name for f in fields(cls))}"
                )
            missing = [k for k in ("calibration", "detections", "output") if k not in value]
            if missing:
                raise TypeError(f"trial {dict(value)!r}: missing {', '.join(missing)}")
            return cls(**value)
        if isinstance(value, (tuple, list)) and 3 <= len(value) <= 4:
            return cls(*value)
        raise TypeError(
            "a trial is a sweeppose.batch.Trial, a dict of its fields, or a tuple "
            f"(calibration, detections, output[, skeleton]), not {value!r}"
        )


@dataclass
class TrialResult:
    """What became of one trial.

    ok: whether it ran through and wrote its files. frames: the frames read. persons:
    the poses written (over all frames). seconds: the task's time on its worker (load,
    read, run, write). files: the files written. error_type, error: the exception's
    type name and message when it failed (for a ``sweeppose.Error`` the Rust library's
    message, naming the file and the place). warnings: the rig's geometry warnings.
    node: the address of the node that ran it.
    """

    trial: Trial
    name: str
    ok: bool
    frames: int = 0
    persons: int = 0
    seconds: float = 0.0
    files: List[str] = field(default_factory=list)
    error_type: Optional[str] = None
    error: Optional[str] = None
    warnings: List[str] = field(default_factory=list)
    node: Optional[str] = None

    @property
    def message(self) -> str:
        """``"Type: message"`` for a failure, "" otherwise."""
        return f"{self.error_type}: {self.error}" if not self.ok else ""


@dataclass
class Summary:
    """The trials of one ``run``, in the order given, with totals and the failures.

    ``str(summary)`` is a table (a trial's files, or its error); ``summary.failures`` the failed trials;
    ``summary.raise_for_failures()`` raises ``BatchError`` when there are any.
    """

    results: List[TrialResult]
    seconds: float
    """The run's wall time on the driver (Ray start included when ``run`` started it)."""

    @property
    def failures(self) -> List[TrialResult]:
        """The trials that failed, each with ``error_type`` and ``error``."""
        return [r for r in self.results if not r.ok]

    @property
    def succeeded(self) -> List[TrialResult]:
        """The trials that wrote their files."""
        return [r for r in self.results if r.ok]

    @property
    def ok(self) -> bool:
        """Whether every trial succeeded."""
        return not self.failures

    @property
    def frames(self) -> int:
        """Frames over all trials that succeeded."""
        return sum(r.frames for r in self.succeeded)

    @property
    def persons(self) -> int:
        """Poses written over all trials."""
        return sum(r.persons for r in self.succeeded)

    @property
    def files(self) -> List[str]:
        """Every file written, trial by trial."""
        return [f for r in self.succeeded for f in r.files]

    def __len__(self) -> int:
        return len(self.results)

    def __iter__(self) -> Iterator[TrialResult]:
        return iter(self.results)

    def __getitem__(self, index: int) -> TrialResult:
        return self.results[index]

    def raise_for_failures(self) -> None:
        """Raises ``BatchError`` (with this summary) when a trial failed."""
        if self.failures:
            raise BatchError(self)

    def __str__(self) -> str:
        rows = [("trial", "frames", "poses", "seconds", "result")]
        for r in self.results:
            if not r.ok:
                result = f"FAILED {r.message}"
            elif len(r.files) > 2:  # a TRC per track: the first, and how many more
                result = f"{r.files[0]} (+{len(r.files) - 1} more)"
            else:
                result = ", ".join(r.files)
            rows.append((r.name, str(r.frames), str(r.persons), f"{r.seconds:.2f}", result))
        widths = [max(len(row[i]) for row in rows) for i in range(4)]
        lines = []
        for row in rows:
            cells = [row[0].ljust(widths[0])] + [row[i].rjust(widths[i]) for i in (1, 2, 3)]
            lines.append("  ".join(cells + [row[4]]).rstrip())
        lines.insert(1, "  ".join("-" * w for w in widths) + "  " + "-" * 6)
        n_failed = len(self.failures)
        lines.append(
            f"{len(self.results)} trials: {len(self.results) - n_failed} written, "
            f"{n_failed} failed; {self.frames} frames, {self.persons} poses, "
            f"{self.seconds:.1f} s"
        )
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"<sweeppose.batch.Summary: {len(self.results)} trials, "
            f"{len(self.failures)} failed, {self.persons} poses>"
        )


class BatchError(RuntimeError):
    """Some trials failed (``run(..., raise_on_failure=True)``); ``.summary`` has them all."""

    def __init__(self, summary: Summary):
        self.summary = summary
        failed = summary.failures
        lines = [f"{len(failed)} of {len(summary)} trials failed:"]
        lines += [f"  {r.name}: {r.message}" for r in failed]
        super().__init__("\n".join(lines))


def _run_trial(
    calibration: str,
    detections: str,
    output: str,
    skeleton: Optional[str],
    pipeline_options: Dict[str, Any],
    rig_options: Dict[str, Any],
    read_options: Dict[str, Any],
    write_options: Dict[str, Any],
) -> Dict[str, Any]:
    """The body of one Ray task: load, read, run, write. Never raises: an exception
    becomes the returned record's error_type and error."""
    start = time.perf_counter()
    record: Dict[str, Any] = {"ok": False, "frames": 0, "persons": 0, "files": [], "warnings": []}
    try:
        import ray

        record["node"] = ray.util.get_node_ip_address()
    except Exception:  # not in a Ray worker (called directly), or no address: no node
        record["node"] = None
    try:
        import sweeppose as sp

        rig = sp.Rig.load(calibration, **rig_options)
        record["warnings"] = [str(w) for w in rig.warnings]
        frames = sp.read_detections(detections, rig, skeleton=skeleton, **read_options)
        record["frames"] = len(frames)
        options = dict(pipeline_options)
        model = options.pop("model", "generic")
        results = sp.Pipeline(rig, model, **options).run(frames)
        record["persons"] = sum(len(r) for r in results)
        parent = os.path.dirname(output)
        if parent:
            os.makedirs(parent, exist_ok=True)
        record["files"] = [str(f) for f in sp.write(output, results, **write_options)]
        record["ok"] = True
    except Exception as e:  # reported, never lost: the summary lists it
        record["error_type"] = type(e).__name__
        record["error"] = str(e)
    record["seconds"] = time.perf_counter() - start
    return record


class _Progress:
    """tqdm when installed, else one stderr line rewritten in place when stderr is a
    terminal, else nothing."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.failed = total, 0, 0
        self.bar = None
        self.line = False
        if not enabled:
            return
        try:
            from tqdm.auto import tqdm
        except ImportError:
            self.line = sys.stderr.isatty()
        else:
            self.bar = tqdm(total=total, desc="sweeppose batch", unit="trial")

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        if self.bar is not None:
            self.bar.update(1)
            if self.failed:
                self.bar.set_postfix(failed=self.failed)
        elif self.line:
            sys.stderr.write(
                f"\rsweeppose batch: {self.done}/{self.total} trials"
                + (f", {self.failed} failed" if self.failed else "")
            )
            sys.stderr.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.line:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _names(trials: Sequence[Trial]) -> List[str]:
    """Each trial's name: its own, else the output's stem, else parent/stem when stems
    repeat, else its position."""
    stems = [os.path.splitext(os.path.basename(os.fspath(t.output)))[0] for t in trials]
    longer = [
        os.path.join(os.path.basename(os.path.dirname(os.path.abspath(os.fspath(t.output)))), s)
        for t, s in zip(trials, stems)
    ]
    names = []
    for i, t in enumerate(trials):
        if t.name is not None:
            names.append(str(t.name))
        elif stems.count(stems[i]) == 1:
            names.append(stems[i])
        elif longer.count(longer[i]) == 1:
            names.append(longer[i])
        else:
            names.append(f"{i}:{stems[i]}")
    return names


def run(
    trials: Iterable[Union[Trial, Mapping[str, Any], Sequence[Any]]],
    *,
    model: Union[str, "os.PathLike[str]", None] = "generic",
    skeleton: Optional[str] = None,
    progress: bool = True,
    raise_on_failure: bool = False,
    num_cpus: Optional[int] = None,
    cpus_per_trial: float = 1,
    rig_options: Optional[Mapping[str, Any]] = None,
    read_options: Optional[Mapping[str, Any]] = None,
    write_options: Optional[Mapping[str, Any]] = None,
    ray_init: Optional[Mapping[str, Any]] = None,
    ray_options: Optional[Mapping[str, Any]] = None,
    **pipeline_options: Any,
) -> Summary:
    """Runs every trial as one Ray task and returns a ``Summary`` once all have ended.

    trials: ``Trial``s, dicts of their fields, or tuples ``(calibration, detections,
    output[, skeleton])``. model, pipeline_options: ``Pipeline``'s (``track=False``,
    ``smooth=True``, ``fusion_threshold=50.0``, ...), for every trial; a trial's own
    ``options`` go over them. skeleton: the detector's joint set when a trial names
    none. rig_options, read_options, write_options: keyword options of ``Rig.load``,
    ``read_detections`` (``format``, ``camera_map``, ``frames``, ...) and ``write``
    (``fps``, ``trc_units``, ...), for every trial.

    Ray: when it is already initialised (``ray.init(address=...)`` before, to use a
    cluster) the tasks go there and Ray is left running; otherwise ``run`` calls
    ``ray.init(num_cpus=num_cpus, **ray_init)`` (which joins the cluster of
    ``RAY_ADDRESS`` when set, else one ``ray start`` made on this machine, else starts
    Ray here; ``num_cpus`` only for the last) and ``ray.shutdown()`` at the end (which
    stops a Ray it started and only disconnects from a cluster it joined). cpus_per_trial: the CPUs each task reserves, and the threads its sweep uses
    (``RAYON_NUM_THREADS``). ray_options: more of ``ray.remote``'s options for the
    tasks (``memory``, ``resources``, ``runtime_env``, ``max_retries``, ...).

    progress: a bar (tqdm when installed; else a line on stderr when it is a terminal).
    raise_on_failure: raise ``BatchError`` (carrying the summary) after all trials
    ended when any failed, instead of returning the summary.

    Raises ImportError without Ray, TypeError for a trial that is not one, ValueError
    for two trials writing the same file; everything that goes wrong inside a trial is
    in the summary instead.
    """
    items = [Trial.of(t) for t in trials]
    outputs: Dict[str, int] = {}
    for i, t in enumerate(items):
        out = os.path.abspath(os.fspath(t.output))
        if out in outputs:
            raise ValueError(f"trials {outputs[out]} and {i} both write {out}")
        outputs[out] = i
    if cpus_per_trial <= 0:
        raise ValueError(f"cpus_per_trial must be positive, not {cpus_per_trial}")
    try:
        import ray
    except ImportError as e:
        raise ImportError(_RAY_MISSING) from e

    names = _names(items)
    start = time.perf_counter()
    started_here = False
    if not ray.is_initialized():
        init = dict(ray_init or {})
        if num_cpus is not None:
            init.setdefault("num_cpus", num_cpus)
        ray.init(**init)
        started_here = True
    bar: Optional[_Progress] = None
    try:
        threads = str(max(1, int(cpus_per_trial)))
        remote_options: Dict[str, Any] = {"num_cpus": cpus_per_trial, "max_retries": 0}
        remote_options.update(ray_options or {})
        env = dict(remote_options.pop("runtime_env", None) or {})
        env_vars = dict(env.get("env_vars") or {})
        env_vars.setdefault("RAYON_NUM_THREADS", threads)
        env["env_vars"] = env_vars
        remote_options["runtime_env"] = env
        task = ray.remote(_run_trial).options(**remote_options)

        base = {"model": model, **pipeline_options}
        refs = {}
        for i, t in enumerate(items):
            ref = task.remote(
                os.path.abspath(os.fspath(t.calibration)),
                os.path.abspath(os.fspath(t.detections)),
                os.path.abspath(os.fspath(t.output)),
                t.skeleton if t.skeleton is not None else skeleton,
                {**base, **t.options},
                {**(rig_options or {}), **t.rig_options},
                {**(read_options or {}), **t.read_options},
                {**(write_options or {}), **t.write_options},
            )
            refs[ref] = i

        records: List[Optional[Dict[str, Any]]] = [None] * len(items)
        bar = _Progress(len(items), progress)
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                i = refs[ref]
                try:
                    record = ray.get(ref)
                except Exception as e:  # the worker died, the task was cancelled, ...
                    record = {"ok": False, "error_type": type(e).__name__, "error": str(e)}
                records[i] = record
                bar.update(bool(record.get("ok")))
    finally:
        if bar is not None:
            bar.close()
        if started_here:
            ray.shutdown()

    results = []
    for t, name, rec in zip(items, names, records):
        assert rec is not None
        results.append(
            TrialResult(
                trial=t,
                name=name,
                ok=bool(rec.get("ok")),
                frames=int(rec.get("frames", 0)),
                persons=int(rec.get("persons", 0)),
                seconds=float(rec.get("seconds", 0.0)),
                files=list(rec.get("files", [])),
                error_type=rec.get("error_type"),
                error=rec.get("error"),
                warnings=list(rec.get("warnings", [])),
                node=rec.get("node"),
            )
        )
    summary = Summary(results=results, seconds=time.perf_counter() - start)
    if raise_on_failure:
        summary.raise_for_failures()
    return summary
