"""The BEM fit, for records the zero-range closed form cannot explain (partial contact, or a
misfit far above the noise): w, E*, the displacement zero and the load offset through
:func:`solver.run.run_point`.

Units contract: SI in and out (:mod:`study.fit_curve.model`); inside, Guduru units.

Few BEM runs. With the sphere, the ripple and the LJ spacing stated, w and E* enter the
dimensionless scene ``(xi1, xi2, mu)`` and the approach scale ``c_r^2 / R`` only through their
ratio ``r = w / E*`` (``c_r^3 = 9 pi R^2 r / 4``, ``mu^3 = R r^2 / eps^3``), and the load scale
``3 pi R w`` through w alone. So one BEM cycle serves every ``(w, E*)`` of one ratio: for each
ratio the load is linear in ``(w, f0)`` (a linear least squares) at each zero ``z0`` (a scalar
search), and only the ratio needs BEM runs (a bounded scalar search on ``ln r``). The intervals
are Jacobian-based (:mod:`study.fit_curve.lsq`) in ``(ln r, ln w, z0, f0)``, the ``ln r`` column
from two more runs at ``r e^{+-h}``; ``ln E* = ln w - ln r``.

The Tabor parameter. A real sample's mu (hundreds to thousands) lies beyond the BEM's 20; there
the run is made at a capped mu, the smallest of :data:`MU_LADDER` whose pull-off lies within
:data:`MU_TOL` of the JKR-limit extrapolation (:func:`study.jkr_limit.extrapolate_mu`) over the
ladder, and the output says so. A record whose stated spacing puts mu inside the BEM's range is
fitted at that mu.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy import optimize

from solver.params import RANGES, Scene
from solver.run import run_point
from solver.status import FIT_MU_MOVING, Flag
from study.fit_curve.closed_form import StageFit
from study.fit_curve.data import Measurement
from study.fit_curve.lsq import wald_cov
from study.fit_curve.model import Geometry, Unknowns
from study.jkr_limit import extrapolate_mu

__all__ = ["MU_LADDER", "MU_TOL", "at_rows", "cap_mu", "compliant_path", "depth_of", "fit_bem"]

#: The Tabor parameters tried, in order, when the stated spacing puts mu beyond the BEM's range.
MU_LADDER = (4.0, 6.0, 8.0, 12.0, 16.0, 20.0)
#: A mu "no longer moves" the answer when its pull-off lies within this share of the limit.
MU_TOL = 0.01
#: The coarse ratio grid reaches this factor beyond the starts' ratios, three steps each side.
RATIO_SPAN = 2.0
#: Relative tolerance of the ratio search (xatol on ln r).
RATIO_TOL = 2e-3
#: Widenings of the coarse ratio grid at most (each one step of ln(RATIO_SPAN) / 3).
MAX_WIDEN = 6
#: Step in ln r of the Jacobian's ratio column.
RATIO_STEP = 0.01
#: The zero is searched within this many approach units (c_r^2 / R) of its start.
Z0_SPAN = 0.5


def cap_mu(xi1: float, xi2: float, surface: str = "concentric") -> tuple[float, str, list[Flag]]:
    """``(mu, statement, flags)``: the capped mu of a ripple (module docstring), runs included.

    Examples
    --------
    The smooth sphere (four runs, ~5 s): every pull-off from the cap on lies within 1% of the
    extrapolated limit, which is JKR's 1/2 to its error bar (docs/jkr-side.md):

    >>> mu, said, flags = cap_mu(0.0, 0.0)
    >>> mu in MU_LADDER[:4], flags, said.split(":")[0] == f"mu capped at {mu:g}"
    (True, [], True)
    """
    mus, fcs = [], []
    for mu in MU_LADDER:
        r = run_point({"xi1": xi1, "xi2": xi2, "mu": mu, "surface": surface})
        if not r.converged:
            continue
        mus.append(mu)
        fcs.append(r.pull_off_force)
        if len(mus) >= 4:
            ex = extrapolate_mu(mus, fcs)
            ok = [abs(fc - ex.limit) <= MU_TOL * abs(ex.limit) for fc in fcs]
            if ok[-1]:
                # the smallest mu from which on every pull-off lies within the tolerance
                k = len(ok) - 1
                while k > 0 and ok[k - 1]:
                    k -= 1
                said = (
                    f"mu capped at {mus[k]:g}: its pull-off {fcs[k]:.4f} and those above lie "
                    f"within {MU_TOL:.0%} of the JKR-limit extrapolation {ex.limit:.4f} +- "
                    f"{ex.error:.4f} over mu = {', '.join(f'{x:g}' for x in mus)}"
                )
                return mus[k], said, []
    top = mus[-1] if mus else MU_LADDER[-1]
    said = f"mu capped at {top:g}, the BEM's largest; the pull-off still moves with mu there"
    return top, said, [Flag(FIT_MU_MOVING, said)]


class _Runs:
    """The BEM cycles of one record's fit, one per ratio r, cached (module docstring)."""

    def __init__(self, m: Measurement, geom: Geometry, e_ref: float, depth: float, mu_cap):
        self.m, self.geom, self.e_ref, self.depth, self.mu_cap = m, geom, e_ref, depth, mu_cap
        self.cache: dict[float, tuple] = {}
        self.time_s = 0.0

    def scales(self, lnr: float):
        """``(physical scene at w = r E_ref, its mu)``: the ratio's scales."""
        p = self.geom.physical(math.exp(lnr) * self.e_ref, self.e_ref)
        return p, (p.mu if self.mu_cap is None else self.mu_cap)

    def run(self, lnr: float):
        key = round(lnr, 12)
        if key not in self.cache:
            p, mu = self.scales(lnr)
            t0 = time.perf_counter()
            try:
                scene = Scene(p.xi1, p.xi2, mu, self.depth)
                res = run_point(dict(scene.to_dict(), surface=self.geom.surface))
            except ValueError:
                res = None  # a ratio whose scene lies outside the solver's ranges
            self.time_s += time.perf_counter() - t0
            self.cache[key] = (p, res)
        return self.cache[key]

    def loads(self, lnr: float, z0: float) -> np.ndarray | None:
        """The BEM's dimensionless load at every row's stage position (None: no run)."""
        p, res = self.run(lnr)
        if res is None or not res.converged:
            return None
        return at_rows(self.m, res, (self.m.z - z0) / p.delta_unit_m)[0]


def at_rows(
    m: Measurement, res, level: np.ndarray, kappa: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """``(F, C)`` of a BEM cycle ``res`` at the rows' stage positions ``level`` (c_r^2 / R),
    each row on its direction's path (approach or retraction), 0 before the path's start; with
    a stage compliance ``kappa`` (Guduru units) the path the compliant stage walks
    (:func:`compliant_path`).

    Examples
    --------
    >>> from solver.run import run_point
    >>> from study.fit_curve.data import from_arrays
    >>> r = run_point({"xi1": 0.0, "xi2": 0.0, "mu": 1.0})
    >>> lv = np.array([-5.0, 1.0, -5.0])
    >>> F, C = at_rows(from_arrays(lv, [0.0, 1.0, 0.0]), r, lv)
    >>> float(F[0]), bool(C[1] > 0)  # far off the surface: no load; at the turn: in contact
    (0.0, True)
    """
    F, C = np.empty(level.size), np.empty(level.size)
    for sl, b, up in (
        (m.approach_slice, res.approach, True),
        (m.retraction_slice, res.retraction, False),
    ):
        d, f, c = (np.asarray(x, dtype=float) for x in (b.delta, b.force, b.contact_radius))
        if kappa:
            d, f, c = compliant_path(d, f, c, kappa, up)
        if not up:
            d, f, c = d[::-1], f[::-1], c[::-1]
        F[sl] = np.interp(level[sl], d, f, left=0.0)
        C[sl] = np.interp(level[sl], d, c, left=0.0)
    return F, C


def compliant_path(d, f, c, kappa: float, up: bool):
    """``(stage, F, C)``: the states a stage of compliance ``kappa`` walks along one direction
    of a displacement-controlled path ``(d, f, c)`` (stage position ``d + kappa f``).

    A state stable with the spring is stable under displacement control
    (:mod:`solver.path.loading`), and the stage walks the displacement-controlled branches while
    its position keeps growing (approach) or falling (retraction); where it turns, the state
    jumps at fixed stage position to the path's next state there. So the walk keeps the path's
    states at a new extreme of the stage position and inserts each landing, interpolated on the
    path's segment that crosses the fold's position. Exact where each landing lies on the
    displacement-controlled path (the jump's next branch as that path walks it: the landings of
    a compliant stage lie beyond the rigid one's, checked in ``tests/test_fit_curve_bem.py``
    against ``run_point`` with the stiffness ``1 / kappa``).

    Examples
    --------
    A fold in the stage position: the walk jumps from 2 to the segment (1, 3) at 2:

    >>> s, F, C = compliant_path(np.array([0.0, 2.0, 1.0, 3.0]), np.zeros(4), np.arange(4.0), 0.0, True)
    >>> s.tolist(), C.tolist()
    ([0.0, 2.0, 2.0, 3.0], [0.0, 1.0, 2.5, 3.0])
    """
    s = d + kappa * f
    sign = 1.0 if up else -1.0
    out = [0]
    ext = s[0]
    for i in range(1, s.size):
        if sign * (s[i] - ext) <= 0.0:
            continue
        if i - 1 != out[-1]:
            # the states from out[-1] on were passed by a jump at the fold's stage position:
            # land on the segment (i - 1, i), which crosses it
            t = (ext - s[i - 1]) / (s[i] - s[i - 1])
            out.append((i - 1, t))
        out.append(i)
        ext = s[i]
    ss, ff, cc = [], [], []
    for k in out:
        if isinstance(k, tuple):
            i, t = k
            ss.append(s[i] + t * (s[i + 1] - s[i]))
            ff.append(f[i] + t * (f[i + 1] - f[i]))
            cc.append(c[i] + t * (c[i + 1] - c[i]))
        else:
            ss.append(s[k])
            ff.append(f[k])
            cc.append(c[k])
    return np.array(ss), np.array(ff), np.array(cc)


def depth_of(m: Measurement, geom: Geometry, v: dict) -> float:
    """The BEM cycle's depth (c_r^2 / R) that covers the record's deepest row for the values
    ``v``, with room for the fit to move the zero (at least 0.2, at most the solver's largest)."""
    p = geom.physical(v["w"], v["E"])
    hi = RANGES["delta_max"][1]
    return max(min(hi, 1.2 * float(np.max(m.z) - v["z0"]) / p.delta_unit_m + 0.2), 0.2)


def _linear(F: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, float]:
    """``([scale, f0], sum r^2)`` of ``f = scale F + f0`` by linear least squares."""
    a = np.column_stack([F, np.ones_like(F)])
    coef, *_ = np.linalg.lstsq(a, f, rcond=None)
    r = a @ coef - f
    return coef, float(r @ r)


def _inner(runs: _Runs, lnr: float, z0_start: float):
    """``(cost, z0, scale, f0)``: the best zero and linear load for ratio ``exp(lnr)``."""
    p, _ = runs.scales(lnr)
    span = Z0_SPAN * p.delta_unit_m

    def cost(z0: float) -> float:
        F = runs.loads(lnr, z0)
        return math.inf if F is None else _linear(F, runs.m.f)[1]

    if runs.loads(lnr, z0_start) is None:
        return math.inf, z0_start, math.nan, math.nan
    grid = z0_start + span * np.linspace(-1.0, 1.0, 21)
    k = int(np.argmin([cost(z) for z in grid]))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    z0 = optimize.minimize_scalar(cost, bounds=(lo, hi), method="bounded",
                                  options={"xatol": 1e-6 * span}).x  # fmt: skip
    coef, c = _linear(runs.loads(lnr, z0), runs.m.f)
    return c, float(z0), float(coef[0]), float(coef[1])


def fit_bem(
    m: Measurement, geom: Geometry, unk: Unknowns, mu_cap: float | None, other: dict | None = None
) -> StageFit:
    """Fit ``m`` through the BEM (module docstring); ``unk`` holds the start (the first guesses:
    the zero from the record's jump-in), ``other`` another start's values (the closed form's fit)
    whose ratio the search also covers; ``mu_cap`` None fits at the stated spacing's mu.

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
    other_lnr = [] if other is None else [math.log(other["w"] / other["E"])]
    runs = _Runs(m, geom, v0["E"], depth_of(m, geom, v0), mu_cap)
    best: dict = {}

    def outer(lnr: float) -> float:
        c, z0, scale, f0 = _inner(runs, lnr, v0["z0"])
        if c < best.get("cost", math.inf):
            best.update(cost=c, lnr=lnr, z0=z0, scale=scale, f0=f0)
        return c

    # a coarse look first (the misfit in r has the steps of the BEM's jumps), widened while
    # its best point is an end, then Brent between the best point's neighbours
    lo_r, hi_r = min([lnr0, *other_lnr]), max([lnr0, *other_lnr])
    step = math.log(RATIO_SPAN) / 3.0
    coarse = list(np.arange(lo_r - 3 * step, hi_r + 3.5 * step, step))
    costs = [outer(x) for x in coarse]
    for _ in range(MAX_WIDEN):
        k = int(np.argmin(costs))
        if 0 < k < len(coarse) - 1:
            break
        x = coarse[0] - step if k == 0 else coarse[-1] + step
        c = outer(x)
        coarse, costs = ([x, *coarse], [c, *costs]) if k == 0 else ([*coarse, x], [*costs, c])
    k = int(np.argmin(costs))
    lo, hi_r = coarse[max(k - 1, 0)], coarse[min(k + 1, len(coarse) - 1)]
    optimize.minimize_scalar(outer, bounds=(lo, hi_r), method="bounded",
                             options={"xatol": RATIO_TOL})  # fmt: skip
    converged = math.isfinite(best.get("cost", math.inf))
    if not converged:
        return _failed(unk, t0, runs, "no BEM run converged over the ratios searched")
    lnr, z0, scale, f0 = best["lnr"], best["z0"], best["scale"], best["f0"]
    p, mu = runs.scales(lnr)
    w = scale / (3.0 * math.pi * geom.radius_m)
    values = dict(v0, w=w, E=w / math.exp(lnr), z0=z0, f0=f0)
    # Jacobian in (ln r, ln w, z0 / z_scale, f0 / f_scale): ln r by two more runs
    zs, fs = unk.z_scale, unk.f_scale

    def resid(lnr_, lnw, z0s, f0s):
        F = runs.loads(lnr_, z0s * zs)
        if F is None:
            return None
        return (math.exp(lnw) * 3.0 * math.pi * geom.radius_m * F + f0s * fs - m.f) / fs

    x = np.array([lnr, math.log(w), z0 / zs, f0 / fs])
    r0 = resid(*x)
    cols = []
    for j, h in enumerate((RATIO_STEP, 1e-6, 1e-6 * Z0_SPAN * p.delta_unit_m / zs, 1e-6)):
        up, dn = x.copy(), x.copy()
        up[j] += h
        dn[j] -= h
        ru, rd = resid(*up), resid(*dn)
        cols.append(np.full(r0.size, np.nan) if ru is None or rd is None else (ru - rd) / (2 * h))
    jac = np.column_stack(cols)
    cov, t = wald_cov(jac, r0) if np.all(np.isfinite(jac)) else (np.full((4, 4), np.inf), math.inf)
    var_e = cov[1, 1] + cov[0, 0] - 2.0 * cov[0, 1]
    half = {
        "w": t * math.sqrt(max(cov[1, 1], 0.0)),
        "E": t * math.sqrt(max(var_e, 0.0)),
        "z0": t * math.sqrt(max(cov[2, 2], 0.0)),
        "f0": t * math.sqrt(max(cov[3, 3], 0.0)),
    }
    xs = {"w": math.log(w), "E": math.log(values["E"]), "z0": z0 / zs, "f0": f0 / fs}
    intervals = {n: unk.interval(n, xs[n], half[n]) for n in ("w", "E", "z0", "f0")}
    _, res = runs.run(lnr)
    f_model = scale * runs.loads(lnr, z0) + f0
    jumps = [
        {
            "direction": j.direction,
            "z_m": z0 + j.delta * p.delta_unit_m,
            "load_before_n": j.force_before * scale + f0,
            "load_after_n": j.force_after * scale + f0,
        }
        for j in res.jumps
    ]
    return StageFit(
        model="bem",
        values=values,
        intervals=intervals,
        free=["w", "E", "z0", "f0"],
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
            "result": res,
            "n_bem_runs": len(runs.cache),
            "bem_time_s": runs.time_s,
            "scale_n": scale,
            "delta_unit_m": p.delta_unit_m,
            "f_model": f_model,
            "curve": {
                k: (z0 + b.delta * p.delta_unit_m, b.force * scale + f0)
                for k, b in (("approach", res.approach), ("retraction", res.retraction))
            },
        },
    )


def _failed(unk: Unknowns, t0: float, runs: _Runs, why: str) -> StageFit:
    nan = dict.fromkeys(unk.values, math.nan)
    return StageFit(
        model="bem", values=nan, intervals={n: (math.nan, math.nan) for n in nan}, free=[],
        rms_n=math.nan, converged=False, message=why, cost_s=time.perf_counter() - t0,
        n_eval=len(runs.cache), branch=np.zeros(runs.m.z.size, dtype=int),
        extra={"n_bem_runs": len(runs.cache), "bem_time_s": runs.time_s, "jumps": []},
    )  # fmt: skip
