"""``ripple fit-curve``: a measured indentation record (CSV, SI) to w and E*, their 95% intervals,
the misfit, the model used and its cost, and a figure.

Units: SI throughout (the CSV's columns carry theirs in the header or by flag); see
:mod:`study.fit_curve`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

HELP = "fit w and E* (and the zero, load offset, stage compliance) to a measured load-displacement record"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``ripple fit-curve``.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> a = build_parser(["fit-curve"]).parse_args(["fit-curve", "c.csv", "--radius", "1e-3", "--amplitude", "-2e-6", "--wavelength", "1e-4"])
    >>> a.radius, a.amplitude, a.model
    (0.001, -2e-06, 'auto')
    """
    p.add_argument("data", help="CSV: displacement, load[, contact_radius] columns (SI)")
    p.add_argument("--radius", type=float, required=True, help="sphere radius R (m)")
    p.add_argument("--amplitude", type=float, default=0.0,
                   help="ripple amplitude A (m; negative: a central trough; 0: smooth)")  # fmt: skip
    p.add_argument("--wavelength", type=float, default=math.inf, help="ripple wavelength (m)")
    p.add_argument("--surface", choices=("concentric", "waviness"), default="concentric",
                   help="concentric ripples (Guduru's) or one-directional waviness (2D BEM only)")  # fmt: skip
    p.add_argument("--spacing", type=float, default=None,
                   help="LJ spacing eps (m; default 0.4e-9): fixes mu on the BEM path")  # fmt: skip
    p.add_argument("--compliance", type=float, default=0.0,
                   help="stage compliance 1/K (m/N), fixed (default 0: a rigid stage)")  # fmt: skip
    p.add_argument("--free-compliance", action="store_true",
                   help="fit the stage compliance too (--compliance is then its start)")  # fmt: skip
    p.add_argument("--free-spacing", action="store_true",
                   help="fit the LJ spacing too (--spacing is then its start; the BEM alone can tell it)")  # fmt: skip
    p.add_argument("--model", choices=("auto", "closed", "bem"), default="auto",
                   help="auto (default): the closed form where it explains the record, else the BEM")  # fmt: skip
    p.add_argument("--no-mu-cap", action="store_true",
                   help="refuse a BEM fit whose mu lies beyond the BEM's range instead of capping it")  # fmt: skip
    p.add_argument("--displacement-unit", choices=("m", "mm", "um", "nm"), default=None)
    p.add_argument("--load-unit", choices=("N", "mN", "uN", "nN"), default=None)
    p.add_argument("--radius-unit", choices=("m", "mm", "um", "nm"), default=None,
                   help="unit of the contact_radius column")  # fmt: skip
    p.add_argument("--plot", default=None, metavar="PNG", help="write the figure here")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def _fmt(v) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.5g}"


def table(d: dict) -> str:
    """The human-readable report of a fit's :meth:`~study.fit_curve.fit.CurveFit.to_dict`."""
    lines = [f"model: {d['model']} ({d['reason']})"]
    if not d["converged"]:
        lines.append(f"NOT CONVERGED: {d['message']} (no values reported)")
    lines.append(f"{'unknown':<12}{'value':>14}{'95% low':>14}{'95% high':>14}  unit")
    for name, p in d["parameters"].items():
        tag = "" if p["free"] else "  (fixed)"
        lines.append(
            f"{name:<12}{_fmt(p['value']):>14}{_fmt(p['low']):>14}{_fmt(p['high']):>14}  "
            f"{p['unit']}{tag}"
        )
        if p.get("note"):
            lines.append(f"{'':<12}{name}: {p['note']}")
    mis = d["misfit"]
    lines.append(
        f"rms misfit {_fmt(mis['rms_n'])} N = {_fmt(mis['misfit_over_noise'])} x the noise "
        f"{_fmt(mis['noise_n'])} N ({mis['noise_from']})"
    )
    lines.append(f"intervals: {d['interval_method']}")
    for s in d["stages"]:
        extra = f", {s['n_bem_runs']} BEM runs" if "n_bem_runs" in s else ""
        if s.get("contact_radius_weight"):
            extra += (
                f", contact radius column in the misfit (weight {s['contact_radius_weight']:.3g})"
            )
        lines.append(
            f"tried {s['model']}: {s['cost_s']:.1f} s{extra}, rms misfit "
            f"{_fmt(s['misfit_over_noise'])} x noise"
        )
    for j in d["jumps"]:
        lines.append(
            f"jump ({j['direction']}) at z = {_fmt(j['z_m'])} m: load {_fmt(j['load_before_n'])} "
            f"-> {_fmt(j['load_after_n'])} N"
        )
    lines.extend(f"warning [{w['code']}]: {w['message']}" for w in d["warnings"])
    return "\n".join(lines)


def run(args) -> int:
    """Fit, print the report (JSON with ``--json``), draw ``--plot``; the exit status (1 when
    the fit did not converge).

    Examples
    --------
    >>> import os, tempfile
    >>> from study.cli import main
    >>> from study.fit_curve.model import Geometry
    >>> from study.fit_curve.synthetic import closed_form_record
    >>> m = closed_form_record(Geometry(1e-3), w=0.05, e=1e6, noise=0.01)
    >>> p = os.path.join(tempfile.mkdtemp(), "c.csv")
    >>> with open(p, "w") as fh:
    ...     _ = fh.write("displacement_m,load_N\\n" + "".join(f"{z!r},{f!r}\\n" for z, f in zip(m.z.tolist(), m.f.tolist())))
    >>> main(["fit-curve", p, "--radius", "1e-3"])  # doctest: +ELLIPSIS
    model: jkr (closed form (JKR): smooth sphere; ...
    0
    """
    from study.commands.params import clean
    from study.fit_curve.fit import fit_curve
    from study.fit_curve.model import DEFAULT_SPACING_M

    fit = fit_curve(
        args.data,
        radius_m=args.radius,
        amplitude_m=args.amplitude,
        wavelength_m=args.wavelength,
        surface=args.surface,
        spacing_m=DEFAULT_SPACING_M if args.spacing is None else args.spacing,
        compliance_m_per_n=args.compliance,
        free_compliance=args.free_compliance,
        free_spacing=args.free_spacing,
        model=args.model,
        mu_cap=not args.no_mu_cap,
        displacement_unit=args.displacement_unit,
        load_unit=args.load_unit,
        radius_unit=args.radius_unit,
    )
    d = fit.to_dict()
    if args.plot:
        from study.plots.fit_curve import save_fit_curve_figure

        save_fit_curve_figure(fit, args.plot)
        d["plot"] = str(args.plot)
    sys.stdout.write((json.dumps(clean(d), indent=2) if args.json else table(d)) + "\n")
    return 0 if fit.converged else 1
