"""``ripple run``: one scene, given by (xi1, xi2) or by the seed's (a1, a2, a3), and mu."""

from __future__ import annotations

from solver.params import Scene
from study.commands._point import add_solver_arguments, add_surface_arguments, solve_and_emit

HELP = "run the BEM approach-retraction cycle for one scene"


def add_arguments(p) -> None:
    """The options of ``ripple run``: the scene (xi's or a's), ``--pressure-at``, the solver's and
    the surface's.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["run"]).parse_args(["run", "--xi1", "4", "--xi2", "0.05", "--mu", "1", "--pressure-at", "2", "3"]).pressure_at
    [2.0, 3.0]
    """
    g = p.add_argument_group("scene (either xi1 and xi2, or a1, a2 and a3)")
    g.add_argument("--xi1", type=float)
    g.add_argument("--xi2", type=float)
    g.add_argument("--a1", type=float)
    g.add_argument("--a2", type=float)
    g.add_argument("--a3", type=float)
    p.add_argument("--mu", type=float, required=True, help="Tabor parameter")
    p.add_argument("--pressure-at", type=float, nargs="*", default=(), metavar="D",
                   help="D values at which to record pressure distributions")  # fmt: skip
    add_solver_arguments(p)
    add_surface_arguments(p)


def scene_from_args(args) -> Scene:
    """The scene of the arguments: ``--xi1 --xi2`` or ``--a1 --a2 --a3`` (not a mix), and ``--mu``.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> scene_from_args(build_parser(["run"]).parse_args(["run", "--xi1", "4", "--xi2", "0.05", "--mu", "1"])).xi1
    4.0
    """
    if getattr(args, "height_map", None) is not None and all(
        v is None for v in (args.xi1, args.xi2, args.a1, args.a2, args.a3)
    ):
        return Scene(0.0, 0.0, mu=args.mu, delta_max=args.delta_max)  # the map is the surface
    xi = (args.xi1, args.xi2)
    a = (args.a1, args.a2, args.a3)
    if all(v is not None for v in xi) and all(v is None for v in a):
        return Scene(xi1=args.xi1, xi2=args.xi2, mu=args.mu, delta_max=args.delta_max)
    if all(v is not None for v in a) and all(v is None for v in xi):
        return Scene.from_a(*a, mu=args.mu, delta_max=args.delta_max)
    raise ValueError("give either --xi1 and --xi2, or --a1, --a2 and --a3 (not a mix)")


def run(args) -> int:
    """Run the scene through the BEM and print the result; the exit status.

    Examples
    --------
    >>> from study.cli import main
    >>> main(["run", "--xi1", "4", "--xi2", "0.05", "--mu", "1", "--refine", "0.35", "--json"])  # doctest: +ELLIPSIS
    {"xi1": 4.0, "xi2": 0.05, "mu": 1.0, ...}
    0
    """
    return solve_and_emit(scene_from_args(args), args, tuple(args.pressure_at))
