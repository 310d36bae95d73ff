"""Whether a change kept the solver's records: the seed cases and a few further scenes, run by the
working tree's solver and by the solver of a git revision, record against record.

Run: ``python benchmarks/records_diff.py [--base REV] [--only NAME ...]`` (default base: ``HEAD``).

Each scene runs in a fresh process per side (the revision's ``solver/`` extracted with ``git
archive`` and put first on ``PYTHONPATH``); the records (``Result.to_dict()``, curves included,
wall times left out) are compared value by value.  Prints, per scene, ``identical`` or the first
differences, and the largest relative difference of any number.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: name -> (scene as run_point takes it, settings): the seed's A1 (smooth sphere) to A4, and the
#: paths a refactor of the solver can touch (the whole curve, stage springs, load control, the
#: moving mesh at mu = 5 and 10, the 2D grid).
CASES = {
    "A1": ({"xi1": 0.0, "xi2": 0.0, "mu": 1.0}, {}),
    "A2": ("A2", {}),
    "A3": ("A3", {}),
    "A4": ("A4", {}),
    "A2 branches=all": ("A2", {"branches": "all"}),
    "A2 K=2": ("A2", {"stiffness": 2.0}),
    "A2 K=0": ("A2", {"stiffness": 0.0}),
    "A3 K=1": ("A3", {"stiffness": 1.0}),
    "A4 K=0.5": ("A4", {"stiffness": 0.5}),
    "A1 2D": ({"xi1": 0.0, "xi2": 0.0, "mu": 1.0}, {"model": "2d", "grid_n": 31}),
    "mu=5 K=2": ({"xi1": 8.0, "xi2": 0.03, "mu": 5.0}, {"stiffness": 2.0}),
    "mu=5 branches=all": ({"xi1": 8.0, "xi2": 0.03, "mu": 5.0}, {"branches": "all"}),
    "mu=10 branches=all": ({"xi1": 10.0, "xi2": 0.05, "mu": 10.0}, {"branches": "all"}),
}

_CHILD = """
import json, sys
from solver.threads import pin_environment
pin_environment()
from solver.params import seed_case
from solver.run import run_point
scene, settings = json.loads(sys.argv[1])
r = run_point(seed_case(scene) if isinstance(scene, str) else scene, settings)
d = r.to_dict()
d.pop("wall_time_s", None)
print(json.dumps(d, default=str))
"""


def record(case, pythonpath: str | None) -> dict:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, json.dumps(case)], env=env, cwd=pythonpath or ROOT,
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def differences(a, b, path=""):
    """``(path, a, b)`` of every leaf that differs (keys, lengths, values)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [(path, "keys", sorted(set(a) ^ set(b)))] if set(a) != set(b) else []
        return out + [d for k in a if k in b for d in differences(a[k], b[k], f"{path}/{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [(path, "length", (len(a), len(b)))]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in differences(x, y, f"{path}[{i}]")
        ]
    return [] if a == b else [(path, a, b)]


def largest_relative(diffs) -> float:
    worst = 0.0
    for _path, a, b in diffs:
        if isinstance(a, (int, float)) and isinstance(b, (int, float)) and math.isfinite(a):
            worst = max(worst, abs(a - b) / max(abs(a), abs(b), 1e-300))
        else:
            return math.inf
    return worst


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="HEAD", help="git revision to compare with (default HEAD)")
    ap.add_argument("--only", nargs="*", default=None, help="scene names (default: all)")
    args = ap.parse_args(argv)
    blob = subprocess.run(["git", "archive", args.base, "solver"], cwd=ROOT, check=True,
                          capture_output=True).stdout  # fmt: skip
    with tempfile.TemporaryDirectory() as base:
        with tarfile.open(fileobj=BytesIO(blob)) as tar:
            tar.extractall(base, filter="data")
        print(f"working tree against {args.base}")
        for name, case in CASES.items():
            if args.only and name not in args.only:
                continue
            # (wall times differ run to run: the record's and the whole curve's)
            diffs = [d for d in differences(record(case, base), record(case, None))
                     if not d[0].endswith("wall_time_s")]  # fmt: skip
            if not diffs:
                print(f"{name:<20} identical")
            else:
                print(f"{name:<20} {len(diffs)} differences, largest relative "
                      f"{largest_relative(diffs):.2e}; first: {diffs[:3]}")  # fmt: skip


if __name__ == "__main__":
    main()
