"""``ripple refine``: add solver runs where the regime boundary is least certain, then refit."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from study.commands._surrogate import add_surrogate_argument, surrogate_path

HELP = "adaptive sampling: run N new points at the uncertain regime boundary, refit the model"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ripple refine``: the store, the surrogate, the budget and batch, the
    candidates, the cluster's.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["refine"]).parse_args(["refine", "--store", "s.zarr", "--surrogate", "m.json", "--budget", "16"]).budget
    16
    """
    parser.add_argument("--store", required=True, help="sweep store to extend")
    add_surrogate_argument(parser)
    parser.add_argument("--budget", type=int, required=True, help="number of new solver runs")
    parser.add_argument("--batch", type=int, default=None, help="points per cluster batch")
    parser.add_argument(
        "--out", default=None, help="new model file (default: overwrite the --surrogate file)"
    )
    parser.add_argument(
        "--variance-fraction",
        type=float,
        default=0.25,
        help="fraction of picks by maximum variance instead of straddle (default 0.25)",
    )
    parser.add_argument("--candidates", type=int, default=4096, help="Sobol candidate set size")
    parser.add_argument("--seed", type=int, default=0, help="seed of the Sobol candidates")
    parser.add_argument(
        "--folds",
        type=int,
        default=None,
        help="k-fold validation of the final fit (default: the model's)",
    )
    parser.add_argument("--workers", type=int, default=None, help="local Dask workers")
    parser.add_argument("--scheduler", default=None, help="address of a running Dask scheduler")
    parser.add_argument(
        "--wait",
        action="store_true",
        help="if another process is writing the store, wait for it instead of stopping (exit 2)",
    )


def run(args: argparse.Namespace) -> int:
    """Spend the budget on the regime boundary (:func:`study.surrogate.active.refine`) and write
    the refitted model; the exit status.

    Examples
    --------
    >>> from study.cli import main
    >>> main(["refine", "--store", "s.zarr", "--surrogate", "m.json", "--budget", "0"])
    2
    """
    from study.surrogate import format_report, load
    from study.surrogate.active import refine

    if args.budget < 1:
        raise ValueError(f"--budget = {args.budget} must be >= 1")
    if args.batch is not None and args.batch < 1:
        raise ValueError(f"--batch = {args.batch} must be >= 1")
    if not Path(args.store).exists():
        raise FileNotFoundError(f"store {args.store} does not exist")
    path = surrogate_path(args, "refine")
    model = load(path)
    out = Path(args.out or path)
    sweep_kwargs = {"workers": args.workers, "scheduler": args.scheduler}
    new, pts = refine(
        args.store,
        model,
        args.budget,
        batch=args.batch,
        n_candidates=args.candidates,
        variance_fraction=args.variance_fraction,
        seed=args.seed,
        cv_folds=args.folds,
        sweep_kwargs=sweep_kwargs,
        log=lambda m: sys.stderr.write(f"ripple refine: {m}\n"),
        wait=args.wait,
    )
    new.save(out)
    print(f"added {len(pts)} points to {args.store}")
    print(format_report(new))
    print(f"model written to {out}")
    return 0
