"""``ripple demo``: the main job end to end (sweep -> Zarr store -> surrogate -> phase diagram).

A small built-in sweep over (xi1, xi2, mu) runs on a local Dask cluster (or ``--scheduler``), the
physics-informed GP surrogate (Guduru's cycle as the prior, ``ripple fit --prior guduru``) is
fitted to its store (with its cross-validation report; ``ripple fit`` adds the plain GP's beside
it) and the phase diagram of ripple strengthening / weakening is drawn.

Running it again costs what changed: a store with no pending point starts no cluster, a model file
whose digest (:mod:`study.surrogate.digest`: the store's points and the fit's settings) matches
the store is not refitted, and a figure drawn from that model at the same panels is not redrawn;
each step says which.  No units beyond those of the steps.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

HELP = "run the demo study: sweep -> Zarr store -> GP surrogate -> phase-diagram PNG"

#: The demo's fit: ``ripple fit``'s (``--prior auto``) without the plain GPs' second
#: cross-validation.
DEMO_FIT = {"prior": "auto", "compare_plain": False}

#: The PNG text key under which the phase diagram records what it was drawn from.
FIGURE_KEY = "ripple-drawn-from"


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


def finished_counts(store: Path, spec) -> dict | None:
    """The status counts of ``store`` where it holds ``spec``'s sweep with nothing pending (None
    otherwise: no store yet, another spec, a point or smooth reference still to run; the sweep
    then resumes it or says what is wrong)."""

    from study.store.schema import PENDING, STATUS_NAMES, open_group

    if not store.exists():
        return None
    root = open_group(store)
    stored, given = json.loads(root.attrs["spec"]), json.loads(spec.canonical_json())
    # (the description is prose: the sweep resumes across an edit of it, so does this)
    stored.pop("description", None)
    given.pop("description", None)
    if stored != given:
        return None
    status, smooth = root["status"][:], root["smooth_status"][:]
    if (status == PENDING).any() or (smooth == PENDING).any():
        return None
    counts = {name: int((status == code).sum()) for code, name in STATUS_NAMES.items()}
    return {**counts, "smooth": int(smooth.size)}


def figure_tag(model_path: Path, mus) -> str:
    """What a phase diagram is drawn from: the model file's digest and the panels' mu."""
    from study.store.provenance import versions
    from study.surrogate.digest import stored_digest

    what = [stored_digest(model_path), mus, versions().get("solver")]
    return hashlib.sha256(json.dumps(what).encode()).hexdigest()


def figure_is_current(png: Path, tag: str) -> bool:
    """Whether the PNG at ``png`` records ``tag`` (:func:`figure_tag`) as what it was drawn from."""
    if not png.exists():
        return False
    from PIL import Image  # (matplotlib's own dependency)

    try:
        with Image.open(png) as im:
            return im.text.get(FIGURE_KEY) == tag
    except OSError:
        return False


def run(args: argparse.Namespace) -> int:
    """Sweep the preset, fit the surrogate and draw its phase diagram under ``--out``; the exit
    status.

    Examples
    --------
    An unknown preset is refused before the sweep starts (the reason on stderr):

    >>> import tempfile
    >>> from study.cli import main
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     main(["demo", "--out", tmp, "--preset", "no-such-preset"])
    2
    """
    from study.spec import load_preset

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    store = out / f"{args.preset}.zarr"
    spec = load_preset(args.preset)
    counts = finished_counts(store, spec)
    if counts is not None:
        print(f"[1/3] sweep '{args.preset}': {store} is finished ({counts['done']} done, "
              f"{counts['failed']} failed, {counts['smooth']} smooth references): nothing to "
              "run")  # fmt: skip
        failed = counts["failed"]
    else:
        from study.sweep import format_summary, run_sweep

        print(f"[1/3] sweep '{args.preset}' -> {store}")
        summary = run_sweep(
            spec, store, workers=args.workers, scheduler=args.scheduler,
            progress=not args.no_progress,
        )  # fmt: skip
        print(format_summary(summary))
        failed = summary["counts"]["failed"]
    from study.surrogate.digest import model_is_current

    model_path = out / "model.json"
    # the default fit (the physics-informed surrogate wherever it applies; the demo's study is
    # one) without the plain GPs' k-fold column beside its report: that second cross-validation
    # was a third of the fit's time, and `ripple fit` still prints it
    if model_is_current(model_path, store, **DEMO_FIT):
        from study.surrogate.quality import summary_line

        print(f"[2/3] GP surrogate: {model_path} is the fit of {store} as it is now (the same "
              "points and fit settings): not refitted")  # fmt: skip
        quality = json.loads(model_path.read_text(encoding="utf-8")).get("quality")
        line = summary_line(quality)
        if line:
            print(f"  {line}")
        model = None
    else:
        from study.surrogate import fit_store, format_report

        print(f"[2/3] GP surrogate <- {store}")
        model = fit_store(store, **DEMO_FIT)
        model.save(model_path)
        print(format_report(model))
        print(f"model written to {model_path}")
    png = out / "phase-diagram.png"
    # the panels at the mu the sweep ran (a few), not at points between them
    mus, finite = spec.mu_values()
    panels = [float(m) for m in mus] if finite and len(mus) <= 4 else None
    tag = figure_tag(model_path, panels)
    if figure_is_current(png, tag):
        print(f"[3/3] phase diagram: {png} is drawn from {model_path} as it is: not redrawn")
    else:
        from study.plots.phase import plot_phase_diagram
        from study.surrogate import load

        print(f"[3/3] phase diagram -> {png}")
        plot_phase_diagram(
            model if model is not None else load(model_path), png, panels,
            metadata={FIGURE_KEY: tag},
        )  # fmt: skip
    print(f"done: {store}, {model_path}, {png}")
    return 0 if failed == 0 else 1
