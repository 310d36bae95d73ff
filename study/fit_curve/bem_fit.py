"""The BEM fit, for records the zero-range closed form cannot explain (partial contact, or a
misfit far above the noise): w, E*, the displacement zero and the load offset, and if asked the
stage compliance and the LJ spacing, through :func:`solver.run.run_point`.

Units contract: SI in and out (:mod:`study.fit_curve.model`); inside, Guduru units.

Few BEM runs. With the sphere, the ripple and the LJ spacing stated, w and E* enter the
dimensionless scene ``(xi1, xi2, mu)`` and the approach scale ``c_r^2 / R`` only through their
ratio ``r = w / E*`` (``c_r^3 = 9 pi R^2 r / 4``, ``mu^3 = R r^2 / eps^3``), and the load scale
``3 pi R w`` through w alone. So one BEM cycle serves every ``(w, E*)`` of one ratio: for each
ratio the load is linear in ``(w, f0)`` (a linear least squares) at each zero ``z0`` (a scalar
search), and only the ratio needs BEM runs (a bounded scalar search on ``ln r``).

* The contact radius column, where the record has one, enters the misfit in metres over the
  record's displacement range, weighted by the ratio of the two columns' scatters met in a
  first, load-only pass (as the closed form weighs it); it depends on ``r`` and ``z0`` alone, so
  the load stays linear in ``(w, f0)``.
* A stage compliance ``1/K`` (fixed nonzero, or free) maps the rigid cycle: the stage stands at
  ``z0 + delta + F / K`` (:func:`study.fit_curve.bem.compliant_path`, exact for the solver's
  displacement control, checked against ``run_point`` with the stage spring), so no BEM run is
  needed per compliance; the zero, the load scale, the offset and the compliance are then a
  small nonlinear least squares per ratio (no longer linear: the stage's stretch is ``F / K``).
* A free LJ spacing (``free_spacing``): eps enters only mu, so each ``(r, mu)`` pair is one run.
  The misfit is profiled over ``ln mu`` (the ratio search at each mu, warm-started from its
  neighbour): a bracket walked in steps of :data:`MU_STEP` from the stated spacing's mu (or the
  cap), then Brent to :data:`MU_XTOL`. Where the best mu runs to the top (the cap, where the
  answer no longer moves, or the BEM's largest), the record does not determine eps: the output
  says so and gives no interval.

The intervals are Jacobian-based (:mod:`study.fit_curve.lsq`) in ``(ln r, [ln mu], ln w, z0,
f0, [1/K])``, the ``ln r`` (and ``ln mu``) columns from two more runs each; ``ln E* = ln w - ln
r`` and ``ln eps = (ln R + 2 ln r - 3 ln mu) / 3``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from solver.params import RANGES
from study.fit_curve.bem import Runs, depth_of
from study.fit_curve.closed_form import StageFit
from study.fit_curve.data import Measurement
from study.fit_curve.lsq import solve, wald_cov
from study.fit_curve.model import Geometry, Unknowns

__all__ = ["MU_FREE_MIN", "fit_bem"]

#: The coarse ratio grid reaches this factor beyond the starts' ratios, three steps each side.
RATIO_SPAN = 2.0
#: Relative tolerance of the ratio search (xatol on ln r).
RATIO_TOL = 2e-3
#: Widenings of the coarse ratio grid at most (each one step of ln(RATIO_SPAN) / 3).
MAX_WIDEN = 6
#: Step in ln r (and ln mu) of the Jacobian's BEM columns.
RATIO_STEP = 0.01
#: The zero is searched within this many approach units (c_r^2 / R) of its start.
Z0_SPAN = 0.5
#: The free spacing's mu bracket walks in this factor; Brent then stops at MU_XTOL in ln mu.
MU_STEP = 1.5
MU_XTOL = 0.02
#: The smallest mu a free spacing searches (DMT's side: the pull-off there is within 3% of 2/3).
MU_FREE_MIN = 0.3


@dataclass
class _Point:
    """One candidate's best: its cost (sum of squared residuals, N^2 and weighted m^2), ratio,
    mu (None: the stated spacing's), zero, load scale (3 pi R w, N), offset and compliance."""

    cost: float
    lnr: float
    mu: float | None
    z0: float
    scale: float
    f0: float
    s: float


_NONE = _Point(math.inf, math.nan, None, math.nan, math.nan, math.nan, 0.0)


def _linear(F: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, float]:
    """``([scale, f0], sum r^2)`` of ``f = scale F + f0`` by linear least squares."""
    a = np.column_stack([F, np.ones_like(F)])
    coef, *_ = np.linalg.lstsq(a, f, rcond=None)
    r = a @ coef - f
    return coef, float(r @ r)


class _Search:
    """The searches of one record's BEM fit over its runs (module docstring)."""

    def __init__(self, runs: Runs, unk: Unknowns, free_s: bool, s0: float):
        self.runs, self.m, self.unk = runs, runs.m, unk
        self.free_s, self.s0 = free_s, s0
        self.c_weight = 0.0

    def c_term(self, C: np.ndarray) -> np.ndarray:
        if not self.c_weight or self.m.c is None:
            return np.zeros(0)
        return self.c_weight * (C - self.m.c) / self.unk.z_scale

    def residual(self, lnr, mu, z0, scale, f0, s) -> np.ndarray | None:
        """The weighted residuals (load over the load scale, contact radius over the
        displacement range) of one candidate; None where its run failed."""
        out = self.runs.rows(lnr, mu, z0, s * scale)
        if out is None:
            return None
        F, C = out
        return np.concatenate([(scale * F + f0 - self.m.f) / self.unk.f_scale, self.c_term(C)])

    def inner(self, lnr: float, mu, z0_start: float, s_start: float, warm=None) -> _Point:
        """The best zero, load scale, offset (and compliance) at one run; ``warm`` (a nearby
        ratio's best) is a second start of the compliant stage's least squares."""
        p, _ = self.runs.scales(lnr, mu)
        span = Z0_SPAN * p.delta_unit_m
        fs = self.unk.f_scale

        def cost(z0: float) -> float:
            out = self.runs.rows(lnr, mu, z0)
            if out is None:
                return math.inf
            c = self.c_term(out[1])
            return _linear(out[0], self.m.f)[1] + fs**2 * float(c @ c)

        if self.runs.rows(lnr, mu, z0_start) is None:
            return _NONE
        grid = z0_start + span * np.linspace(-1.0, 1.0, 21)
        k = int(np.argmin([cost(z) for z in grid]))
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        z0 = optimize.minimize_scalar(cost, bounds=(lo, hi), method="bounded",
                                      options={"xatol": 1e-6 * span}).x  # fmt: skip
        coef, c = _linear(self.runs.rows(lnr, mu, z0)[0], self.m.f)
        pt = _Point(cost(z0), lnr, mu, float(z0), float(coef[0]), float(coef[1]), 0.0)
        if not self.free_s and self.s0 == 0.0:
            return pt
        # a compliant stage: (z0, ln scale, f0[, 1/K]) by least squares from the rigid answer
        zs = self.unk.z_scale
        s_fixed = None if self.free_s else self.s0

        def fun(x):
            s = x[3] * zs / fs if s_fixed is None else s_fixed
            r = self.residual(lnr, mu, x[0] * zs, math.exp(x[1]), x[2] * fs, s)
            return np.full(self.m.z.size, 1e3) if r is None else r

        out = _NONE
        # two starts: the rigid stage's answer at this ratio, and the warm start's (the misfit
        # in r is a narrow valley under a soft stage: from the rigid answer alone the least
        # squares stopped at a zero and compliance that left the valley, 4.6 times the noise)
        starts = [(pt.z0, pt.scale, pt.f0, s_start)]
        if warm is not None and math.isfinite(warm.cost):
            starts.append((warm.z0, warm.scale, warm.f0, warm.s))
        for z0_, scale_, f0_, s_ in starts:
            x0 = [z0_ / zs, math.log(max(scale_, 1e-300)), f0_ / fs]
            if s_fixed is None:
                x0.append(s_ * fs / zs)
            sol = solve(fun, np.array(x0))
            x = sol.x
            s = x[3] * zs / fs if s_fixed is None else s_fixed
            r = self.residual(lnr, mu, x[0] * zs, math.exp(x[1]), x[2] * fs, s)
            c = math.inf if r is None or not sol.converged else fs**2 * float(r @ r)
            if c < out.cost:
                out = _Point(
                    c, lnr, mu, float(x[0] * zs), math.exp(x[1]), float(x[2] * fs), float(s)
                )
        return out

    def ratio(self, mu, lnrs: list[float], z0: float, s: float, steps: int) -> _Point:
        """The best ratio at ``mu``: a coarse look ``steps`` steps beyond the starts' ratios (the
        misfit in r has the steps of the BEM's jumps), widened while its best point is an end,
        then Brent between the best point's neighbours."""
        best = [_NONE]

        def outer(lnr: float) -> float:
            pt = self.inner(lnr, mu, z0, s, best[0])
            if pt.cost < best[0].cost:
                best[0] = pt
            return pt.cost

        step = math.log(RATIO_SPAN) / 3.0
        coarse = list(np.arange(min(lnrs) - steps * step, max(lnrs) + (steps + 0.5) * step, step))
        costs = [outer(x) for x in coarse]
        for _ in range(MAX_WIDEN):
            k = int(np.argmin(costs))
            if 0 < k < len(coarse) - 1:
                break
            x = coarse[0] - step if k == 0 else coarse[-1] + step
            c = outer(x)
            coarse, costs = ([x, *coarse], [c, *costs]) if k == 0 else ([*coarse, x], [*costs, c])
        k = int(np.argmin(costs))
        lo, hi = coarse[max(k - 1, 0)], coarse[min(k + 1, len(coarse) - 1)]
        optimize.minimize_scalar(outer, bounds=(lo, hi), method="bounded",
                                 options={"xatol": RATIO_TOL})  # fmt: skip
        return best[0]

    def mu_profile(self, mu0: float, top: float, start: _Point) -> _Point:
        """The best ``(r, mu)``: the ratio search profiled over ``ln mu`` (module docstring)."""
        lo_b, hi_b = math.log(MU_FREE_MIN), math.log(top)
        step = math.log(MU_STEP)
        seen: dict[float, _Point] = {}
        warm = [start]

        def prof(x: float) -> float:
            x = float(np.clip(x, lo_b, hi_b))
            if x not in seen:
                w = warm[0]
                pt = self.ratio(math.exp(x), [w.lnr], w.z0, w.s, steps=1)
                seen[x] = pt
                if pt.cost < warm[0].cost or not math.isfinite(warm[0].cost):
                    warm[0] = pt
            return seen[x].cost

        x0 = float(np.clip(math.log(mu0), lo_b, hi_b))
        for x in (x0, x0 - step, x0 + step):
            prof(x)
        for _ in range(12):
            xs = sorted(seen)
            k = int(np.argmin([seen[x].cost for x in xs]))
            if 0 < k < len(xs) - 1:
                break
            if (k == 0 and xs[0] <= lo_b) or (k == len(xs) - 1 and xs[-1] >= hi_b):
                return seen[xs[k]]  # the best mu is at an end of the range searched
            prof(xs[0] - step if k == 0 else xs[-1] + step)
        xs = sorted(seen)
        k = int(np.argmin([seen[x].cost for x in xs]))
        lo, hi = xs[max(k - 1, 0)], xs[min(k + 1, len(xs) - 1)]
        optimize.minimize_scalar(prof, bounds=(lo, hi), method="bounded",
                                 options={"xatol": MU_XTOL})  # fmt: skip
        return min(seen.values(), key=lambda p: p.cost)


def fit_bem(
    m: Measurement,
    geom: Geometry,
    unk: Unknowns,
    mu_cap: float | None,
    other: dict | None = None,
    free_spacing: bool = False,
) -> StageFit:
    """Fit ``m`` through the BEM (module docstring); ``unk`` holds the start (the first guesses:
    the zero from the record's jump-in) and which unknowns are free (``compliance`` among them,
    or held at its value), ``other`` another start's values (the closed form's fit) whose ratio
    the search also covers; ``mu_cap`` None fits at the stated spacing's mu, else at the cap
    (with ``free_spacing``: the mu the search starts from and its top).

    Examples
    --------
    A smooth sphere's BEM record at mu = 1 (R = 1 um, w = 0.1 J/m^2, E* = 1 GPa; ~20 runs, 3 s):

    >>> from solver.run import run_point
    >>> from study.fit_curve.start import first_guess
    >>> from study.fit_curve.synthetic import bem_record
    >>> g = Geometry(1e-6, spacing_m=(1e-6 * 0.1**2 / 1e9**2) ** (1 / 3))
    >>> m = bem_record(g, 0.1, 1e9, run_point(g.physical(0.1, 1e9).scene()), noise=0.01)
    >>> u = Unknowns(first_guess(m, g), z_scale=float(np.ptp(m.z)), f_scale=float(np.ptp(m.f)))
    >>> s = fit_bem(m, g, u, None)
    >>> abs(s.values["w"] / 0.1 - 1) < 0.01, abs(s.values["E"] / 1e9 - 1) < 0.01, s.model
    (True, True, 'bem')
    """
    t0 = time.perf_counter()
    v0 = unk.values
    lnr0 = math.log(v0["w"] / v0["E"])
    lnrs = [lnr0] + ([] if other is None else [math.log(other["w"] / other["E"])])
    runs = Runs(m, geom, v0["E"], depth_of(m, geom, v0), mu_cap)
    free_s = "compliance" in unk.free
    search = _Search(runs, unk, free_s, v0["compliance"])
    mu_hi = RANGES["mu"][1]
    top = mu_hi if mu_cap is None else mu_cap
    if free_spacing:
        p0 = geom.physical(v0["w"], v0["E"])
        first = search.ratio(min(p0.mu, top), lnrs, v0["z0"], v0["compliance"], steps=3)
        best = search.mu_profile(min(p0.mu, top), top, first)
    else:
        best = search.ratio(None, lnrs, v0["z0"], v0["compliance"], steps=3)
    if not math.isfinite(best.cost):
        return _failed(unk, t0, runs, "no BEM run converged over the ratios searched")
    if m.c is not None:
        # the contact radius weighted by the ratio of the columns' scatters of the load-only fit
        r = search.residual(best.lnr, best.mu, best.z0, best.scale, best.f0, best.s)
        _, C = runs.rows(best.lnr, best.mu, best.z0, best.s * best.scale)
        rc = math.sqrt(float(np.mean(((C - m.c) / unk.z_scale) ** 2)))
        search.c_weight = math.sqrt(float(np.mean(r**2))) / rc if rc > 0 else 0.0
        if search.c_weight:
            best = search.ratio(best.mu, [best.lnr], best.z0, best.s, steps=1)
    return _result(m, geom, unk, runs, search, best, t0, free_spacing, top)


def _result(m, geom, unk, runs, search, best: _Point, t0, free_spacing, top) -> StageFit:
    """The fit's values, intervals (module docstring), jumps and curves at ``best``."""
    zs, fs = unk.z_scale, unk.f_scale
    free_s = search.free_s
    p, mu = runs.scales(best.lnr, best.mu)
    R = geom.radius_m
    names = ["lnr"] + (["lnmu"] if free_spacing else []) + ["lnw", "z0", "f0"]
    names += ["s"] if free_s else []
    x = {"lnr": best.lnr, "lnmu": math.log(mu), "lnw": math.log(best.scale / (3 * math.pi * R)),
         "z0": best.z0 / zs, "f0": best.f0 / fs, "s": best.s * fs / zs}  # fmt: skip

    def resid(xv: dict):
        return search.residual(
            xv["lnr"], math.exp(xv["lnmu"]) if free_spacing else best.mu, xv["z0"] * zs,
            3 * math.pi * R * math.exp(xv["lnw"]), xv["f0"] * fs,
            xv["s"] * zs / fs if free_s else best.s,
        )  # fmt: skip

    r0 = resid(x)
    steps = {"lnr": RATIO_STEP, "lnmu": RATIO_STEP, "lnw": 1e-6,
             "z0": 1e-6 * Z0_SPAN * p.delta_unit_m / zs, "f0": 1e-6, "s": 1e-6}  # fmt: skip
    cols = []
    for n in names:
        up, dn = dict(x), dict(x)
        up[n] += steps[n]
        dn[n] -= steps[n]
        ru, rd = resid(up), resid(dn)
        cols.append(np.full(r0.size, np.nan) if ru is None or rd is None
                    else (ru - rd) / (2 * steps[n]))  # fmt: skip
    jac = np.column_stack(cols)
    k = len(names)
    cov, t = wald_cov(jac, r0) if np.all(np.isfinite(jac)) else (np.full((k, k), np.inf), math.inf)
    ix = {n: i for i, n in enumerate(names)}

    def half(g: dict) -> float:
        """t sqrt(g^T cov g) of a linear combination ``g`` of the variables."""
        v = np.zeros(k)
        for n, c in g.items():
            v[ix[n]] = c
        var = float(v @ cov @ v)
        return t * math.sqrt(var) if var >= 0 and math.isfinite(var) else math.inf

    w = math.exp(x["lnw"])
    values = dict(unk.values, w=w, E=w / math.exp(best.lnr), z0=best.z0, f0=best.f0,
                  compliance=best.s)  # fmt: skip
    hw = {"w": half({"lnw": 1}), "E": half({"lnw": 1, "lnr": -1}), "z0": half({"z0": 1}),
          "f0": half({"f0": 1})}  # fmt: skip
    xs = {"w": x["lnw"], "E": math.log(values["E"]), "z0": x["z0"], "f0": x["f0"]}
    if free_s:
        hw["compliance"], xs["compliance"] = half({"s": 1}), x["s"]
    intervals = {n: unk.interval(n, xs[n], hw[n]) for n in xs}
    free = ["w", "E", "z0", "f0"] + (["compliance"] if free_s else [])
    eps = (R * math.exp(2 * best.lnr) / mu**3) ** (1 / 3) if free_spacing else geom.spacing_m
    spacing = {"value": eps, "low": None, "high": None, "free": free_spacing, "unit": "m"}
    if free_spacing:
        spacing.update(_spacing_interval(eps, mu, top, half({"lnr": 2 / 3, "lnmu": -1}),
                                         half({"lnmu": 1})))  # fmt: skip
    _, res = runs.run(best.lnr, best.mu)
    F, C = runs.rows(best.lnr, best.mu, best.z0, best.s * best.scale)
    f_model = best.scale * F + best.f0
    kappa = best.s * best.scale / p.delta_unit_m
    jumps = [
        {
            "direction": j.direction,
            "z_m": best.z0 + j.delta * p.delta_unit_m,
            "load_before_n": j.force_before * best.scale + best.f0,
            "load_after_n": j.force_after * best.scale + best.f0,
        }
        for j in res.jumps
    ] if kappa == 0.0 else _compliant_jumps(res, p, best, kappa)  # fmt: skip
    return StageFit(
        model="bem",
        values=values,
        intervals=intervals,
        free=free,
        rms_n=float(np.sqrt(np.mean((f_model - m.f) ** 2))),
        converged=True,
        message=f"{len(runs.cache)} BEM runs at mu = {mu:g}",
        cost_s=time.perf_counter() - t0,
        n_eval=len(runs.cache),
        branch=np.zeros(m.z.size, dtype=int),
        extra={
            "jumps": jumps,
            "xi1": p.xi1,
            "xi2": p.xi2,
            "mu": mu,
            "spacing": spacing,
            "result": res,
            "n_bem_runs": len(runs.cache),
            "bem_time_s": runs.time_s,
            "scale_n": best.scale,
            "delta_unit_m": p.delta_unit_m,
            "f_model": f_model,
            "c_model": C,
            "contact_radius_weight": search.c_weight,
            "curve": _curves(res, p, best, kappa),
        },
    )


def _spacing_interval(eps: float, mu: float, top: float, h_eps: float, h_mu: float) -> dict:
    """The free spacing's interval, or why there is none (module docstring)."""
    if mu >= top * math.exp(-MU_XTOL):
        return {"value": None, "identifiable": False,
                "note": f"not identifiable: the best mu runs to {top:g}, the top of the range "
                        "searched, where the answer no longer moves with mu (eps enters only mu): "
                        f"the record allows any spacing up to ~{eps:.3g} m"}  # fmt: skip
    if not math.isfinite(h_eps):
        return {"identifiable": False, "note": "not identifiable: the misfit is flat in mu"}
    lo, hi = eps * math.exp(-h_eps), eps * math.exp(h_eps)
    out = {"low": lo, "high": hi, "identifiable": True}
    if mu * math.exp(h_mu) > top:
        # the interval's small-spacing end lies at a mu the BEM does not reach
        out.update(low=None, note=f"the interval's lower end lies beyond mu = {top:g}: only "
                                  f"bounded above (eps <= {hi:.3g} m)")  # fmt: skip
    return out


def _curves(res, p, best: _Point, kappa: float) -> dict:
    from study.fit_curve.bem import compliant_path

    out = {}
    for k, b, up in (("approach", res.approach, True), ("retraction", res.retraction, False)):
        d, f = np.asarray(b.delta, float), np.asarray(b.force, float)
        if kappa:
            d, f, _ = compliant_path(d, f, np.asarray(b.contact_radius, float), kappa, up)
        out[k] = (best.z0 + d * p.delta_unit_m, f * best.scale + best.f0)
    return out


def _compliant_jumps(res, p, best: _Point, kappa: float) -> list[dict]:
    """The jumps of the compliant stage's walk: where the walk's stage position repeats."""
    out = []
    for direction, (z, f) in zip(("approach", "retraction"), _curves(res, p, best, kappa).values(),
                                 strict=True):  # fmt: skip
        for i in np.nonzero(np.diff(z) == 0.0)[0]:
            out.append({"direction": direction, "z_m": float(z[i]),
                        "load_before_n": float(f[i]), "load_after_n": float(f[i + 1])})  # fmt: skip
    return out


def _failed(unk: Unknowns, t0: float, runs: Runs, why: str) -> StageFit:
    nan = dict.fromkeys(unk.values, math.nan)
    return StageFit(
        model="bem", values=nan, intervals={n: (math.nan, math.nan) for n in nan}, free=[],
        rms_n=math.nan, converged=False, message=why, cost_s=time.perf_counter() - t0,
        n_eval=len(runs.cache), branch=np.zeros(runs.m.z.size, dtype=int),
        extra={"n_bem_runs": len(runs.cache), "bem_time_s": runs.time_s, "jumps": []},
    )  # fmt: skip
