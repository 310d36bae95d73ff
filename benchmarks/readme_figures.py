"""Re-measure every figure README.md quotes, by the commands README.md gives beside them.

Run: ``python benchmarks/readme_figures.py [--demo]`` (from the repository root, in the venv the
README's first command makes; ``--demo`` also times ``ripple demo``, a few minutes).

Prints, section by section of the README, each quoted figure as it comes out now, with the machine:
the worked run (seed case A3 through :func:`solver.run_point`, with its smooth sphere and Guduru's
analytic cycle), the worked sweep of ``examples/study.toml`` (points, failures, wall time), the
fit's cross-validation and the query of the README, the phase diagram's wall time.  Timings are
the machine's; the solver's speed against its baseline is ``benchmarks/bench_solver.py``'s
(docs/solver.md).  Copy changed figures into the README by hand: they are few, and each is read
where the README quotes it.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine

from solver import run_point, seed_case
from solver.reference import analytic_cycle

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples" / "study.toml"
#: The README's query.
QUERY = "--xi1 10 --xi2 0.1 --mu 1.2"


def ripple(args: str, cwd: Path) -> tuple[str, float]:
    """``ripple ARGS`` (the venv's console script) in ``cwd``: its stdout and wall time."""
    exe = Path(sys.executable).with_name("ripple")
    t0 = time.perf_counter()
    out = subprocess.run(
        f"{exe} {args}", shell=True, cwd=cwd, capture_output=True, text=True, check=True
    )
    return out.stdout + out.stderr, time.perf_counter() - t0


def grab(pattern: str, text: str) -> str:
    m = re.search(pattern, text)
    return m.group(1) if m else "(not found)"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demo", action="store_true", help="also time `ripple demo` (minutes)")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")

    print("\n== a run (README: 'A run')")
    scene = seed_case("A3")
    r = run_point(scene)
    smooth = run_point(scene.smooth())
    g = analytic_cycle(scene.xi1, scene.xi2)
    print(f"A3: converged {r.converged}, F_c {r.pull_off_force:.4f}, W_d {r.dissipated_energy:.4f}, "
          f"jumps {r.n_jumps}, warnings {len(r.warnings)}")  # fmt: skip
    print(f"A3's smooth sphere (mu = {scene.mu:g}): F_c {smooth.pull_off_force:.4f}")
    print(f"Guduru's displacement-controlled cycle (zero range): F_c {g.pull_off_force:.4f}")

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        print("\n== a sweep (README: 'A sweep')")
        out, t = ripple(f"sweep {SPEC} --store study.zarr --workers 2 --no-progress", tmp)
        print(f"points: {grab(r'this run: (.*?) in', out)}; wall {t:.1f} s (2 workers)")

        print("\n== a fit and a query (README: 'A fit and a query')")
        out, t = ripple("fit --store study.zarr --out model.json", tmp)
        median = grab(r"median relative error ([0-9.]+%)", out)
        # the default fit's report puts the plain GP's figures beside its own ("a | b")
        right, scored = (
            grab(r"regime: ([0-9.]+)", out),
            grab(r"regime: [0-9.| ]+ of ([0-9]+)", out),
        )
        chosen, verdict = grab(r"(model: [^\n]*)", out), grab(r"(quality: [a-z ]+)", out)
        print(f"fit: {t:.1f} s; {chosen}; {verdict}")
        print(f"F_c median relative error (5-fold CV) {median}; regime right "
              f"{right} of {scored} held-out rippled points")  # fmt: skip
        out, _ = ripple(f"query --surrogate model.json {QUERY} --json", tmp)
        q = json.loads(out.strip().splitlines()[-1])
        print(f"query {QUERY}: F_c {q['pull_off_force']:.3f} (95%: {q['pull_off_force_lo95']:.3f} "
              f"to {q['pull_off_force_hi95']:.3f}), P(strengthening) {q['p_strengthening']:.2f}")  # fmt: skip

        print("\n== a phase diagram (README: 'A phase diagram')")
        _out, t = ripple("phase-diagram --surrogate model.json --out phase.png --mu 1 1.5", tmp)
        print(f"phase diagram: {t:.1f} s")

        if args.demo:
            print("\n== the first command's demo (README: 'Set up')")
            out, t = ripple("demo --out demo --no-progress", tmp)
            print(f"ripple demo: {t:.0f} s; {grab(r'this run: (.*?) in', out)}")


if __name__ == "__main__":
    main()
