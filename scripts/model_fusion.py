#!/usr/bin/env python3
"""Sets the inference-only fusion settings stored in sweeppose model files.

A model file's `sweep_config` metadata carries the fusion settings the
pipeline starts from (`FusionConfig` in sweeppose-core). They do not shape
the score volumes, so changing them needs no retraining. This rewrites the
safetensors header in place (tensors untouched) and prints old -> new.

    python3 scripts/model_fusion.py --threshold-mm 200 --refine true models/*.safetensors

Used once to bring the shipped models to the defaults measured in
docs/results.md ("Defaults", issue 18): 200 mm, refine on.
"""
import argparse
import json
import struct


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threshold-mm", type=float)
    ap.add_argument("--refine", choices=["true", "false"])
    ap.add_argument("models", nargs="+")
    args = ap.parse_args()
    for path in args.models:
        with open(path, "rb") as f:
            data = f.read()
        (n,) = struct.unpack("<Q", data[:8])
        header = json.loads(data[8 : 8 + n])
        meta = header["__metadata__"]
        config = json.loads(meta["sweep_config"])
        old = dict(config["fusion"])
        if args.threshold_mm is not None:
            config["fusion"]["threshold_mm"] = args.threshold_mm
        if args.refine is not None:
            config["fusion"]["refine"] = args.refine == "true"
        meta["sweep_config"] = json.dumps(config, separators=(",", ":"))
        text = json.dumps(header, separators=(",", ":")).encode()
        text += b" " * (-len(text) % 8)  # the format's 8-byte alignment
        with open(path, "wb") as f:
            f.write(struct.pack("<Q", len(text)) + text + data[8 + n :])
        print(f"{path}: {old} -> {config['fusion']}")


if __name__ == "__main__":
    main()
