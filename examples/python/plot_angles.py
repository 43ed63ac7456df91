"""Joint angles of one person from two OpenSim .mot files (inverse kinematics by
Pose2Sim.kinematics), over time, in one PNG: hip flexion, knee and ankle angles,
right and left, one run against the other.

Needs matplotlib (Pose2Sim brings it). Used for docs/pose2sim_angles.png:

    python examples/python/plot_angles.py \\
        --mot ours/kinematics/S00_P01_T02_Participants1-2_P0_0-99_filt_butterworth.mot --label sweeppose \\
        --mot theirs/kinematics/S00_P01_T02_Participants1-2_P1_1-100_filt_butterworth.mot --label "Pose2Sim" \\
        --title "Pose2Sim demo S00_P01_T02, participant 1" --out docs/pose2sim_angles.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ANGLES = [
    ("hip_flexion", "hip flexion"),
    ("knee_angle", "knee angle"),
    ("ankle_angle", "ankle angle"),
]


def read_mot(path: Path) -> dict[str, np.ndarray]:
    """The columns of an OpenSim .mot (or .sto) file, by name."""
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == "endheader") + 1
    names = lines[start].split("\t")
    rows = [[float(v) for v in line.split()] for line in lines[start + 1 :] if line.strip()]
    data = np.asarray(rows)
    return {n.strip(): data[:, i] for i, n in enumerate(names)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mot", type=Path, action="append", required=True)
    ap.add_argument("--label", action="append", required=True)
    ap.add_argument("--title", default="")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    if len(args.mot) != len(args.label):
        ap.error("one --label per --mot")
    runs = [(label, read_mot(p)) for p, label in zip(args.mot, args.label)]
    fig, axes = plt.subplots(len(ANGLES), 2, figsize=(10, 7.5), sharex=True)
    for row, (key, title) in enumerate(ANGLES):
        for col, side in enumerate(("r", "l")):
            ax = axes[row][col]
            for (label, mot), style in zip(runs, ("-", "--", ":")):
                ax.plot(mot["time"], mot[f"{key}_{side}"], style, label=label)
            ax.set_title(f"{title}, {'right' if side == 'r' else 'left'}", fontsize=10)
            ax.set_ylabel("degrees")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0][0].legend(fontsize=9)
    if args.title:
        fig.suptitle(args.title)
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
