"""``ripple demo``: the main job end to end (sweep -> Zarr store -> surrogate -> phase diagram).

A small built-in sweep over (xi1, xi2, mu) runs on a local Dask cluster (or ``--scheduler``), the
physics-informed GP surrogate (Guduru's cycle as the prior, ``ripple fit --prior guduru``) is
fitted to its store (its cross-validation report beside the plain GP's) and the phase diagram of
ripple strengthening / weakening is drawn.  Running it again resumes the store (finished points
are not recomputed).
"""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "run the demo study: sweep -> Zarr store -> GP surrogate -> phase-diagram PNG"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ripple demo``: ``--out``, ``--preset``, the cluster's.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["demo"]).parse_args(["demo", "--preset", "tiny", "--workers", "1"]).workers
    1
    """
    parser.add_argument("--out", default="ripple-demo", help="output folder (default ripple-demo)")
    parser.add_argument("--preset", default="demo", help="built-in sweep (default demo)")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes")
    parser.add_argument("--scheduler", default=None, help="address of a running Dask scheduler")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Sweep the preset, fit the surrogate and draw its phase diagram under ``--out``; the exit
    status.

    Examples
    --------
    An unknown preset is refused before the sweep starts (the reason on stderr):

    >>> import tempfile
    >>> from study.cli import main
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     main(["demo", "--out", tmp, "--preset", "no-such-preset"])  # doctest: +ELLIPSIS
    [1/3] sweep 'no-such-preset' -> ...
    2
    """
    from study.plots.phase import plot_phase_diagram
    from study.spec import load_preset
    from study.surrogate import fit_store, format_report
    from study.sweep import format_summary, run_sweep

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    store = out / f"{args.preset}.zarr"
    print(f"[1/3] sweep '{args.preset}' -> {store}")
    spec = load_preset(args.preset)
    summary = run_sweep(
        spec,
        store,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    print(format_summary(summary))
    print(f"[2/3] GP surrogate <- {store}")
    # the default fit: the physics-informed surrogate wherever it applies (the demo's study is
    # one); its report shows the plain GPs' k-fold scores beside it
    model = fit_store(store)
    model_path = model.save(out / "model.json")
    print(format_report(model))
    print(f"model written to {model_path}")
    png = out / "phase-diagram.png"
    print(f"[3/3] phase diagram -> {png}")
    # the panels at the mu the sweep ran (a few), not at points between them
    mus, finite = spec.mu_values()
    plot_phase_diagram(model, png, [float(m) for m in mus] if finite and len(mus) <= 4 else None)
    print(f"done: {store}, {model_path}, {png}")
    return 0 if summary["counts"]["failed"] == 0 else 1
