"""``ripple bench accuracy``: the speed-accuracy (work-precision) chart of every model.

Runs :func:`study.accuracy.run_bench` and writes ``work_precision.png`` and
``work_precision.csv`` (one row per model, rung and scene) to ``--out``.  Errors are relative to the
axisymmetric BEM at ``refine = 2``; F_c in 3 pi R w, W_d in 3 pi w c_r^2, wall time in seconds on
one thread.  Models the package or the command line does not provide (the 2D BEM, the surrogate
without ``--surrogate``/``--store``) are skipped with a message, never filled in.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from solver.threads import pin_environment
from study.commands._surrogate import add_surrogate_argument, surrogate_path

# One thread for every math library before numpy is imported by the solver (timings).
pin_environment()

HELP = "benchmarks: 'accuracy' draws error against wall time for every model (work-precision)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``ripple bench``: the suite, ``--out``, ``--small``, the surrogate or store,
    ``--quiet``.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["bench"]).parse_args(["bench", "accuracy", "--small"]).small
    True
    """
    p.add_argument("suite", choices=("accuracy",), help="which benchmark ('accuracy')")
    p.add_argument(
        "--out", default="out/bench", help="output folder (default out/bench; files overwritten)"
    )
    p.add_argument(
        "--small",
        action="store_true",
        help="cheap subset (4 scenes, short ladders): about a minute on 2 cores, for CI",
    )
    add_surrogate_argument(p, required=False)
    p.add_argument(
        "--store", default=None, metavar="STORE", help="sweep store to fit a surrogate to"
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def run(args) -> int:
    """Run the benchmark suite and write its table and figure under ``--out``; the exit status.

    Examples
    --------
    A store that is not there is refused before anything runs (the reason on stderr):

    >>> from study.cli import main
    >>> main(["bench", "accuracy", "--store", "no-such-store.zarr"])
    2
    """
    from study.accuracy import format_table, run_bench, write_csv
    from study.plots.work_precision import plot_work_precision

    surrogate = surrogate_path(args, "bench")
    for name, path in (("--surrogate", surrogate), ("--store", args.store)):
        if path is not None and not Path(path).exists():
            raise FileNotFoundError(f"{name} {path} does not exist")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    bench = run_bench(args.small, model_path=surrogate, store_path=args.store, log=log)
    csv_path = write_csv(bench.rows, out / "work_precision.csv")
    png_path = plot_work_precision(bench, out / "work_precision.png")
    print(format_table(bench))
    print(f"table  {csv_path} ({len(bench.rows)} rows)")
    print(f"chart  {png_path}")
    print(f"total  {bench.wall_time_s:.1f} s")
    return 0
