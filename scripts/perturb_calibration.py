#!/usr/bin/env python3
"""Perturb a VoxelPose calibration JSON: each camera turned by DEG degrees about
a random axis and moved by MM millimetres in a random direction (seeded), for
`sweeppose calibrate --refine` tests. Pure Python, no numpy.

    python3 scripts/perturb_calibration.py IN.json OUT.json [--deg 3] [--mm 200] [--seed 0]
"""
import argparse
import json
import math
import random


def unit(rng):
    while True:
        v = [rng.gauss(0, 1) for _ in range(3)]
        n = math.sqrt(sum(x * x for x in v))
        if n > 1e-9:
            return [x / n for x in v]


def rodrigues(axis, angle):
    x, y, z = axis
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return [
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--deg", type=float, default=3.0)
    p.add_argument("--mm", type=float, default=200.0)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    rng = random.Random(a.seed)
    cal = json.load(open(a.input))
    for name in sorted(cal):
        cam = cal[name]
        turn = rodrigues(unit(rng), math.radians(a.deg))
        cam["R"] = matmul(turn, cam["R"])
        shift = unit(rng)
        cam["T"] = [[row[0] + a.mm * d] for row, d in zip(cam["T"], shift)]
    json.dump(cal, open(a.output, "w"), indent=1)


if __name__ == "__main__":
    main()
