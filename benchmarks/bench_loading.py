"""Cost of the instrument's loading: the whole equilibrium curve against the displacement-
controlled run of the same scene, and the stage stiffness at K = inf against the solver before it.

Run: ``python benchmarks/bench_loading.py [--repeat 3] [--base REV] [--jkr]``.

Both comparisons run in one process, interleaved (A, B, A, B, ...), best of ``--repeat``:

* tracing: ``Settings(branches="all")``'s curve (its own wall time, ``Result.equilibrium.info``)
  over the displacement-controlled ``run_point`` of the same scene (goal: at most 3x), and the
  whole ``run_point(branches="all")`` over it (``all/path``: the path, keeping its states, plus
  the curve, which takes its stable stretches from those states and traces by continuation only
  from each run's end across the folds and unstable stretches);
* K = inf: ``run_point`` now against ``run_point`` of the solver package at git revision ``REV``
  (default: the commit before the stage spring), exported beside it as ``solver_base``: the
  ratio shows the cost, and the largest difference of F_c, W_d and every recorded force (the
  records were identical when the spring landed; later solver changes move them within the
  solver's tolerance);
* ``--jkr``: also A2's ripple at mu = 5, 10 and 20, where path and curve move their meshes with
  the contact edge (~3 min; those best of ``min(--repeat, 2)``).
"""

from __future__ import annotations

import argparse
import importlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine

from solver.params import Scene, seed_case
from solver.run import run_point
from solver.settings import Settings

#: The commit before the stage spring (solver/path/loading.py) landed.
BASE_REV = "c311973"

SCENES = {
    "smooth mu=1": Scene(0.0, 0.0, 1.0, label="smooth"),
    "A2": seed_case("A2"),
    "A3": seed_case("A3"),
    "A4": seed_case("A4"),
}


def base_solver(rev: str):
    """The ``solver`` package at ``rev``, importable as ``solver_base`` (its own imports
    rewritten), for running the old path in this process."""
    root = Path(__file__).resolve().parents[1]
    tmp = Path(tempfile.mkdtemp(prefix="solver_base_"))
    tar = subprocess.run(["git", "-C", str(root), "archive", rev, "solver"], check=True,
                         capture_output=True).stdout  # fmt: skip
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=tar, check=True)
    (tmp / "solver").rename(tmp / "solver_base")
    for f in (tmp / "solver_base").rglob("*.py"):
        text = f.read_text()
        text = text.replace("from solver.", "from solver_base.").replace(
            "import solver.", "import solver_base."
        )
        text = text.replace("from solver import", "from solver_base import")
        f.write_text(text)
    sys.path.insert(0, str(tmp))
    return importlib.import_module("solver_base.run"), importlib.import_module("solver_base.params")


def record_difference(now, base) -> str:
    """The largest difference between two runs' records: F_c, W_d and every recorded force (the
    same schedule), or where the records differ in length.  The base is the solver before the
    stage spring, and what landed after it (issue 16's path) changes records within the solver's
    tolerance: "0" means identical."""
    if len(now.approach.force) != len(base.approach.force) or len(now.retraction.force) != len(
        base.retraction.force
    ):
        return "records of different length"
    diffs = [abs(now.pull_off_force - base.pull_off_force),
             abs(now.dissipated_energy - base.dissipated_energy)]  # fmt: skip
    for a, b in ((now.approach.force, base.approach.force),
                 (now.retraction.force, base.retraction.force)):  # fmt: skip
        diffs.append(max((abs(x - y) for x, y in zip(a, b, strict=True)), default=0.0))
    return f"{max(diffs):.1e}" if max(diffs) > 0.0 else "0"


def timed(fn):
    t0 = time.perf_counter()
    r = fn()
    return time.perf_counter() - t0, r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--base", default=BASE_REV, help="git revision of the K = inf baseline")
    ap.add_argument(
        "--jkr", action="store_true", help="also A2's ripple at mu = 5, 10, 20 (~3 min)"
    )
    args = ap.parse_args(argv)
    print(f"machine: {machine()}; BLAS/numba threads pinned to 1")
    base_run, base_params = base_solver(args.base)
    run_point(Scene(0.0, 0.0, 1.0))  # warm-up: numba cache, imports
    base_run.run_point(base_params.Scene(0.0, 0.0, 1.0))

    print(f"\nK = inf against {args.base} (best of {args.repeat}, interleaved)")
    print(f"{'scene':<12} {'now s':>8} {'base s':>8} {'ratio':>6}  largest difference")
    for name, scene in SCENES.items():
        old_scene = base_params.Scene(scene.xi1, scene.xi2, scene.mu, scene.delta_max)
        now, base = [], []
        for _ in range(args.repeat):
            now.append(timed(lambda sc=scene: run_point(sc)))
            base.append(timed(lambda sc=old_scene: base_run.run_point(sc)))
        tn, rn = min(now, key=lambda x: x[0])
        tb, rb = min(base, key=lambda x: x[0])
        print(f"{name:<12} {tn:>8.3f} {tb:>8.3f} {tn / tb:>6.2f}  {record_difference(rn, rb)}")

    scenes = dict(SCENES)
    if args.jkr:
        a2 = seed_case("A2")
        for mu in (5.0, 10.0, 20.0):
            scenes[f"A2 ripple mu={mu:g}"] = Scene(a2.xi1, a2.xi2, mu)
    print(f"\nwhole curve against the displacement-controlled run (best of {args.repeat})")
    # (N: the largest mesh each used; on the JKR side both move it with the edge)
    # (states: the curve's, of which "from path" are the path's own; the rest by continuation)
    print(f"{'scene':<16} {'N path':>6} {'N curve':>7} {'states':>6} {'from path':>9} "
          f"{'folds':>5} {'path s':>8} {'curve s':>8} {'ratio':>6} {'all s':>8} "
          f"{'all/path':>8}")  # fmt: skip
    for name, scene in scenes.items():
        rep = min(args.repeat, 2) if scene.mu >= 3 else args.repeat
        path, curve, whole = [], [], []
        for _ in range(rep):
            path.append(timed(lambda sc=scene: run_point(sc)))
            t_all, r = timed(lambda sc=scene: run_point(sc, Settings(branches="all")))
            curve.append((r.equilibrium.info["wall_time_s"], r))
            whole.append(t_all)
        tp, rp = min(path, key=lambda x: x[0])
        tc, rc = min(curve, key=lambda x: x[0])
        ta = min(whole)
        info = rc.equilibrium.info
        n_path = rp.resolution.get("n_nodes_max", rp.resolution["n_nodes"])
        n_curve = info.get("n_nodes_max", info["n_nodes"])
        print(f"{name:<16} {n_path:>6} {n_curve:>7} {info['n_states']:>6} "
              f"{info.get('n_path_states', 0):>9} {len(info['folds']):>5} {tp:>8.3f} "
              f"{tc:>8.3f} {tc / tp:>6.2f} {ta:>8.3f} {ta / tp:>8.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
