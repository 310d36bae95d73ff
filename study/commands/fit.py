"""``ripple fit``: fit the GP surrogate to a sweep store, print and store its validation report."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HELP = "fit the GP surrogate (F_c, W_d, regime) to a sweep store and write one JSON model file"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ripple fit``: the store, ``--out``, the folds, restarts and seed, the
    prior, the stiffness.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["fit"]).parse_args(["fit", "--store", "s.zarr", "--out", "m.json", "--folds", "0"]).folds
    0
    """
    parser.add_argument("--store", required=True, help="sweep store (Zarr) to fit")
    parser.add_argument("--out", required=True, help="model file to write (JSON; overwritten)")
    parser.add_argument("--folds", type=int, default=5, help="k of the k-fold validation; 0 skips")
    parser.add_argument("--restarts", type=int, default=5, help="optimizer restarts per GP")
    parser.add_argument("--seed", type=int, default=0, help="random state of restarts and folds")
    parser.add_argument(
        "--prior",
        choices=("auto", "none", "guduru"),
        default="auto",
        help="auto (default): the physics-informed surrogate wherever Guduru's cycle applies (one "
        "delta_max, displacement control), else the plain GP; guduru: the physics-informed "
        "surrogate (Guduru's cycle at the store's delta_max as the prior of ln F_c and s, ~15 s "
        "of analytic cycles; the report shows it beside the plain GP); none: the plain GP",
    )
    # Every command overwrites its output files (the store alone is resumed, never overwritten):
    # --force is still accepted, with a note.
    parser.add_argument("--force", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument(
        "--stiffness",
        type=float,
        default=None,
        metavar="K",
        help="a study with a stiffness axis: fit the points at this stage stiffness (a model "
        "describes one; inf: displacement control)",
    )
    parser.add_argument(
        "--delta-max",
        type=float,
        default=None,
        metavar="D",
        help="a study with a delta_max axis: fit the points at this delta_max only (default: all, "
        "delta_max the model's fourth input)",
    )
    parser.add_argument(
        "--offset-x",
        type=float,
        default=None,
        metavar="X",
        help="a study with an offset_x axis: fit the points where the sphere lands at this X "
        "(sqrt(R eps); a model describes one surface and offset)",
    )
    parser.add_argument("--json", action="store_true", help="print the report as JSON")


def run(args: argparse.Namespace) -> int:
    """Fit the surrogate to the store, write the model file and print its report; the exit status.

    Examples
    --------
    >>> from study.cli import main
    >>> main(["fit", "--store", "s.zarr", "--out", "m.json", "--folds", "1"])  # 1 fold cannot validate
    2
    """
    out = Path(args.out)
    if args.force:
        sys.stderr.write(
            "ripple fit: note: --force is no longer needed (outputs are overwritten)\n"
        )
    if args.folds < 0 or args.folds == 1:
        raise ValueError(f"--folds = {args.folds} must be 0 (skip) or >= 2")
    if args.restarts < 0:
        raise ValueError(f"--restarts = {args.restarts} must be >= 0")
    from study.store.schema import open_group

    # a path that is no study store fails here, in a second, not after the surrogate's libraries
    # have loaded (scikit-learn: most of 10 s on a loaded machine)
    open_group(args.store)
    from study.surrogate import fit_store, format_report
    from study.surrogate.quality import summary_line

    where = {
        k: v
        for k, v in (
            ("stiffness", args.stiffness),
            ("delta_max", args.delta_max),
            ("offset_x", args.offset_x),
        )
        if v is not None
    }
    model = fit_store(
        args.store,
        where=where or None,
        n_restarts=args.restarts,
        random_state=args.seed,
        cv_folds=args.folds,
        prior=None if args.prior == "none" else args.prior,
    )
    model.save(out)
    line = summary_line(model.quality)
    if args.json:
        print(json.dumps({"model": str(out), "quality": model.quality,
                          "prior_choice": model.fit_options.get("prior_choice"),
                          **model.to_json()["validation"]}))  # fmt: skip
    else:
        print(format_report(model))
        print(f"model written to {out}")
    if line:
        sys.stderr.write(f"ripple fit: {line}\n")
    return 0
