"""The zero-range fit: w, E*, the displacement zero, the load offset (and the stage compliance)
through Guduru's closed form (JKR's for a smooth sphere), branch by branch.

Units contract: SI in and out (:mod:`study.fit_curve.model`); residuals in the record's load
range.

Steps: the first guesses (:mod:`study.fit_curve.start`); a grid over ``w`` and ``E*`` around
them (ripples move the pull-off away from JKR's, and a least squares started on the wrong branch
count stays there); then least squares with every row held on its branch
(:mod:`study.fit_curve.branches`), the branches renewed from the fitted cycle until they no
longer change; the 95% intervals of :mod:`study.fit_curve.lsq`. A contact-radius column, where
the record has one, enters the misfit weighted by the ratio of the two columns' scatters met in a
first, load-only pass.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from solver.reference.struve_table import tabulated_struve
from study.fit_curve.branches import FREE, Dimless, assign, model_rows
from study.fit_curve.checks import MISFIT_LIMIT, contact_rows, noise_level
from study.fit_curve.data import Measurement
from study.fit_curve.lsq import STOPPED, Solution, interval_jacobian, solve, wald_halfwidths
from study.fit_curve.model import Geometry, Unknowns

__all__ = ["StageFit", "fit_closed_form", "predict"]

#: The grid search's factors on the first guesses of w and E*: a ripple moves the pull-off by up
#: to a factor ~2 against JKR's (Kesari's envelope at alpha_J ~ 1), the modulus guess follows.
W_FACTORS = np.geomspace(0.4, 2.5, 11)
E_FACTORS = np.geomspace(0.25, 4.0, 11)
#: Points a side of the finer grid about the coarse grid's best point.
FINE_POINTS = 7
#: Rounds of branch assignment and least squares before the fit gives up on a settled assignment.
MAX_ROUNDS = 6
#: A start stops early where its misfit settles above this many times the misfit limit
#: (:func:`study.fit_curve.lsq.solve`'s ``far_rms``): clearly far above the noise.
FAR = 2.0
#: Largest argument of the Struve functions tabulated for the fit (xi1 C, C up to ~10).
STRUVE_Z_MAX = 2000.0


@dataclass
class StageFit:
    """One model's fit: the values (SI), their 95% intervals, the misfit and what it cost."""

    model: str
    values: dict
    intervals: dict
    free: list
    rms_n: float
    converged: bool
    message: str
    cost_s: float
    n_eval: int
    branch: np.ndarray = field(repr=False)
    extra: dict = field(default_factory=dict)


def predict(
    m: Measurement, geom: Geometry, v: dict, branch: np.ndarray, c_max: float, together=False
):
    """``(load N, contact radius m)`` of every row of ``m`` for the values ``v`` on ``branch``.

    Examples
    --------
    The JKR record's own truth, each row on the branch its cycle puts it on, gives its loads:

    >>> from study.fit_curve.branches import assign
    >>> from study.fit_curve.synthetic import closed_form_record
    >>> g, v = Geometry(1e-3), {"w": 0.05, "E": 1e6, "z0": 0.0, "f0": 0.0, "compliance": 0.0}
    >>> m = closed_form_record(g, w=0.05, e=1e6)
    >>> branch, cyc, _ = assign(m, Dimless.of(g, v), 0.0)
    >>> f, c = predict(m, g, v, branch, cyc.c_max)
    >>> # the record interpolates the cycle linearly: 1.5e-4 of the range at most, by the fold
    >>> bool(np.max(np.abs(f - m.f)) < 1e-3 * np.ptp(m.f))
    True
    """
    d = Dimless.of(geom, v)
    F, C = model_rows(m, d, v["z0"], branch, c_max, together)
    return F * d.force_unit + v["f0"], C * d.c_r


def _residual_fn(m, geom, unk: Unknowns, branch, c_max, c_weight):
    def fun(x):
        v = unk.unpack(x)
        f, c = predict(m, geom, v, branch, c_max)
        r = (f - m.f) / unk.f_scale
        if c_weight and m.c is not None:
            r = np.concatenate([r, c_weight * (c - m.c) / unk.z_scale])
        return r

    return fun


def _cost(m, geom, v) -> float:
    d = Dimless.of(geom, v)
    if not d.in_range():
        return math.inf
    try:
        # the grid's folds refined together (branches.sign_changes): the least squares' own
        # stay Brent's, whose path on a fine ripple's rugged misfit they would move by rounding
        # ((50, 0.05) then ended 3.8 times the noise instead of 1.7)
        branch, cyc, _ = assign(m, d, v["z0"], contact_rows(m), together=True)
    except ValueError:
        return math.inf
    f, _ = predict(m, geom, v, branch, cyc.c_max, together=True)
    return float(np.sum((f - m.f) ** 2))


def _search(m, geom, centre, unk: Unknowns, w_factors, e_factors, best, best_cost):
    for fw in w_factors if "w" in unk.free else (1.0,):
        for fe in e_factors if "E" in unk.free else (1.0,):
            v = dict(centre, w=centre["w"] * fw, E=centre["E"] * fe)
            c = _cost(m, geom, v)
            if c < best_cost:
                best, best_cost = v, c
    return best, best_cost


def _grid(m, geom, guess, unk: Unknowns) -> list[dict]:
    """The starts, best first: the fine grid's best, the coarse grid's, the first guesses."""
    coarse, cost = _search(m, geom, guess, unk, W_FACTORS, E_FACTORS, dict(guess),
                           _cost(m, geom, guess))  # fmt: skip
    # then a finer grid about the best point: on a ripple of many jumps the least squares keeps
    # the branches it starts from, and a start 10% off in E* puts rows a branch away
    fine = _search(m, geom, dict(coarse), unk, _fine(W_FACTORS), _fine(E_FACTORS), coarse, cost)[0]
    starts = [fine]
    for s in (coarse, guess):
        if all(s != t for t in starts):
            starts.append(dict(s))
    return starts


def _from(m, geom, unk: Unknowns, start: dict, far_rms: float | None = None):
    """``(solution, branch, c_max, n_eval)`` of the rounds from ``start`` (``unk.values`` is
    set to it)."""
    unk.values = dict(start)
    n_eval = 0
    if "compliance" in unk.free:
        # the grid holds the compliance at its start, and E* makes up for a soft stage; the
        # contact's unknowns are fitted first with it held, then all together (from the grid's
        # point at once, the least squares slid the zero until rows sat on their branches'
        # ends: 4000 times the truth's cost, E* 6% off; seed 2 of the test)
        held = Unknowns(dict(start), unk.free - {"compliance"}, unk.z_scale, unk.f_scale)
        sol, _, _ = _rounds(m, geom, held, held.pack(), 0.0, far_rms)
        n_eval += sol.n_eval
        unk.values = held.unpack(sol.x)
    sol, branch, c_max = _rounds(m, geom, unk, unk.pack(), 0.0, far_rms)
    return sol, branch, c_max, n_eval + sol.n_eval


def _fine(factors: np.ndarray) -> np.ndarray:
    """Seven factors spanning one step of ``factors`` each side of 1."""
    step = math.log(factors[1] / factors[0])
    return np.exp(np.linspace(-step, step, FINE_POINTS))


def _rounds(
    m, geom, unk: Unknowns, x, c_weight, far_rms: float | None = None
) -> tuple[Solution, np.ndarray, float]:
    sol = None
    contact = contact_rows(m)
    for _ in range(MAX_ROUNDS):
        v = unk.unpack(x)
        try:
            branch, cyc, _ = assign(m, Dimless.of(geom, v), v["z0"], contact)
        except ValueError as exc:
            return _outside(m, x, exc, sol), np.full(m.z.size, FREE), 1.0
        c_max = 1.5 * cyc.c_max  # room for the fit to move the contact out
        # a round whose least squares stops early (its floor far above the noise, on these
        # branches) still renews the branches: the next round may come down ((50, 0.05): the
        # second round's floor 5.7 times the noise, the start's end 1.7)
        sol = solve(_residual_fn(m, geom, unk, branch, c_max, c_weight), x, far_rms)
        v_new = unk.unpack(sol.x)
        try:
            new_branch, _, _ = assign(m, Dimless.of(geom, v_new), v_new["z0"], contact)
        except ValueError as exc:
            return _outside(m, sol.x, exc, sol), branch, c_max
        x = sol.x
        if np.array_equal(new_branch, branch):
            return sol, branch, c_max
    return sol, branch, c_max


def _outside(m, x, exc, sol) -> Solution:
    """The unconverged solution of a fit whose ripple left the closed form's ranges."""
    n = m.z.size
    jac = sol.jac if sol is not None else np.zeros((n, len(x)))
    return Solution(np.asarray(x), np.full(n, np.inf), jac, False,
                    f"the fit left the closed form's range: {exc}", 0)  # fmt: skip


def fit_closed_form(
    m: Measurement,
    geom: Geometry,
    unk: Unknowns,
    from_start: bool = False,
    c_weight: float | None = None,
) -> StageFit:
    """Fit the record ``m`` through Guduru's closed form (module docstring).

    ``unk`` holds the first guesses (or fixed values) and which unknowns are free;
    ``from_start`` starts the least squares there alone (no grid: a start known to lie on the
    record's branches, as the finite-range correction's, :mod:`study.fit_curve.finite_range`);
    ``c_weight`` fixes the contact radius column's weight instead of measuring it.

    Examples
    --------
    >>> from study.fit_curve.start import first_guess
    >>> from study.fit_curve.synthetic import closed_form_record
    >>> g = Geometry(1e-3)
    >>> m = closed_form_record(g, w=0.05, e=1e6, noise=0.01, seed=5)
    >>> u = Unknowns(first_guess(m, g), z_scale=float(np.ptp(m.z)), f_scale=float(np.ptp(m.f)))
    >>> s = fit_closed_form(m, g, u)
    >>> s.model, s.converged, bool(s.intervals["w"][0] < 0.05 < s.intervals["w"][1])
    ('jkr', True, True)
    """
    t0 = time.perf_counter()
    with tabulated_struve(STRUVE_Z_MAX):
        limit = MISFIT_LIMIT * noise_level(m)
        best, n_eval = None, 0
        for start in [dict(unk.values)] if from_start else _grid(m, geom, unk.values, unk):
            # the next start only where this one's misfit says the closed form cannot explain
            # the record: a least squares can stop with rows held at their branches' ends (A2,
            # seed 202 of the coverage: 13 times the noise from the fine grid's start)
            # ... and a start stops early once its misfit settles far above the noise (FAR
            # times the limit): A4's three starts cost 235 s before the BEM that way
            sol, branch, c_max, n = _from(m, geom, unk, start, FAR * limit / unk.f_scale)
            n_eval += n
            stopped = sol.message.startswith(STOPPED)
            f, _ = predict(m, geom, unk.unpack(sol.x), branch, c_max)
            ok = sol.converged or stopped
            rms = float(np.sqrt(np.mean((f - m.f) ** 2))) if ok else math.inf
            # a converged start before any stopped one, the lower misfit first
            key = (not sol.converged, rms)
            if best is None or key < best[0]:
                best = (key, sol, branch, c_max, dict(unk.values))
            if sol.converged and rms <= limit:
                break
        _, sol, branch, c_max, unk.values = best
        if m.c is None or not sol.converged:
            c_weight = 0.0
        elif c_weight is None:
            v = unk.unpack(sol.x)
            f, c = predict(m, geom, v, branch, c_max)
            rf = np.sqrt(np.mean(((f - m.f) / unk.f_scale) ** 2))
            rc = np.sqrt(np.mean(((c - m.c) / unk.z_scale) ** 2))
            c_weight = float(rf / rc) if rc > 0 else 0.0
        if c_weight:
            sol, branch, c_max = _rounds(m, geom, unk, sol.x, c_weight)
            n_eval += sol.n_eval
        values = unk.unpack(sol.x)
        if sol.converged:
            fun = _residual_fn(m, geom, unk, branch, c_max, c_weight)
            sol = replace(sol, jac=interval_jacobian(fun, sol.x))
        half = wald_halfwidths(sol)
        f, _ = predict(m, geom, values, branch, c_max)
        d = Dimless.of(geom, values)
        try:
            cyc = d.cycle(float(np.max(d.level(m.z, values["z0"]))))
        except ValueError:
            cyc = None  # an unconverged fit outside the closed form's ranges: no cycle to draw
    intervals = {n: unk.interval(n, xi, h) for n, xi, h in zip(unk.names, sol.x, half, strict=True)}
    jumps = [
        {
            "direction": j.direction,
            "z_m": values["z0"] + j.delta * d.delta_unit,
            "load_before_n": j.force_before * d.force_unit + values["f0"],
            "load_after_n": j.force_after * d.force_unit + values["f0"],
        }
        for j in (cyc.jumps if cyc is not None else [])
    ]
    return StageFit(
        model="jkr" if geom.smooth else "guduru",
        values=values,
        intervals=intervals,
        free=unk.names,
        rms_n=float(np.sqrt(np.mean((f - m.f) ** 2))),
        converged=sol.converged,
        message=sol.message,
        cost_s=time.perf_counter() - t0,
        n_eval=n_eval,
        branch=branch,
        extra={
            "jumps": jumps,
            "xi1": d.xi1,
            "xi2": d.xi2,
            "cycle": cyc,
            "n_free_rows": int(np.sum(branch == FREE)),
            "c_max": c_max,
            "contact_radius_weight": c_weight,
            "f_model": f,
            "curve": {
                k: (
                    values["z0"] + path.delta * d.delta_unit,
                    path.force * d.force_unit + values["f0"],
                )
                for k, path in (
                    (("approach", cyc.approach), ("retraction", cyc.retraction)) if cyc else ()
                )
            },
        },
    )
