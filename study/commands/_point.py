"""Shared options and output of the commands that run one point (``case`` and ``run``)."""

from __future__ import annotations

import argparse
import json
import math
import sys

from solver.settings import Settings


def add_solver_arguments(p) -> None:
    """The solver's options of ``ripple run`` and ``ripple case``: resolution, model, stiffness,
    branches, output.

    Examples
    --------
    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> add_solver_arguments(p)
    >>> p.parse_args(["--stiffness", "0"]).stiffness  # load control
    0.0
    """
    p.add_argument("--delta-max", type=float, default=1.0, help="deepest approach (Guduru units)")
    p.add_argument("--refine", type=float, default=1.0, help="scale every automatic resolution")
    p.add_argument("--d-rho", type=float, default=None, help="radial spacing override")
    p.add_argument("--d-d", type=float, default=None, help="displacement step override (eps)")
    p.add_argument("--model", choices=("auto", "axisym", "2d"), default="auto",
                   help="solver: auto (the scene decides), axisym (radial mesh), 2d (FFT grid)")  # fmt: skip
    p.add_argument("--grid-n", type=int, default=None, help="2D grid: cells per side override")
    p.add_argument("--grid-h", type=float, default=None, help="2D grid: cell side override")
    p.add_argument("--stiffness", type=stiffness, default=math.inf, metavar="K",
                   help="stage spring K in 3 pi R w / (c_r^2/R): a number, inf (displacement "
                        "control, default) or 0 (load control); radial mesh only")  # fmt: skip
    p.add_argument("--branches", choices=("stable", "all"), default="stable",
                   help="all: also trace the whole equilibrium curve, unstable branches "
                        "included (JSON 'equilibrium' with --curves, drawn on --plot)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--curves", action="store_true", help="include the curves in the JSON")
    p.add_argument("--plot", metavar="PATH", default=None, help="write the F-Delta figure (PNG)")


def stiffness(text: str) -> float:
    """``--stiffness``: a non-negative number, ``inf`` or ``0``.

    Examples
    --------
    >>> stiffness("inf"), stiffness("0.5")
    (inf, 0.5)
    """
    try:
        k = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r} (a number, inf or 0)") from None
    if math.isnan(k) or k < 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} is outside [0, inf]")
    return k


def add_surface_arguments(p) -> None:
    """Scene options that need the 2D solver: waviness, an off-centre sphere, a height map.

    Examples
    --------
    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> add_surface_arguments(p)
    >>> p.parse_args(["--surface", "waviness", "--offset", "1.5"]).offset
    [1.5]
    """
    g = p.add_argument_group("2D surface (waviness, an offset or a height map: the 2D grid)")
    g.add_argument("--surface", choices=("concentric", "waviness"), default=None,
                   help="concentric ripples (default) or one-directional waviness along X with "
                        "the same wavenumber and amplitude")  # fmt: skip
    g.add_argument("--offset", type=float, nargs="+", default=None, metavar="X",
                   help="sphere axis offset from the ripple centre (X [Y], units sqrt(R eps))")  # fmt: skip
    g.add_argument("--height-map", default=None, metavar="FILE.npy",
                   help="measured surface height U (2D .npy, toward the sphere positive)")  # fmt: skip
    g.add_argument("--map-spacing", type=float, default=None, metavar="H",
                   help="grid spacing of the height map (in --map-units)")  # fmt: skip
    g.add_argument("--map-units", choices=("normalized", "physical"), default="normalized",
                   help="height map in eps and sqrt(R eps) (normalized) or metres (physical: needs "
                        "--radius --modulus --work --spacing; mu then follows from them)")  # fmt: skip
    for name in ("radius", "modulus", "work", "spacing"):
        g.add_argument(f"--{name}", type=float, default=None, help=argparse_help(name))


def argparse_help(name: str) -> str:
    """The help text of a physical height map's option ``name``.

    Examples
    --------
    >>> argparse_help("work")
    'work of adhesion w (J/m^2), physical height map only'
    """
    return {
        "radius": "sphere radius R (m), physical height map only",
        "modulus": "combined modulus E* (Pa), physical height map only",
        "work": "work of adhesion w (J/m^2), physical height map only",
        "spacing": "LJ equilibrium spacing eps (m), physical height map only",
    }[name]


def surface_scene(scene, args):
    """Wrap ``scene`` in a :class:`solver.surface.Scene2D` when the surface options ask for it.

    Examples
    --------
    Without surface options the scene stays the radial one:

    >>> import argparse
    >>> from solver.params import Scene
    >>> scene = Scene(4.0, 0.05, 1.0)
    >>> surface_scene(scene, argparse.Namespace()) is scene
    True
    """
    from solver.params import PhysicalScene
    from solver.surface import Scene2D

    surface = getattr(args, "surface", None)
    offset = getattr(args, "offset", None)
    hmap = getattr(args, "height_map", None)
    if surface is None and offset is None and hmap is None:
        return scene
    if offset is not None and len(offset) > 2:
        raise ValueError(f"offset takes X or X Y, got {len(offset)} values")
    off = (*offset, 0.0)[:2] if offset else (0.0, 0.0)
    if hmap is not None:
        if surface is not None:
            raise ValueError("surface: give either --surface or --height-map, not both")
        if args.map_spacing is None:
            raise ValueError("map_spacing: --height-map needs --map-spacing H")
        phys = None
        if args.map_units == "physical":
            vals = [args.radius, args.modulus, args.work, args.spacing]
            if any(v is None for v in vals):
                raise ValueError(
                    "physical: --map-units physical needs --radius --modulus --work --spacing"
                )
            phys = PhysicalScene(*vals)
        return Scene2D.from_height_map_file(
            hmap, args.map_spacing, scene.mu, scene.delta_max, args.map_units, phys, off
        )
    return Scene2D(scene, surface or "concentric", off)


def settings_from_args(args, pressure_at=()) -> Settings:
    """The :class:`solver.settings.Settings` of the solver's options (``pressure_at``: where to
    keep pressures).

    Examples
    --------
    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> add_solver_arguments(p)
    >>> settings_from_args(p.parse_args(["--refine", "0.5"])).refine
    0.5
    """
    return Settings(
        refine=args.refine,
        d_rho=args.d_rho,
        d_d=args.d_d,
        pressure_at=pressure_at,
        model=getattr(args, "model", "auto"),
        grid_n=getattr(args, "grid_n", None),
        grid_h=getattr(args, "grid_h", None),
        stiffness=getattr(args, "stiffness", math.inf),
        branches=getattr(args, "branches", "stable"),
    )


def progress_bar():
    """A tqdm bar on a terminal, nothing otherwise (pipes and CI stay clean).

    Examples
    --------
    Off a terminal (a pipe, CI) there is no bar: a no-op close.

    >>> update, close = progress_bar()
    >>> update is None or callable(update), close() is None
    (True, True)
    """
    if not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=1, unit="step", leave=False, file=sys.stderr)

    def update(done, total):
        bar.total = total
        bar.n = done
        bar.refresh()

    return update, bar.close


def solve_and_emit(scene, args, pressure_at=(), extra: dict | None = None) -> int:
    """Run ``scene`` (its surface from the arguments) through :func:`solver.run.run_point` with a
    progress bar, and print the result (:func:`emit`); the exit status.

    Examples
    --------
    >>> import argparse
    >>> from solver.params import Scene
    >>> p = argparse.ArgumentParser()
    >>> add_solver_arguments(p); add_surface_arguments(p)
    >>> solve_and_emit(Scene(4.0, 0.05, 1.0, delta_max=0.3), p.parse_args(["--refine", "0.35", "--json"]))  # doctest: +ELLIPSIS
    {"xi1": 4.0, ...}
    0
    """
    from solver.run import run_point  # (the solver's libraries load when it runs, not to parse)

    scene = surface_scene(scene, args)
    update, close = progress_bar()
    try:
        result = run_point(scene, settings_from_args(args, pressure_at), progress=update)
    finally:
        close()
    return emit(result, args, extra)


def emit(result, args, extra: dict | None = None) -> int:
    """Print a run's result (a table, or JSON with ``--json``; a figure with ``--plot``); the exit
    status.

    Examples
    --------
    Its caller is :func:`solve_and_emit` (``ripple run``'s example).
    """
    out = result.to_dict(curves=args.curves)  # jumps are in it with or without curves
    if extra:
        out.update(extra)
    if args.plot:
        from study.plots import save_run_figure

        save_run_figure(result, args.plot)
        out["plot"] = args.plot
    if args.json:
        print(json.dumps(out, default=float))
    else:
        print(f"model            {result.model} ({result.model_reason})")
        print(
            f"scene            xi1 = {result.xi1:.6g}, xi2 = {result.xi2:.6g}, mu = {result.mu:.6g}"
        )
        print(f"status           {result.status} (converged: {result.converged}) {result.message}")
        print(f"pull-off F_c     {result.pull_off_force:.5f}   [3 pi R w]")
        print(f"dissipated W_d   {result.dissipated_energy:.5f}   [3 pi w c_r^2]")
        print(f"jumps            {result.n_jumps}")
        if math.isfinite(result.stiffness):
            kind = "load control" if result.stiffness == 0.0 else "stage spring"
            print(f"stiffness K      {result.stiffness:g}   [3 pi R w / (c_r^2/R)] ({kind})")
        if result.equilibrium is not None:
            c = result.equilibrium
            print(f"equilibrium      {len(c)} states, {int((~c.stable).sum())} unstable, "
                  f"{len(c.info.get('folds', []))} folds, {c.info.get('wall_time_s', 0):.2f} s")  # fmt: skip
        r = result.resolution
        if result.model == "2d":
            ny, hx = r.get("grid_ny", r.get("grid_n")), r.get("grid_h", 0)
            hy = r.get("grid_hy", hx)
            cell = f"h = {hx:.4g}" if hy == hx else f"h = {hx:.4g} x {hy:.4g}"
            print(f"resolution       {r.get('grid_n')} x {ny} cells, {cell}, side = "
                  f"{r.get('grid_side', 0):.4g}, dD = {r.get('d_d', 0):.4g}")  # fmt: skip
            app = result.approach
            if app.contact_area is not None and len(app):
                # the deepest state (solver.contact2d: H <= 1), c_r units
                print(f"contact at D_max area {app.contact_area[-1]:.4g} c_r^2, extents "
                      f"{app.extent_x[-1]:.4g} x {app.extent_y[-1]:.4g} c_r (X x Y), "
                      f"{int(app.n_patches[-1])} patch(es)")  # fmt: skip
        else:
            print(f"resolution       {_annuli(r)}, d_rho = {r.get('d_rho', 0):.4g}, "
                  f"dD = {r.get('d_d', 0):.4g}")  # fmt: skip
        print(f"wall time        {result.wall_time_s:.2f} s")
        for k, v in (extra or {}).items():
            if v is not None:  # (a value the seed does not give is left out, not printed "None")
                print(f"{k:<16} {v}")
        for w in result.warnings:
            print(f"warning: {w}", file=sys.stderr)
        if args.plot:
            print(f"plot             {args.plot}")
    return 0 if result.converged else 1


def _annuli(resolution: dict) -> str:
    """The radial mesh's size: a mesh that moved with the contact says the largest it reached
    (its start, a few dozen annuli, says little of the run's cost)."""
    n0, n_max = resolution.get("n_nodes"), resolution.get("n_nodes_max")
    if n_max is None or n_max == n0:
        return f"{n0} annuli"
    remesh = resolution.get("n_remesh")
    moves = f", {remesh} remeshes" if remesh else ""
    return f"{n_max} annuli at most ({resolution.get('mesh', 'moving')} mesh from {n0}{moves})"
