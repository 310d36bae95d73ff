"""Start-up of the ``ripple`` command line in fresh processes, against ``python -c "import numpy"``.

    python benchmarks/bench_startup.py [--surrogate MODEL.json] [--repeat N] [--json]

Each command runs ``--repeat`` times (default 7) as a fresh subprocess with the caller's
environment (thread pinning as the caller has it: the benchmark does not pin its children), and
the best (least disturbed) and median wall times are reported with their ratio to the best
``python -c "import numpy"`` measured in the same run.  The goals (issue 13): ``ripple --help``
and a one-point ``ripple query`` within 3x that baseline, a fresh ``ripple run`` of the smooth
sphere at mu = 1 within 1.5 s.  For ``ripple run`` a probe process splits the time into the
imports of the command, the first solve (numba's cached kernels loaded on first call) and a
second solve in the same process (the solve alone).

Units: seconds of wall time.  The default surrogate is ``tests/data/surrogate_v2.json`` (14
training points); ``--surrogate`` takes a real one (the demo's 252-point model).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

# The children get the environment the caller has, before _common pins this process's threads.
_CHILD_ENV = dict(os.environ)

from _common import machine  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable
#: R, E*, w, eps, A, lambda (SI) of a scene with mu = 1.63, xi1 = 9.9, xi2 = 0.098.
SI = ["--radius", "1e-6", "--modulus", "3e9", "--work-of-adhesion", "0.05", "--eps", "4e-10",
      "--amplitude", "1e-10", "--wavelength", "3.1e-8"]  # fmt: skip
PROBE = """
import time, json
t0 = time.perf_counter()
import study.commands.run
from solver.params import Scene
from solver.run import run_point
from solver.settings import Settings
t1 = time.perf_counter()
run_point(Scene(0.0, 0.0, 1.0), Settings())
t2 = time.perf_counter()
run_point(Scene(0.0, 0.0, 1.0), Settings())
t3 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "first_solve": t2 - t1, "second_solve": t3 - t2}))
"""


def _ripple() -> list[str]:
    exe = shutil.which("ripple", path=str(Path(PY).parent)) or shutil.which("ripple")
    return [exe] if exe else [PY, "-m", "study.cli"]


def _time(cmd: list[str]) -> float:
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=_CHILD_ENV, cwd=REPO)
    dt = time.perf_counter() - t
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()}")
    return dt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--surrogate", default=str(REPO / "tests" / "data" / "surrogate_v2.json"))
    ap.add_argument("--repeat", type=int, default=7, help="fresh processes per command")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args(argv)
    r, m = _ripple(), args.surrogate
    query = ["query", "--surrogate", m]
    cases = [
        ("python -c pass", [PY, "-c", "pass"], None),
        ('python -c "import numpy"', [PY, "-c", "import numpy"], None),
        ("ripple --help", [*r, "--help"], 3.0),
        ("ripple query (one point)", [*r, *query, "--xi1", "10", "--xi2", "0.1", "--mu", "1.5"], 3.0),
        ("ripple query --json", [*r, *query, "--xi1", "10", "--xi2", "0.1", "--mu", "1.5", "--json"], 3.0),
        ("ripple query --si --json", [*r, *query, "--si", *SI, "--json"], 3.0),
        ("ripple run --xi1 0 --xi2 0 --mu 1", [*r, "run", "--xi1", "0", "--xi2", "0", "--mu", "1"], None),
    ]  # fmt: skip
    # Round robin (every command once per round), so that a busy spell on a shared machine
    # disturbs all of them alike and the ratios stay fair.
    times: list[list[float]] = [[] for _ in cases]
    for _ in range(args.repeat):
        for ts, (_, cmd, _) in zip(times, cases, strict=True):
            ts.append(_time(cmd))
    rows = []
    for ts, (name, _, goal) in zip(times, cases, strict=True):
        rows.append({"command": name, "best_s": min(ts), "median_s": statistics.median(ts),
                     "goal_ratio": goal})  # fmt: skip
    base = rows[1]["best_s"]
    for row in rows:
        row["ratio_to_numpy"] = row["best_s"] / base
    probes = []
    for _ in range(max(3, args.repeat // 2)):
        p = subprocess.run([PY, "-c", PROBE], capture_output=True, text=True, env=_CHILD_ENV,
                           cwd=REPO, check=True)  # fmt: skip
        probes.append(json.loads(p.stdout.strip().splitlines()[-1]))
    split = {k: min(p[k] for p in probes) for k in probes[0]}
    result = {"machine": machine(), "load_average": os.getloadavg(), "repeat": args.repeat, "surrogate": m, "rows": rows,
              "run_split_best_s": split,
              "thread_env": {k: _CHILD_ENV.get(k) for k in ("OMP_NUM_THREADS",
                                                            "OPENBLAS_NUM_THREADS")}}  # fmt: skip
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    load = ", ".join(f"{x:.2f}" for x in result["load_average"])
    print(f"machine: {result['machine']}; best of {args.repeat} fresh processes (load {load})")
    print(f"surrogate: {m}")
    print(f"{'command':<36} {'best s':>7} {'median s':>8} {'x numpy':>8}  goal")
    for row in rows:
        goal = f"<= {row['goal_ratio']:g}x" if row["goal_ratio"] else ""
        if row["command"].startswith("ripple run"):
            goal = "<= 1.5 s"
        print(f"{row['command']:<36} {row['best_s']:7.3f} {row['median_s']:8.3f} "
              f"{row['ratio_to_numpy']:8.2f}  {goal}")  # fmt: skip
    print(
        f"ripple run, in one process (best of {len(probes)}): imports {split['imports']:.3f} s, "
        f"first solve {split['first_solve']:.3f} s (numba's cached kernels load), second solve "
        f"{split['second_solve']:.3f} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
