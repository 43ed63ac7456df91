#!/usr/bin/env python3
"""Glue for scripts/pose2sim_compare/run.sh: Pose2Sim trial folders from
`sweeppose bench --scale-write` scenes, and the TRC files of Pose2Sim and of
`sweeppose pose2sim` scored against the scene's truth.

Standard library and numpy only.

    compare.py trial SCENE_DIR TRIAL_DIR --template Config.toml [--frames N]
    compare.py score SCENE_DIR TRC_DIR          (one tool's TRCs, JSON out)
    compare.py check SCENE_DIR TRC_DIR NAME     (the by-hand axis/frame check)
    compare.py record OUT.json RC WALL_S LOG [CALLS.json]   (one run's time)
    compare.py table WORK CELL...               (the Markdown table)

Conventions (checked by `check`, see README.md):
* scene: calibration.toml (Pose2Sim TOML, metres), detections.jsonl (pixels,
  COCO-17), truth.jsonl (world millimetres, COCO-17, track_id = who).
* Both tools' TRCs: metres, Y-up, (X, Y, Z)_trc = (y, z, x)_world, and
  `Frame#` = the frame number of the input file (0-based here, since the
  trial's files are numbered 0..N-1 in detections.jsonl order).
"""

import argparse
import json
import math
import re
import sys
import tomllib
from pathlib import Path

import numpy as np

COCO17 = [
    "nose", "left_eye", "right_eye", "left_ear", "right_ear",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hip", "right_hip",
    "left_knee", "right_knee", "left_ankle", "right_ankle",
]
# Pose2Sim marker names (skeletons.py COCO_17 and others) -> COCO-17 index.
MARKER_TO_COCO = {
    "Nose": 0, "LEye": 1, "REye": 2, "LEar": 3, "REar": 4,
    "LShoulder": 5, "RShoulder": 6, "LElbow": 7, "RElbow": 8,
    "LWrist": 9, "RWrist": 10, "LHip": 11, "RHip": 12,
    "LKnee": 13, "RKnee": 14, "LAnkle": 15, "RAnkle": 16,
}
MATCH_MM = 500.0  # a true person counts as found within this mean error


# --------------------------------------------------------------------------
# Trial folders


def pose2sim_sort_key(name):
    """Pose2Sim's sort_stringlist_by_last_number: by the last digit run."""
    nums = re.findall(r"\d+", name)
    return (False, int(nums[-1])) if nums else (True, name)


def calibration_sections(text):
    """The TOML text split at its top-level [section] headers: (name, text)."""
    parts, name, buf = [], None, []
    for line in text.splitlines(keepends=True):
        m = re.match(r"^\[([^\[\]]+)\]\s*$", line)
        if m:
            parts.append((name, "".join(buf)))
            name, buf = m.group(1).strip().strip('"'), [line]
        else:
            buf.append(line)
    parts.append((name, "".join(buf)))
    return parts


def write_calibration(src, dst):
    """The scene's calibration, its camera sections in the order in which
    Pose2Sim sorts the `pose/<cam>_json` folders (by their last number):
    Pose2Sim pairs the i-th calibration section with the i-th folder, while
    sweeppose pairs them by name, so only this order serves both."""
    text = Path(src).read_text()
    cal = tomllib.loads(text)
    cams = [k for k, v in cal.items()
            if isinstance(v, dict) and k not in ("metadata", "capture_volume", "charuco", "checkerboard")]
    folders = sorted((f"{c}_json" for c in cams), key=pose2sim_sort_key)
    keys = [pose2sim_sort_key(f) for f in folders]
    if len(set(keys)) != len(keys):
        sys.exit(f"camera names {cams} have repeated last numbers: Pose2Sim's folder order is undefined")
    order = [f[: -len("_json")] for f in folders]
    sections = dict((n, t) for n, t in calibration_sections(text) if n is not None)
    head = "".join(t for n, t in calibration_sections(text) if n is None)
    rest = [n for n in sections if n not in order]
    out = head + "".join(sections[n] if sections[n].endswith("\n\n") else sections[n] + "\n"
                         for n in order + rest)
    Path(dst).write_text(out)
    back = tomllib.loads(out)
    assert [k for k in back if k in cams] == order
    return order


def set_toml_key(lines, section, key, value):
    """Sets `key = value` in [section] of a TOML file's lines (in place):
    replaces the key's line, or adds it under the section header."""
    current, header_at, done = None, None, False
    for i, line in enumerate(lines):
        m = re.match(r"^\s*\[\[?([^\[\]]+)\]\]?\s*(#.*)?$", line)
        if m:
            current = m.group(1).strip()
            if current == section:
                header_at = i
            continue
        if current == section and re.match(rf"^\s*{re.escape(key)}\s*=", line):
            lines[i] = f"{key} = {value} # set by pose2sim_compare\n"
            done = True
    if not done:
        if header_at is None:
            lines.append(f"\n[{section}]\n")
            header_at = len(lines) - 1
        lines.insert(header_at + 1, f"{key} = {value} # set by pose2sim_compare\n")


# What the comparison sets in Pose2Sim's Demo_MultiPerson/Config.toml.
CONFIG_SETTINGS = [
    ("project", "multi_person", "true"),
    ("project", "frame_rate", "30"),
    ("project", "frame_range", "'all'"),
    ("pose", "pose_model", "'COCO_17'"),
    # The scenes' cameras have lens distortion and their detections are
    # distorted pixels: Pose2Sim undistorts them when asked (read from
    # [triangulation], default false). sweeppose always uses the distortion.
    ("triangulation", "undistort_points", "true"),
    # Score what was triangulated: leave the frames a person is missing
    # (beyond the interpolated gaps of <= 20 frames) empty instead of
    # repeating the last value. Both tools follow this setting.
    ("triangulation", "fill_large_gaps_with", "'nan'"),
    ("triangulation", "make_c3d", "false"),
    ("triangulation", "show_interp_indices", "false"),
]


def make_trial(scene, trial, template, frames=None, undistort=True):
    scene, trial = Path(scene), Path(trial)
    if trial.exists():
        sys.exit(f"{trial} exists")
    (trial / "calibration").mkdir(parents=True)
    order = write_calibration(scene / "calibration.toml", trial / "calibration" / "Calib_scene.toml")

    lines = Path(template).read_text().splitlines(keepends=True)
    for section, key, value in CONFIG_SETTINGS:
        if key == "undistort_points" and not undistort:
            value = "false"
        set_toml_key(lines, section, key, value)
    (trial / "Config.toml").write_text("".join(lines))
    cfg = tomllib.loads("".join(lines))
    for section, key, value in CONFIG_SETTINGS:
        assert key in cfg[section], (section, key)

    det = [json.loads(l) for l in (scene / "detections.jsonl").read_text().splitlines() if l.strip()]
    det.sort(key=lambda d: d["frame"])
    if frames:
        det = det[:frames]
    for cam in order:
        (trial / "pose" / f"{cam}_json").mkdir(parents=True)
    numbers = []
    for i, d in enumerate(det):
        if d.get("skeleton", "coco17") != "coco17":
            sys.exit(f"frame {d['frame']}: skeleton {d.get('skeleton')}, expected coco17")
        numbers.append(d["frame"])
        views = d.get("views", {})
        unknown = set(views) - set(order)
        if unknown:
            sys.exit(f"frame {d['frame']}: cameras {unknown} not in the calibration")
        for cam in order:
            people = []
            for p in views.get(cam, []):
                flat = []
                for x, y, c in p["keypoints"]:
                    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(c)):
                        x = y = c = 0.0
                    flat += [x, y, c]
                people.append({"person_id": [-1], "pose_keypoints_2d": flat})
            js = {"version": 1.3, "people": people}
            (trial / "pose" / f"{cam}_json" / f"{cam}_{i:012d}_keypoints.json").write_text(json.dumps(js))
    # file number i <-> scene frame numbers[i]; kept beside the trial, not in it
    (trial.parent / "frames.json").write_text(json.dumps(numbers))
    print(f"{trial}: {len(order)} cameras ({', '.join(order)}), {len(det)} frames "
          f"(scene frames {numbers[0]}..{numbers[-1]})")


# --------------------------------------------------------------------------
# Reading


def read_truth(scene, frames=None):
    """{scene frame: [(track_id, (17,3) mm with NaN for absent)]}"""
    out = {}
    for line in (Path(scene) / "truth.jsonl").read_text().splitlines():
        if not line.strip():
            continue
        d = json.loads(line)
        if d.get("skeleton", "coco17") != "coco17":
            sys.exit(f"truth frame {d['frame']}: skeleton {d.get('skeleton')}")
        people = []
        for k, p in enumerate(d["poses"]):
            j = np.array([kp[:3] for kp in p["keypoints"]], float)
            c = np.array([kp[3] if len(kp) > 3 else 1.0 for kp in p["keypoints"]], float)
            j[c <= 0] = np.nan
            people.append((p.get("track_id", k), j))
        out[d["frame"]] = people
    if frames:
        keep = sorted(out)[:frames]
        out = {f: out[f] for f in keep}
    return out


def read_trc(path):
    """(frame numbers, times, {marker: (n,3) metres as written}, units)"""
    lines = Path(path).read_text().splitlines()
    head = lines[2].split("\t")
    units = head[4] if len(head) > 4 else "m"
    names = [n for n in lines[3].split("\t")[2:] if n.strip()]
    frames, times, rows = [], [], []
    for line in lines[5:]:
        if not line.strip():
            continue
        f = line.split("\t")
        frames.append(int(float(f[0])))
        times.append(float(f[1]))
        vals = []
        for k in range(3 * len(names)):
            s = f[2 + k].strip() if 2 + k < len(f) else ""
            try:
                vals.append(float(s) if s else np.nan)
            except ValueError:
                vals.append(np.nan)
        rows.append(vals)
    arr = np.array(rows, float).reshape(len(rows), len(names), 3) if rows else np.zeros((0, len(names), 3))
    return frames, times, {n: arr[:, i] for i, n in enumerate(names)}, units


def trc_to_world(xyz_trc, units, yup=True):
    """TRC (X, Y, Z) in `units`, Y-up -> world mm: (x, y, z) = (Z, X, Y)."""
    s = {"m": 1000.0, "mm": 1.0, "cm": 10.0}[units]
    a = np.asarray(xyz_trc, float) * s
    return a[..., [2, 0, 1]] if yup else a


def read_tool(trc_dir, frame_numbers, yup=True, offset=0):
    """{scene frame: [(file, (17,3) mm NaN where absent)]}, markers found.
    A TRC row with Frame# k is file number k - offset."""
    out, markers = {}, None
    files = sorted(Path(trc_dir).glob("*.trc"))
    for path in files:
        frames, _, cols, units = read_trc(path)
        names = [n for n in cols if n in MARKER_TO_COCO]
        markers = set(names) if markers is None else markers | set(names)
        for r, k in enumerate(frames):
            i = k - offset
            if not (0 <= i < len(frame_numbers)):
                continue
            j = np.full((17, 3), np.nan)
            for n in names:
                j[MARKER_TO_COCO[n]] = trc_to_world(cols[n][r], units, yup)
            # Pose2Sim's 'zeros' filling: a marker at exactly 0 is absent
            j[np.all(j == 0, axis=1)] = np.nan
            if np.isfinite(j).all(axis=1).any():
                out.setdefault(frame_numbers[i], []).append((path.name, j))
    return out, (markers or set()), [p.name for p in files]


# --------------------------------------------------------------------------
# Scoring


def hungarian(cost):
    """Minimum-cost assignment of a rectangular matrix: [(row, col)]."""
    cost = np.asarray(cost, float)
    transposed = cost.shape[0] > cost.shape[1]
    if transposed:
        cost = cost.T
    n, m = cost.shape
    if n == 0:
        return []
    big = np.nanmax(cost[np.isfinite(cost)]) * 10 + 1 if np.isfinite(cost).any() else 1.0
    a = np.where(np.isfinite(cost), cost, big)
    u, v = np.zeros(n + 1), np.zeros(m + 1)
    p, way = np.zeros(m + 1, int), np.zeros(m + 1, int)
    for i in range(1, n + 1):
        p[0], j0 = i, 0
        minv, used = np.full(m + 1, np.inf), np.zeros(m + 1, bool)
        while True:
            used[j0] = True
            i0, delta, j1 = p[j0], np.inf, 0
            for j in range(1, m + 1):
                if not used[j]:
                    cur = a[i0 - 1, j - 1] - u[i0] - v[j]
                    if cur < minv[j]:
                        minv[j], way[j] = cur, j0
                    if minv[j] < delta:
                        delta, j1 = minv[j], j
            for j in range(m + 1):
                if used[j]:
                    u[p[j]] += delta
                    v[j] -= delta
                else:
                    minv[j] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while True:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
            if j0 == 0:
                break
    pairs = [(p[j] - 1, j - 1) for j in range(1, m + 1) if p[j] != 0]
    return [(c, r) for r, c in pairs] if transposed else pairs


def mean_dist(a, b, joints):
    d = np.linalg.norm(a[joints] - b[joints], axis=1)
    d = d[np.isfinite(d)]
    return (float(d.mean()) if d.size else np.inf), d


def score(truth, tool, joints):
    """Per frame: Hungarian on mean joint distance over `joints`; matched =
    within MATCH_MM. MPJPE over all joints of matched pairs (pooled)."""
    errs, matched, n_true, n_out, n_unmatched_out = [], 0, 0, 0, 0
    for f, people in truth.items():
        outs = tool.get(f, [])
        n_true += len(people)
        n_out += len(outs)
        if not people or not outs:
            n_unmatched_out += len(outs)
            continue
        cost = np.array([[mean_dist(t, o, joints)[0] for _, o in outs] for _, t in people])
        used = 0
        for r, c in hungarian(cost):
            if cost[r, c] <= MATCH_MM:
                matched += 1
                used += 1
                errs.append(mean_dist(people[r][1], outs[c][1], joints)[1])
        n_unmatched_out += len(outs) - used
    e = np.concatenate(errs) if errs else np.zeros(0)
    frames = max(len(truth), 1)
    return {
        "mpjpe_mm": float(e.mean()) if e.size else None,
        "recall": matched / max(n_true, 1),
        "matched": matched,
        "true_person_frames": n_true,
        "persons_per_frame": n_out / frames,
        "unmatched_per_frame": n_unmatched_out / frames,
        "joints_scored": int(e.size),
    }


def frame_numbers_of(trial_parent):
    return json.loads((Path(trial_parent) / "frames.json").read_text())


def cmd_score(scene, trc_dir, joints_names=None, frames=None):
    numbers = frame_numbers_of(Path(trc_dir).parent.parent)
    truth = read_truth(scene)
    truth = {f: truth[f] for f in numbers if f in truth}
    tool, markers, files = read_tool(trc_dir, numbers)
    names = joints_names if joints_names is not None else sorted(markers)
    joints = sorted(MARKER_TO_COCO[n] for n in names)
    r = score(truth, tool, joints)
    r["files"] = files
    r["markers"] = sorted(markers, key=lambda n: MARKER_TO_COCO[n])
    r["scored_markers"] = [COCO17[j] for j in joints]
    return r


def cmd_check(scene, trc_dir, name, out=sys.stdout):
    """By hand: a few markers of one row of the tool's first TRC, read back
    with and without undoing the Y-up turn, against the nearest true person
    in that frame; then the error over the run at TRC frame offsets -1, 0, +1
    and with or without the axis undo."""
    numbers = frame_numbers_of(Path(trc_dir).parent.parent)
    truth = read_truth(scene)
    truth = {f: truth[f] for f in numbers if f in truth}
    files = sorted(Path(trc_dir).glob("*.trc"))
    print(f"## check: {name} ({trc_dir})", file=out)
    if not files:
        print("no TRC files", file=out)
        return
    frames, times, cols, units = read_trc(files[0])
    print(f"{files[0].name}: units {units}, first Frame# {frames[0]} (Time {times[0]:.4f} s), "
          f"{len(frames)} rows, markers {list(cols)}", file=out)
    # the row nearest the file's middle with the most markers present
    present = np.array([[np.isfinite(cols[n][r]).all() for n in cols] for r in range(len(frames))])
    if not present.any():
        print("no row with a marker", file=out)
        return
    counts = present.sum(axis=1)
    r = min(np.flatnonzero(counts == counts.max()), key=lambda r: abs(r - len(frames) // 2))
    k = frames[r]
    f = numbers[k] if 0 <= k < len(numbers) else None
    print(f"row {r}: Frame# {k} -> file number {k} -> scene frame {f}", file=out)
    shown = [n for n in ("Nose", "LAnkle", "RWrist") if n in cols and np.isfinite(cols[n][r]).all()]
    shown = shown or [n for i, n in enumerate(cols) if present[r, i]][:2]
    for marker in shown:
        raw = cols[marker][r]
        world = trc_to_world(raw, units, True)
        print(f"  {marker}: TRC as written {np.round(raw, 4).tolist()} {units}; "
              f"as world mm (x,y,z)=(Z,X,Y) {np.round(world, 1).tolist()}", file=out)
        if f in truth:
            j = MARKER_TO_COCO[marker]
            best = min(truth[f], key=lambda t: np.linalg.norm(t[1][j] - world))
            print(f"    nearest true person {best[0]}: {np.round(best[1][j], 1).tolist()} mm, "
                  f"off by {np.linalg.norm(best[1][j] - world):.1f} mm "
                  f"(without undoing Y-up: {np.linalg.norm(best[1][j] - trc_to_world(raw, units, False)):.1f} mm)",
                  file=out)
    joints = sorted(MARKER_TO_COCO[n] for n in cols if n in MARKER_TO_COCO)
    for yup in (True, False):
        for off in (-1, 0, 1):
            tool, _, _ = read_tool(trc_dir, numbers, yup=yup, offset=off)
            s = score(truth, tool, joints)
            mp = "n/a" if s["mpjpe_mm"] is None else f"{s['mpjpe_mm']:.1f}"
            print(f"  Y-up undone {str(yup):5} | row Frame# k = file number k{off:+d}: "
                  f"MPJPE {mp} mm, recall {100 * s['recall']:.0f} %", file=out)


# --------------------------------------------------------------------------
# Table


def fmt_score(s, t):
    if s is None:
        return "timed out" if t.get("timed_out") else "failed"
    if s.get("error"):
        return "scoring failed"
    mp = "n/a" if s["mpjpe_mm"] is None else f"{s['mpjpe_mm']:.1f}"
    return f"{mp} ({100 * s['recall']:.0f})"


def cmd_table(work, cells):
    work = Path(work)
    notes = []
    print("| cameras | people | frames | Pose2Sim time s | sweeppose time s | speed ratio "
          "| Pose2Sim MPJPE mm (recall %) | sweeppose MPJPE mm (recall %) "
          "| persons/frame out (Pose2Sim / sweeppose; true) |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for cell in cells:
        c, p = cell.split(",")
        cdir = work / "trials" / f"{c}-cameras-{p}-people"
        scene = work / "scenes" / f"{c}-cameras-{p}-people"
        res = {}
        for tool in ("pose2sim", "sweeppose"):
            t = json.loads((cdir / tool / "time.json").read_text())
            trc = cdir / tool / "trial" / "pose-3d"
            s = None
            if t.get("rc", 1) == 0:
                try:
                    s = cmd_score(scene, trc)
                except Exception as e:  # noqa: BLE001
                    s = {"error": str(e)}
            else:
                notes.append(f"{c} cameras x {p} people: {tool} " + ("" if t.get("timed_out") else f"failed (rc {t.get('rc')}): ") + t.get("error", ""))
            res[tool] = (t, s)
        # score both on the markers both wrote
        both = None
        for tool in res:
            s = res[tool][1]
            if s and not s.get("error"):
                both = set(s["markers"]) if both is None else both & set(s["markers"])
        for tool in res:
            t, s = res[tool]
            if s and not s.get("error") and both is not None and set(s["markers"]) != both:
                s2 = cmd_score(scene, cdir / tool / "trial" / "pose-3d", sorted(both))
                res[tool] = (t, s2)
        (cdir / "scores.json").write_text(json.dumps({k: {"time": v[0], "score": v[1]} for k, v in res.items()}, indent=1))
        tp, sp = res["pose2sim"], res["sweeppose"]
        frames = len(frame_numbers_of(cdir / "pose2sim"))
        pt = tp[0].get("wall_s")
        st = sp[0].get("wall_s")
        if tp[0].get("rc") == 0:
            pt_s = f"{pt:.2f}"
            if tp[0].get("calls_s") is not None:
                pt_s += f" ({tp[0]['calls_s']:.2f})"
        elif tp[0].get("timed_out"):
            pt_s = f"> {pt:.0f} (timed out)"
        else:
            pt_s = "failed"
        st_s = f"{st:.2f}" if sp[0].get("rc") == 0 else "failed"
        if sp[0].get("rc") != 0:
            ratio = "-"
        elif tp[0].get("rc") == 0:
            ratio = f"{pt / st:.1f}x"
        elif tp[0].get("timed_out"):
            ratio = f"> {pt / st:.0f}x"
        else:
            ratio = "-"
        numbers = frame_numbers_of(cdir / "pose2sim")
        truth = read_truth(scene)
        true_pf = sum(len(truth.get(f, [])) for f in numbers) / max(len(numbers), 1)
        ppf = " / ".join(f"{s['persons_per_frame']:.2f}" if s and not s.get("error") else "-" for _, s in (tp, sp))
        ppf += f"; {true_pf:.0f}"
        print(f"| {c} | {p} | {frames} | {pt_s} | {st_s} | {ratio} | {fmt_score(tp[1], tp[0])} | {fmt_score(sp[1], sp[0])} | {ppf} |")
        for tool, (t, s) in res.items():
            if s and s.get("error"):
                notes.append(f"{c} cameras x {p} people: scoring {tool} failed: {s['error']}")
            elif s:
                notes.append(f"{c} cameras x {p} people, {tool}: {len(s['files'])} TRC file(s), scored on "
                             f"{len(s['scored_markers'])} markers, {s['matched']}/{s['true_person_frames']} "
                             f"true person-frames matched, {s['unmatched_per_frame']:.2f} unmatched outputs/frame")
    print()
    print("Pose2Sim time: wall time of its Python process (in brackets: personAssociation() + triangulation() "
          "alone, imports excluded); sweeppose time: wall time of `sweeppose --quiet pose2sim TRIAL`. "
          "Speed ratio: Pose2Sim process / sweeppose process.")
    for n in notes:
        print(f"- {n}")


def tqdm_bars(text):
    """Pose2Sim's tqdm progress bars in a log: [(done, total, elapsed_s)], the
    last state of each bar, in order."""
    bars = []
    for m in re.finditer(r"(\d+)/(\d+) \[(?:(\d+):)?(\d+):(\d+)<", text):
        k, n = int(m.group(1)), int(m.group(2))
        t = int(m.group(3) or 0) * 3600 + int(m.group(4)) * 60 + int(m.group(5))
        if not bars or k < bars[-1][0] or n != bars[-1][1]:
            bars.append((k, n, t))
        else:
            bars[-1] = (k, n, t)
    return bars


def cmd_record(out, rc, wall, log, calls=None):
    r = {"rc": int(rc), "wall_s": float(wall)}
    if calls and Path(calls).is_file():
        r.update(json.loads(Path(calls).read_text()))
    if r["rc"] != 0:
        text = Path(log).read_text(errors="replace").replace("\r", "\n") if Path(log).is_file() else ""
        if r["rc"] in (124, 137):
            bars = tqdm_bars(text)
            steps = ["personAssociation", "triangulation"]
            where = "; ".join(
                f"{steps[i] if i < len(steps) else 'step'} {k}/{n} frames in {t} s"
                + (f" (~{t / k:.0f} s/frame)" if k and k < n else "")
                for i, (k, n, t) in enumerate(bars))
            r["error"] = f"timed out after {float(wall):.0f} s" + (f": {where}" if where else "")
            r["timed_out"] = True
        else:
            lines = [l.strip() for l in text.splitlines() if l.strip()]
            errs = [l for l in lines if re.search(r"(Error|Exception|error:)", l)]
            r["error"] = (errs or lines or ["(no output)"])[-1][:500]
    Path(out).write_text(json.dumps(r))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("trial")
    a.add_argument("scene")
    a.add_argument("trial")
    a.add_argument("--template", required=True)
    a.add_argument("--frames", type=int)
    a.add_argument("--no-undistort", action="store_true")
    a = sub.add_parser("score")
    a.add_argument("scene")
    a.add_argument("trc_dir")
    a = sub.add_parser("check")
    a.add_argument("scene")
    a.add_argument("trc_dir")
    a.add_argument("name")
    a = sub.add_parser("record")
    a.add_argument("out")
    a.add_argument("rc")
    a.add_argument("wall")
    a.add_argument("log")
    a.add_argument("calls", nargs="?")
    a = sub.add_parser("table")
    a.add_argument("work")
    a.add_argument("cells", nargs="+")
    args = ap.parse_args()
    if args.cmd == "trial":
        make_trial(args.scene, args.trial, args.template, args.frames, not args.no_undistort)
    elif args.cmd == "score":
        print(json.dumps(cmd_score(args.scene, args.trc_dir), indent=1))
    elif args.cmd == "check":
        cmd_check(args.scene, args.trc_dir, args.name)
    elif args.cmd == "record":
        cmd_record(args.out, args.rc, args.wall, args.log, args.calls)
    elif args.cmd == "table":
        cmd_table(args.work, args.cells)


if __name__ == "__main__":
    main()
