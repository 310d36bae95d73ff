"""Redraw every figure in ``docs/figures/`` by the commands the docs give beside it, and copy it there.

Run: ``python benchmarks/doc_figures.py [--work DIR] [--only NAME ...]`` from the repository root,
in the venv the README's first command makes.  Each figure comes from the package's commands:

* ``phase_diagram.png`` (README): ``ripple demo --out WORK/demo``'s ``phase-diagram.png``;
* ``phase_diagram_jkr.png`` (docs/surrogate.md): ``ripple sweep --preset jkr-narrow``, ``ripple fit``,
  ``ripple phase-diagram --mu 10 --guduru --dpi 110``;
* ``phase_diagram_waviness.png`` (README, docs/2d.md): ``ripple sweep --preset waviness``,
  ``ripple fit``, ``ripple phase-diagram --mu 1 1.5 2`` (straight ripples beside the demo's
  concentric ones);
* ``work_precision.png`` (docs/studies.md): ``ripple bench accuracy --surrogate`` the demo's model;
* ``failure_analytic.png`` (docs/studies.md): map (a) of :mod:`study.failure_maps` at ``mu = 1.6``,
  ``refine = 0.5`` (notebook 03's cell, :func:`study.plots.plot_analytic_map`);
* ``fit_curve_example.png`` (README, docs/fit-curve.md): ``benchmarks/fit_curve_example.py``
  (the example record and ``ripple fit-curve ... --plot``).

What is in ``WORK`` is reused: a finished store is not swept again (``ripple demo`` and
``ripple sweep`` resume it), so a second run costs the fits and the drawing only.  Costs on a
quiet 2-core machine: the jkr-narrow sweep about 2 minutes, the waviness one about 8, the
demo about 2, the bench about 1.  Prints
each command, its wall time and the machine.  Look at every picture before committing it.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

from _common import machine

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
NAMES = (
    "phase_diagram",
    "phase_diagram_jkr",
    "phase_diagram_waviness",
    "work_precision",
    "failure_analytic",
    "fit_curve_example",
)


def ripple(args: list[str], cwd: Path) -> float:
    """``ripple ARGS`` (the venv's console script) in ``cwd``, its output shown; its wall time."""
    exe = Path(sys.executable).with_name("ripple")
    print("$ ripple " + " ".join(args), flush=True)
    t0 = time.perf_counter()
    subprocess.run([str(exe), *args], cwd=cwd, check=True)
    return time.perf_counter() - t0


def demo(work: Path) -> Path:
    t = ripple(["demo", "--out", "demo", "--no-progress"], work)
    print(f"ripple demo: {t:.0f} s")
    return work / "demo"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", default="doc-figures", help="working folder (kept, reused)")
    ap.add_argument("--only", nargs="+", choices=NAMES, default=NAMES, help="these figures")
    args = ap.parse_args(argv)
    work = Path(args.work).resolve()
    work.mkdir(parents=True, exist_ok=True)
    print(f"machine: {machine()}")
    done = {}
    need_demo = {"phase_diagram", "work_precision"} & set(args.only)
    demo_dir = demo(work) if need_demo else None
    if "phase_diagram" in args.only:
        done["phase_diagram"] = demo_dir / "phase-diagram.png"
    if "phase_diagram_jkr" in args.only:
        t = ripple(["sweep", "--preset", "jkr-narrow", "--store", "jkr.zarr", "--workers", "2",
                    "--no-progress"], work)  # fmt: skip
        print(f"jkr sweep: {t:.0f} s")
        t = ripple(["fit", "--store", "jkr.zarr", "--out", "jkr-model.json"], work)
        print(f"jkr fit: {t:.0f} s")
        t = ripple(["phase-diagram", "--surrogate", "jkr-model.json", "--mu", "10", "--guduru",
                    "--out", "phase_jkr.png", "--dpi", "110"], work)  # fmt: skip
        print(f"jkr phase diagram: {t:.0f} s")
        done["phase_diagram_jkr"] = work / "phase_jkr.png"
    if "phase_diagram_waviness" in args.only:
        t = ripple(["sweep", "--preset", "waviness", "--store", "waviness.zarr", "--workers",
                    "2", "--no-progress"], work)  # fmt: skip
        print(f"waviness sweep: {t:.0f} s")
        t = ripple(["fit", "--store", "waviness.zarr", "--out", "waviness-model.json"], work)
        print(f"waviness fit: {t:.0f} s")
        t = ripple(["phase-diagram", "--surrogate", "waviness-model.json", "--mu", "1", "1.5",
                    "2", "--out", "phase_waviness.png"], work)  # fmt: skip
        print(f"waviness phase diagram: {t:.0f} s")
        done["phase_diagram_waviness"] = work / "phase_waviness.png"
    if "work_precision" in args.only:
        t = ripple(["bench", "accuracy", "--surrogate", str(demo_dir / "model.json"), "--out",
                    "bench", "--quiet"], work)  # fmt: skip
        print(f"bench accuracy: {t:.0f} s")
        done["work_precision"] = work / "bench" / "work_precision.png"
    if "failure_analytic" in args.only:
        from solver.settings import Settings
        from study import failure_maps as fm
        from study.plots import plot_analytic_map

        t0 = time.perf_counter()
        amap = fm.analytic_error_map(mu=1.6, settings=Settings(refine=0.5))
        out = work / "failure_analytic.png"
        plot_analytic_map(amap, path=out)
        print(f"failure map (a): {time.perf_counter() - t0:.0f} s")
        done["failure_analytic"] = out
    if "fit_curve_example" in args.only:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, str(ROOT / "benchmarks" / "fit_curve_example.py")],
                       cwd=ROOT, check=True)  # fmt: skip
        print(f"fit-curve example: {time.perf_counter() - t0:.0f} s (drawn in place)")
    for name, src in done.items():
        shutil.copyfile(src, FIGURES / f"{name}.png")
        print(f"{FIGURES / f'{name}.png'} <- {src}")


if __name__ == "__main__":
    main()
