"""The closed form's finite-range bias: measured through the BEM at the fit's own mu and removed,
or bounded by the JKR-limit extrapolation where mu lies beyond the BEM's range.

Units contract: SI in and out (:mod:`study.fit_curve.model`); the least squares' scaled
variables (``ln w``, ``ln E*``, ``z0 / z_scale``, ...) for the shifts; mu dimensionless.

The closed form is zero-range, a measured contact is not: with the stated LJ spacing ``eps``
the fitted ``(w, E*)`` put the contact at the Tabor parameter ``mu = (R r^2 / eps^3)^(1/3)``
(``r = w / E*``), and there the zero-range model's answer is off by the finite range's share
(smooth sphere, 1% noise, 150 rows each way: as large as the 95% interval's half-width of
~0.42%, so that the intervals covered w in 4 of 10 seeds at mu = 10 and 7 at mu = 20;
``benchmarks/bench_fit_curve.py --jkr-side``, docs/fit-curve.md).

* ``mu`` inside the BEM's range: the bias is measured, not modelled. One BEM cycle at the fit's
  own values (its scene at that mu), sampled without noise at the record's own rows, is fitted
  by the closed form from the fit's values; the shift ``b`` of that fit from the values it was
  made with is the closed form's bias there, and ``x - b`` the corrected fit, its intervals
  moved with it. This is the parametric bootstrap's bias correction: ``b`` changes slowly with
  the values, so ``b`` at the fit stands for ``b`` at the truth up to second order in the fit's
  error (its own error is the difference, measured in the coverage of docs/fit-curve.md).
* ``mu`` beyond the BEM's range: the smooth sphere's pull-off over the cap ladder's mu
  (:data:`MU_LADDER`, :func:`study.jkr_limit.extrapolate_mu`) says how far the pull-off at the
  fit's mu lies from the zero-range limit (for a ripple too, said so in the output: its own
  ladder costs minutes on a fine ripple, 196 s on (100, 0.02), and A2's shift at mu = 12, 0.50%,
  is the smooth sphere's 0.53%), ``|v_k - v_inf| (mu_k / mu)^q`` from the largest mu run (the ladder
  climbed from three rungs until the shift is within the tolerance). Within
  :data:`FRACTION` of the ``w`` interval's half-width the closed form stands (a real sample: mu
  of hundreds to thousands, three runs); beyond it the ``w`` and ``E*`` half-widths grow by that
  share (the model's error made part of the interval, warning ``finite_range``).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import replace

from solver.params import RANGES, Scene
from solver.run import run_point
from solver.status import FIT_FINITE_RANGE, Flag
from study.fit_curve.bem import MU_LADDER, at_rows, depth_of
from study.fit_curve.closed_form import StageFit, fit_closed_form
from study.fit_curve.data import Measurement, from_arrays
from study.fit_curve.model import Geometry, Unknowns
from study.jkr_limit import extrapolate_mu

__all__ = ["FRACTION", "correct_finite_range", "pull_off_shift"]

#: The closed form stands where the finite range moves the pull-off by no more than this share
#: of the w interval's half-width (a bias of a quarter of the half-width costs a 95% interval
#: ~2% of its coverage).
FRACTION = 0.25
#: Rungs of the ladder a shift is first estimated from (the power law through three values: a
#: fine ripple's runs cost seconds each, (100, 0.02) 4 s at mu = 4); more only where needed.
LADDER_START = 3
#: Significant digits of the ripple ``(xi1, xi2)`` whose ladder is kept for the process (a
#: ladder costs three runs or more, 2-3 s at mu <= 8 on A2, and fits of one sample share it).
LADDER_DIGITS = 3


def _round(x: float) -> float:
    return float(f"{x:.{LADDER_DIGITS}g}")


@functools.lru_cache(maxsize=256)
def _pull_off(xi1: float, xi2: float, mu: float) -> float | None:
    """The BEM's pull-off of one rung (None: the run did not converge), kept for the process."""
    r = run_point({"xi1": xi1, "xi2": xi2, "mu": mu})
    return r.pull_off_force if r.converged else None


def _ladder(xi1: float, xi2: float, n: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The converged pull-offs of the first ``n`` rungs of :data:`MU_LADDER`."""
    pts = [(mu, _pull_off(xi1, xi2, mu)) for mu in MU_LADDER[:n]]
    return tuple(mu for mu, f in pts if f is not None), tuple(f for _, f in pts if f is not None)


def pull_off_shift(xi1: float, xi2: float, mu: float, tol: float) -> tuple[float, str]:
    """``(shift, statement)``: the finite range's relative shift of the pull-off at ``mu`` (beyond
    the ladder) from the JKR-limit extrapolation, climbing the ladder until it is within ``tol``
    or the ladder ends (NaN where no power law fits).

    Examples
    --------
    A smooth sphere at mu = 1000 (three runs, ~2 s): far inside a 0.1% tolerance:

    >>> s, said = pull_off_shift(0.0, 0.0, 1000.0, 1e-3)
    >>> bool(s < 1e-4), said.startswith("the pull-off at mu = 1000")
    (True, True)
    """
    xi1, xi2 = _round(xi1), _round(xi2)
    shift, said = math.nan, "no power law in mu fits the ladder's pull-offs"
    for n in range(LADDER_START, len(MU_LADDER) + 1):
        mus, fcs = _ladder(xi1, xi2, n)
        if len(mus) < 3:
            continue
        try:
            ex = extrapolate_mu(mus, fcs)
        except ValueError:
            continue
        shift = abs(fcs[-1] - ex.limit) * (mus[-1] / mu) ** ex.exponent / abs(ex.limit)
        said = (
            f"the pull-off at mu = {mu:.4g} lies {shift:.2%} from the JKR-limit extrapolation "
            f"{ex.limit:.4f} (mu^-{ex.exponent:.2f} over mu = {', '.join(f'{x:g}' for x in mus)})"
        )
        if shift <= tol:
            break
    return shift, said


def _half(unk: Unknowns, fit: StageFit, name: str) -> float:
    lo, hi = fit.intervals[name]
    return 0.5 * (unk.scaled(name, hi) - unk.scaled(name, lo))


def correct_finite_range(
    m: Measurement, geom: Geometry, fit: StageFit, unk: Unknowns
) -> tuple[StageFit, dict, list[Flag]]:
    """``(fit, stage, flags)``: the closed form's ``fit`` corrected for (or bounded by) the finite
    range at the stated spacing (module docstring), the stage's record (what it cost, its mu
    and what it found) and its warnings. ``unk`` gives the scales and which unknowns are free.

    Examples
    --------
    See ``tests/test_fit_curve.py::test_jkr_side_bem_record_within_one_percent`` (a BEM record at
    mu = 10: one BEM run, ~3 s).
    """
    t0 = time.perf_counter()
    v = fit.values
    p = geom.physical(v["w"], v["E"])
    stage = {"model": "bem (finite-range bias)", "converged": True, "rms_n": fit.rms_n,
             "message": "", "mu": p.mu, "n_bem_runs": 0}  # fmt: skip
    rel_w = _half(unk, fit, "w")
    misses = _pull_off.cache_info().misses
    if p.mu > RANGES["mu"][1]:
        tol = FRACTION * rel_w
        shift, said = pull_off_shift(0.0, 0.0, p.mu, tol)
        if not geom.smooth:
            said += " (the smooth sphere's ladder: a ripple's own costs up to minutes)"
        stage["cost_s"] = time.perf_counter() - t0
        stage["n_bem_runs"] = _pull_off.cache_info().misses - misses
        if shift <= tol:
            stage["message"] = f"closed form stands: {said}, within {FRACTION:g} of w's interval"
            return fit, stage, []
        grown = dict(fit.intervals)
        if math.isfinite(shift):
            for n in ("w", "E"):
                if n in fit.free:
                    x, h = unk.scaled(n, v[n]), _half(unk, fit, n) + shift
                    grown[n] = unk.interval(n, x, h)
        why = (
            f"finite range: {said}, more than {FRACTION:g} of w's interval half-width "
            f"({rel_w:.2%}) and beyond the BEM's mu; "
            + ("the w and E* intervals grown by it" if math.isfinite(shift) else "not bounded")
        )
        stage["message"] = why
        return replace(fit, intervals=grown), stage, [Flag(FIT_FINITE_RANGE, why)]
    depth = depth_of(m, geom, v)
    res = run_point(Scene(p.xi1, p.xi2, p.mu, depth))
    stage["n_bem_runs"] = 1
    if not res.converged:
        why = f"finite range: the BEM run at mu = {p.mu:.3g} did not converge ({res.code}); the zero-range fit is not corrected"
        stage.update(cost_s=time.perf_counter() - t0, message=why, converged=False)
        return fit, stage, [Flag(FIT_FINITE_RANGE, why)]
    kappa = v["compliance"] * p.force_unit_n / p.delta_unit_m
    F, C = at_rows(m, res, (m.z - v["z0"]) / p.delta_unit_m, kappa)
    twin = from_arrays(
        m.z, F * p.force_unit_n + v["f0"], None if m.c is None else C * p.c_r_m, source="BEM"
    )
    u = Unknowns(dict(v), free=set(fit.free), z_scale=unk.z_scale, f_scale=unk.f_scale)
    again = fit_closed_form(twin, geom, u, from_start=True,
                            c_weight=fit.extra.get("contact_radius_weight", 0.0))  # fmt: skip
    stage["cost_s"] = time.perf_counter() - t0
    if not again.converged:
        why = f"finite range: the closed form's fit of the BEM's twin at mu = {p.mu:.3g} did not converge; the zero-range fit is not corrected"
        stage.update(message=why, converged=False)
        return fit, stage, [Flag(FIT_FINITE_RANGE, why)]
    values, intervals, bias = dict(v), dict(fit.intervals), {}
    for n in fit.free:
        b = unk.scaled(n, again.values[n]) - unk.scaled(n, v[n])
        x = unk.scaled(n, v[n]) - b
        values[n] = unk.interval(n, x, 0.0)[0]
        intervals[n] = unk.interval(n, x, _half(unk, fit, n))
        bias[n] = b
    stage["message"] = (
        f"closed form's finite-range bias at mu = {p.mu:.3g} removed (the BEM's twin of the "
        f"record fitted by the closed form: w {bias['w']:+.2%}, E* {bias['E']:+.2%})"
    )
    stage["bias"] = bias
    return replace(fit, values=values, intervals=intervals), stage, []
