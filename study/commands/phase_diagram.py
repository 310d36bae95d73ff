"""``ripple phase-diagram``: strengthening/weakening map of a surrogate, one panel per mu (PNG).

A model with a ``delta_max`` input (its study varied the preload) is drawn at one delta_max
(``--delta-max``, inside the model's range; default its middle).  No units beyond those of
:mod:`study.phase`."""

from __future__ import annotations

import argparse
import sys

from study.commands._surrogate import add_surrogate_argument, surrogate_path

HELP = "plot the surrogate's strengthening/weakening map over (xi1, xi2), one panel per mu"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ripple phase-diagram``: the surrogate, ``--out``, the panels' mu, the grid,
    the dpi.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["phase-diagram"]).parse_args(["phase-diagram", "--surrogate", "m.json", "--out", "p.png", "--mu", "1", "2"]).mu
    [1.0, 2.0]
    """
    add_surrogate_argument(parser)
    parser.add_argument("--out", required=True, help="PNG file to write (overwritten)")
    parser.add_argument("--mu", type=float, nargs="+", default=None, help="panel mu values")
    parser.add_argument("--grid", type=int, default=160, help="grid points per axis")
    parser.add_argument("--dpi", type=int, default=120)
    parser.add_argument(
        "--guduru",
        action="store_true",
        help="overlay Guduru's zero-range boundary (his displacement-controlled F_c = 1/2) and "
        "hatch where his solution is invalid (off by default: ~0.5-1.5 min of analytic cycles)",
    )
    parser.add_argument(
        "--guduru-grid",
        type=int,
        nargs=2,
        default=(40, 30),
        metavar=("N_XI1", "N_XI2"),
        help="grid of Guduru's field (default 40 30; one analytic cycle per point)",
    )
    parser.add_argument(
        "--delta-max",
        type=float,
        default=None,
        help="deepest approach Delta_max, c_r^2/R: the panels' for a model whose study varied it "
        "(default: the middle of its range), and that of Guduru's cycle (default: the panels', "
        "else the model's recorded study delta_max, else 1)",
    )


def run(args: argparse.Namespace) -> int:
    """Draw the surrogate's phase diagram to ``--out`` (PNG); the exit status.

    Examples
    --------
    >>> from study.cli import main
    >>> main(["phase-diagram", "--surrogate", "m.json", "--out", "p.pdf"])  # a PNG only
    2
    """
    from study.plots.phase import plot_phase_diagram
    from study.surrogate import load

    if args.grid < 8:
        raise ValueError(f"--grid = {args.grid} must be >= 8")
    if not str(args.out).lower().endswith(".png"):
        raise ValueError(f"--out {args.out} must be a .png file")
    model = load(surrogate_path(args, "phase-diagram"))
    from study.surrogate.quality import summary_line

    line = summary_line(model.quality)
    if line:  # every panel is an answer of the model: say it once, before drawing
        sys.stderr.write(f"ripple phase-diagram: {line}\n")
    lo, hi = model.bounds["mu"]
    for m in args.mu or []:
        if not lo <= m <= hi:
            sys.stderr.write(
                f"ripple phase-diagram: warning: mu = {m:g} is outside the training range "
                f"[{lo:g}, {hi:g}]; that panel is extrapolated\n"
            )
    from study.phase import panel_delta_max

    try:
        dm = panel_delta_max(model, args.delta_max)  # None: the model has no delta_max input
    except ValueError as exc:
        raise ValueError(f"--delta-max: {exc}") from None  # (the flag's name, for the CLI)
    fitted = model.study_delta_max
    if dm is None and args.delta_max is not None and fitted is None and not args.guduru:
        raise ValueError(
            "--delta-max: this model records no delta_max (not an input) and answers at its "
            "study's; it sets Guduru's overlay only: add --guduru"
        )
    guduru = None
    if args.guduru and model.surface["kind"] != "concentric":
        raise ValueError(
            f"--guduru: Guduru's solution is that of concentric ripples; this model describes "
            f"{model.surface['kind']} (drop --guduru)"
        )
    if args.guduru:
        from study.phase import guduru_field_for

        at = [v for v in (dm, args.delta_max, fitted) if v is not None]
        n1, n2 = args.guduru_grid
        guduru = guduru_field_for(model, n1, n2, delta_max=at[0] if at else 1.0)
    out = plot_phase_diagram(
        model, args.out, args.mu, n_grid=args.grid, dpi=args.dpi, guduru=guduru, delta_max=dm
    )
    print(f"phase diagram written to {out}")
    return 0
