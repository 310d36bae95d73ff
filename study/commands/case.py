"""``ripple case A2|A3|A4``: the seed's three test cases through the BEM."""

from __future__ import annotations

from solver.params import SEED_CASES, seed_case
from study.commands._point import add_solver_arguments, add_surface_arguments, solve_and_emit

HELP = "run one of the seed's cases (A2, A3, A4) and compare with the published pull-off"


def add_arguments(p) -> None:
    """The options of ``ripple case``: the seed case, the solver's and the surface's options.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["case"]).parse_args(["case", "a4", "--refine", "0.5"]).case
    'A4'
    """
    p.add_argument("case", type=str.upper, choices=sorted(SEED_CASES), help="seed case")
    add_solver_arguments(p)
    add_surface_arguments(p)


def run(args) -> int:
    # (the solver's libraries load when it runs, not to parse)
    """Run the seed case through the BEM and print it beside the seed's and Guduru's pull-off; the
    exit status.

    Examples
    --------
    A4 coarse and shallow (an example, not the seed's numbers):

    >>> from study.cli import main
    >>> main(["case", "A4", "--refine", "0.35", "--delta-max", "0.3", "--json"])  # doctest: +ELLIPSIS
    {..."case": "A4"...}
    0
    """
    from solver.reference import guduru_pull_off_load_control

    scene = seed_case(args.case, delta_max=args.delta_max)
    meta = SEED_CASES[args.case]
    extra = {
        "case": args.case,
        "pull_off_seed": meta["pull_off_seed"],
        "pull_off_guduru": guduru_pull_off_load_control(scene.xi1, scene.xi2),
    }
    return solve_and_emit(scene, args, meta["pressure_d"], extra)
