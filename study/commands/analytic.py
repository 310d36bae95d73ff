"""``ripple analytic``: Guduru's JKR-limit references for one ripple (no mu needed).

Load-controlled pull-off (global minimum of A2), the displacement-controlled cycle on the folded
curve (pull-off, dissipated energy, jumps) and the validity verdict. Forces in units of 3 pi R w,
approach in c_r^2 / R, energy in 3 pi w c_r^2.
"""

from __future__ import annotations

import argparse
import json
import sys

from study.commands.params import add_scene_arguments, clean, scene_from_args

HELP = "Guduru's analytic pull-off, dissipated energy and jumps for a ripple (JKR limit)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``ripple analytic``: the scene, ``--delta-max``, ``--curves``, ``--json``.

    Examples
    --------
    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> add_arguments(p)
    >>> p.parse_args(["--case", "A2", "--curves"]).curves
    True
    """
    add_scene_arguments(p)
    p.add_argument("--delta-max", type=float, default=1.0, help="deepest approach (default 1)")
    p.add_argument(
        "--c-max", type=float, default=5.0, help="largest C of the load-control minimum (default 5)"
    )
    p.add_argument("--curves", action="store_true", help="include the cycle's curves in the JSON")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def compute(args) -> dict:
    """Everything ``ripple analytic`` reports, JSON-ready.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> d = compute(build_parser(["analytic"]).parse_args(["analytic", "--xi1", "5", "--xi2", "0"]))
    >>> round(d["pull_off_force"], 12)  # the smooth sphere: JKR's 1/2
    0.5
    """
    # Imported here: the reference solutions pull in scipy (0.7 s), which `--help` does not need.
    from solver.reference import analytic_cycle, load_control_pull_off

    scene, a, _ = scene_from_args(args, need_mu=False)
    xi1, xi2 = (scene.xi1, scene.xi2) if scene is not None else (a["xi1"], a["xi2"])
    lc = load_control_pull_off(xi1, xi2, c_max=args.c_max)
    cy = analytic_cycle(xi1, xi2, delta_max=args.delta_max)
    v = cy.validity
    out = {
        "xi1": xi1,
        "xi2": xi2,
        "delta_max": cy.delta_max,
        "units": {"force": "3 pi R w", "delta": "c_r^2 / R", "energy": "3 pi w c_r^2"},
        "load_control_pull_off_force": lc.force,
        "load_control_pull_off_c": lc.c,
        "load_control_c_max": args.c_max,
        "pull_off_force": cy.pull_off_force,
        "pull_off_c": cy.pull_off_c,
        "dissipated_energy": cy.dissipated_energy,
        "detach_delta": cy.detach_delta,
        "n_jumps": cy.n_jumps,
        "valid": v.valid,
        "validity": v.reason,
        "monotonicity": v.monotonicity.to_dict(),
        "jump_to_contact": v.jump_to_contact.to_dict(),
        "jumps": [vars(j).copy() for j in cy.jumps],
    }
    if args.curves:
        out["approach"] = cy.approach.to_dict()
        out["retraction"] = cy.retraction.to_dict()
    return clean(out)


def table(d: dict) -> str:
    """The human-readable form of :func:`compute`.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> args = build_parser(["analytic"]).parse_args(["analytic", "--xi1", "5", "--xi2", "0.02"])
    >>> table(compute(args)).splitlines()[0].split()
    ['xi1,', 'xi2', '5,', '0.02']
    """
    m, j = d["monotonicity"], d["jump_to_contact"]
    rows = [
        ("xi1, xi2", f"{d['xi1']:.6g}, {d['xi2']:.6g}"),
        ("load control: F_c", f"{d['load_control_pull_off_force']:.6g}"),
        ("  at C", f"{d['load_control_pull_off_c']:.6g}"),
        ("displacement control to Delta", f"{d['delta_max']:.6g}"),
        ("  F_c (max tension on retraction)", f"{d['pull_off_force']:.6g}"),
        ("  at C", f"{d['pull_off_c']:.6g}"),
        ("  detaches at Delta", f"{d['detach_delta']:.6g}"),
        ("  dissipated energy W_d", f"{d['dissipated_energy']:.6g}"),
        ("  jumps (incl. jump-in, detachment)", str(d["n_jumps"])),
        ("(12) monotonicity", f"beta = {m['value']:.6g}: {'holds' if m['holds'] else 'fails'}"),
        (
            "(13) jump to contact",
            f"alpha_J = {_g(j['value'])}: {'holds' if j['holds'] else 'fails'}",
        ),
        ("Guduru's solution", ("valid: " if d["valid"] else "NOT valid: ") + d["validity"]),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {v}" for k, v in rows]
    lines.append("(F in 3 pi R w, Delta in c_r^2/R, W_d in 3 pi w c_r^2; F compressive positive)")
    return "\n".join(lines)


def _g(v) -> str:
    return "inf" if v is None else f"{v:.6g}"


def run(args) -> int:
    """Print :func:`compute` (a table, or JSON with ``--json``); the exit status.

    Examples
    --------
    >>> from study.cli import main
    >>> main(["analytic", "--case", "A2", "--json"])  # doctest: +ELLIPSIS
    {...}
    0
    """
    d = compute(args)
    sys.stdout.write((json.dumps(d, indent=2) if args.json else table(d)) + "\n")
    return 0
