"""``ripple params``: one scene in all its descriptions, and the validity conditions (12), (13).

The scene is given as the seed's groups (``--a1 --a2 --a3 --mu``), as Guduru's ripple numbers
(``--xi1 --xi2 --mu``) or as a seed case (``--case A2|A3|A4``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from solver.params import SEED_CASES, Scene, seed_case

HELP = "convert a scene between (a1, a2, a3, mu), (xi1, xi2, mu) and (A_hat, K); check (12), (13)"

_A_KEYS = ("a1", "a2", "a3")
_XI_KEYS = ("xi1", "xi2")


def add_scene_arguments(p: argparse.ArgumentParser, need_mu: bool = True) -> None:
    """The three ways to name a scene; :func:`scene_from_args` checks that exactly one is used.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_scene_arguments(p, need_mu=False)
    >>> p.parse_args(["--case", "a2"]).case  # upper-cased
    'A2'
    """
    g = p.add_argument_group("scene (give exactly one of: --case, the a's, the xi's)")
    g.add_argument("--case", type=str.upper, choices=sorted(SEED_CASES), help="a seed case")
    for k, text in (
        ("a1", "ripple amplitude / wavelength A/lambda (signed; < 0 is a central trough)"),
        ("a2", "wavelength / sphere radius lambda/R"),
        ("a3", "2 pi w / (E* lambda)"),
    ):
        g.add_argument(f"--{k}", type=float, help=text)
    g.add_argument("--xi1", type=float, help="ripple wavenumber k c_r")
    g.add_argument("--xi2", type=float, help="ripple amplitude 3 pi A R / (4 c_r^2) (signed)")
    if need_mu:
        g.add_argument("--mu", type=float, help="Tabor parameter (R w^2 / (E*^2 eps^3))^(1/3)")


def scene_from_args(args, need_mu: bool = True) -> tuple[Scene | None, dict | None, str]:
    """Build the scene the arguments name.

    Returns ``(scene, a_groups, source)``; ``a_groups`` (with ``eps_over_r``) is ``None`` when the
    scene was given by its xi's. Without ``need_mu`` and without ``--mu`` the scene is ``None`` and
    only ``xi1, xi2`` are returned through ``a_groups = {"xi1": .., "xi2": ..}``.

    Raises
    ------
    ValueError
        When no description, more than one, or an incomplete one is given.

    Examples
    --------
    >>> ns = argparse.Namespace(case=None, a1=None, a2=None, a3=None, xi1=3.0, xi2=0.1, mu=1.5)
    >>> scene, a, source = scene_from_args(ns)
    >>> (scene.xi1, scene.mu), a, source
    ((3.0, 1.5), None, 'xi')
    """
    given_a = [k for k in _A_KEYS if getattr(args, k) is not None]
    given_xi = [k for k in _XI_KEYS if getattr(args, k) is not None]
    used = [n for n, on in (("--case", args.case), ("a's", given_a), ("xi's", given_xi)) if on]
    if len(used) != 1:
        what = "none" if not used else " and ".join(used)
        raise ValueError(
            f"give the scene exactly one way: --case, or --a1 --a2 --a3 --mu, or --xi1 --xi2 "
            f"(got {what})"
        )
    mu = getattr(args, "mu", None)
    delta_max = getattr(args, "delta_max", 1.0)
    if args.case:
        if mu is not None:
            raise ValueError(f"--mu: case {args.case} fixes mu; drop --mu or give the a's instead")
        a1, a2, a3, mu_case = SEED_CASES[args.case]["a"]
        scene = seed_case(args.case, delta_max=delta_max)
        eps = (a2 * a3 / (2.0 * math.pi)) ** (2.0 / 3.0) / mu_case
        return scene, {"a1": a1, "a2": a2, "a3": a3, "eps_over_r": eps}, f"case {args.case}"
    if given_a:
        missing = [f"--{k}" for k in (*_A_KEYS, "mu") if getattr(args, k, None) is None]
        if missing:
            raise ValueError(f"the a's need {', '.join(missing)} as well")
        scene = Scene.from_a(args.a1, args.a2, args.a3, mu, delta_max=delta_max)
        eps = (args.a2 * args.a3 / (2.0 * math.pi)) ** (2.0 / 3.0) / scene.mu
        return scene, {"a1": args.a1, "a2": args.a2, "a3": args.a3, "eps_over_r": eps}, "a"
    missing = [f"--{k}" for k in _XI_KEYS if getattr(args, k) is None]
    if need_mu and mu is None:
        missing.append("--mu")
    if missing:
        raise ValueError(f"the xi's need {', '.join(missing)} as well")
    if mu is None:
        return None, {"xi1": args.xi1, "xi2": args.xi2}, "xi"
    return Scene(xi1=args.xi1, xi2=args.xi2, mu=mu, delta_max=delta_max), None, "xi"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``ripple params``: the scene, ``--eps-over-r``, ``--delta-max``, ``--json``.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_arguments(p)
    >>> p.parse_args(["--xi1", "3", "--xi2", "0.1", "--mu", "1"]).delta_max
    1.0
    """
    add_scene_arguments(p)
    p.add_argument("--eps-over-r", type=float, help="eps / R, to report the a's of an xi scene")
    p.add_argument("--delta-max", type=float, default=1.0, help="deepest approach (default 1)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def clean(obj):
    """JSON-safe copy: non-finite floats become ``None``.

    Examples
    --------
    >>> clean({"alpha_J": math.inf, "values": [1.0, math.nan]})
    {'alpha_J': None, 'values': [1.0, None]}
    """
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def describe(args) -> dict:
    """Everything ``ripple params`` reports, JSON-ready.

    Examples
    --------
    >>> ns = argparse.Namespace(case="A2", a1=None, a2=None, a3=None, xi1=None, xi2=None, mu=None, eps_over_r=None)
    >>> d = describe(ns)
    >>> d["source"], sorted(d["a"])
    ('case A2', ['a1', 'a2', 'a3', 'eps_over_r'])
    """
    from solver.reference import guduru_validity

    scene, a, source = scene_from_args(args)
    out = scene.describe()
    if a is None and args.eps_over_r is not None:
        a = {**scene.to_a(args.eps_over_r), "eps_over_r": float(args.eps_over_r)}
        a.pop("mu")
    out["source"] = source
    out["a"] = a
    v = guduru_validity(scene.xi1, scene.xi2)
    out["guduru_valid"] = v.valid
    out["guduru_validity"] = v.reason
    return clean(out)


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def table(d: dict) -> str:
    """Human-readable form of :func:`describe`.

    Examples
    --------
    >>> ns = argparse.Namespace(case=None, a1=None, a2=None, a3=None, xi1=3.0, xi2=0.0, mu=1.0, eps_over_r=None)
    >>> table(describe(ns)).splitlines()[0].split()
    ['given', 'as', 'xi']
    """
    rows = [
        ("given as", d["source"]),
        ("xi1 = k c_r", d["xi1"]),
        ("xi2 = 3 pi A R / (4 c_r^2)", d["xi2"]),
        ("mu (Tabor)", d["mu"]),
        ("A_hat = A / eps", d["a_hat"]),
        ("K = k sqrt(R eps)", d["k"]),
        ("wavelength / sqrt(R eps)", d["wavelength"]),
        ("c_r / sqrt(R eps)", d["c_r"]),
        ("Delta per D", d["delta_per_d"]),
        ("delta_max (Delta)", d["delta_max"]),
        ("d_max (D)", d["d_max"]),
    ]
    if d["a"] is not None:
        rows += [(k, d["a"][k]) for k in ("a1", "a2", "a3", "eps_over_r")]
    m, j = d["monotonicity"], d["jump_to_contact"]
    rows += [
        ("(12) monotonicity: beta", m["value"]),
        ("     holds", m["holds"]),
        ("(13) jump to contact: alpha_J", "inf" if j["value"] is None else j["value"]),
        ("     holds", j["holds"]),
        ("Guduru's solution valid", d["guduru_valid"]),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {_fmt(v)}" for k, v in rows]
    lines.append(f"{'':<{width}}  ({d['guduru_validity']})")
    return "\n".join(lines)


def run(args) -> int:
    """Print :func:`describe` (a table, or JSON with ``--json``); the exit status.

    Examples
    --------
    >>> run(argparse.Namespace(case="A3", a1=None, a2=None, a3=None, xi1=None, xi2=None, mu=None, eps_over_r=None, json=True))  # doctest: +ELLIPSIS
    {...}
    0
    """
    d = describe(args)
    sys.stdout.write((json.dumps(d, indent=2) if args.json else table(d)) + "\n")
    return 0
