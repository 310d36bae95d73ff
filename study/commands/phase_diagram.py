"""``ripple phase-diagram``: strengthening/weakening map of a surrogate, one panel per mu (PNG)."""

from __future__ import annotations

import argparse
import sys

HELP = "plot the surrogate's strengthening/weakening map over (xi1, xi2), one panel per mu"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", required=True, help="model file written by `ripple fit`")
    parser.add_argument("--out", required=True, help="PNG file to write")
    parser.add_argument("--mu", type=float, nargs="+", default=None, help="panel mu values")
    parser.add_argument("--grid", type=int, default=160, help="grid points per axis")
    parser.add_argument("--dpi", type=int, default=120)


def run(args: argparse.Namespace) -> int:
    from study.phase import plot_phase_diagram
    from study.surrogate import load

    if args.grid < 8:
        raise ValueError(f"--grid = {args.grid} must be >= 8")
    if not str(args.out).lower().endswith(".png"):
        raise ValueError(f"--out {args.out} must be a .png file")
    model = load(args.model)
    lo, hi = model.bounds["mu"]
    for m in args.mu or []:
        if not lo <= m <= hi:
            sys.stderr.write(
                f"ripple phase-diagram: warning: mu = {m:g} is outside the training range "
                f"[{lo:g}, {hi:g}]; that panel is extrapolated\n"
            )
    out = plot_phase_diagram(model, args.out, args.mu, n_grid=args.grid, dpi=args.dpi)
    print(f"phase diagram written to {out}")
    return 0
