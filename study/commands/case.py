"""``ripple case A2|A3|A4``: the seed's three test cases through the BEM."""

from __future__ import annotations

from solver.params import SEED_CASES, seed_case
from study.commands._point import (
    add_solver_arguments,
    add_surface_arguments,
    emit,
    progress_bar,
    settings_from_args,
    surface_scene,
)

HELP = "run one of the seed's cases (A2, A3, A4) and compare with the published pull-off"


def add_arguments(p) -> None:
    p.add_argument("case", type=str.upper, choices=sorted(SEED_CASES), help="seed case")
    add_solver_arguments(p)
    add_surface_arguments(p)


def run(args) -> int:
    # (the solver's libraries load when it runs, not to parse)
    from solver.reference import guduru_pull_off_load_control, guduru_validity
    from solver.run import run_point

    scene = seed_case(args.case, delta_max=args.delta_max)
    meta = SEED_CASES[args.case]
    update, close = progress_bar()
    try:
        result = run_point(
            surface_scene(scene, args), settings_from_args(args, meta["pressure_d"]),
            progress=update,
        )  # fmt: skip
    finally:
        close()
    validity = guduru_validity(scene.xi1, scene.xi2)
    extra = {
        "case": args.case,
        # (A2's seed gives no number, only "larger than its smooth counterpart")
        "pull_off_seed": meta["pull_off_seed"],
        "pull_off_guduru": guduru_pull_off_load_control(scene.xi1, scene.xi2),
        "guduru_valid": validity.valid,
    }
    if not validity.valid:
        # his number is printed for comparison, never as an answer: say so beside it
        extra["guduru_note"] = validity.reason
    return emit(result, args, extra)
