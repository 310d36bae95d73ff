"""Guduru's curve as a measured record sees it: each row on the stable branch it lies on, and the
load and contact radius of that branch at the row's stage position.

Units contract: the rows in SI (:mod:`study.fit_curve.data`); inside, Guduru units
(:mod:`solver.reference`): stage position ``(z - z0) / (c_r^2 / R)``, load ``F`` in ``3 pi R w``,
contact radius ``C`` in ``c_r``, compliance in ``(c_r^2 / R) / (3 pi R w)``.

Why branches. Under displacement control the cycle jumps at the folds of the curve, so the
model's load at a fixed stage position jumps as the parameters move a fold across it: a misfit
with steps that no least squares can walk down. Instead every row is assigned once to the branch
(the stretch of ``C`` between two folds) the traced cycle puts it on, and its model load is that
branch's load at its stage position, which moves smoothly with the parameters. The assignment is
renewed from the fitted cycle until it no longer changes (:mod:`study.fit_curve.closed_form`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.params import RANGES
from solver.reference import AnalyticCycle, analytic_cycle, guduru_force
from solver.reference.cycle import stage_position, stage_slope, stage_slope_fn
from solver.reference.guduru import roots_of, sample_grid
from study.fit_curve.data import Measurement
from study.fit_curve.model import Geometry

__all__ = ["FREE", "Dimless", "assign", "folds", "model_rows"]

#: The branch index of a row off the surface (separated: no load but the offset).
FREE = -1
#: Grid points per ripple period where the folds are looked for (as the analytic cycle's).
POINTS_PER_PERIOD = 64
#: The folds' roots are refined to this relative width of their brackets (as the reference's
#: brentq, xtol = rtol = 1e-14), in at most _ROOT_STEPS Illinois steps.
ROOT_TOL = 1e-14
_ROOT_STEPS = 100
#: From this many brackets on the folds are refined together (:func:`sign_changes`).
VECTOR_MIN = 24
#: Bisection steps that put a row's C on its branch (to 2^-50 of the branch), then Newton's.
_BISECT, _NEWTON = 50, 2
#: The shallowest cycle traced, in c_r^2 / R: a candidate whose zero lies past the record's deepest
#: point still gets a cycle (its rows all separated but the deepest).
_DELTA_MIN = 0.05


@dataclass(frozen=True)
class Dimless:
    """A candidate's scene in Guduru units, and its scales to SI.

    Examples
    --------
    >>> d = Dimless.of(Geometry(1e-3), {"w": 0.05, "E": 1e6, "z0": 0.0, "f0": 0.0, "compliance": 0.0})
    >>> d.xi1, round(d.force_unit, 7)  # 3 pi R w in newtons
    (0.0, 0.0004712)
    """

    xi1: float
    xi2: float
    force_unit: float
    delta_unit: float
    c_r: float
    compliance: float

    @classmethod
    def of(cls, geom: Geometry, v: dict) -> Dimless:
        p = geom.physical(v["w"], v["E"])
        return cls(
            xi1=p.xi1,
            xi2=p.xi2,
            force_unit=p.force_unit_n,
            delta_unit=p.delta_unit_m,
            c_r=p.c_r_m,
            compliance=v["compliance"] * p.force_unit_n / p.delta_unit_m,
        )

    def level(self, z: np.ndarray, z0: float) -> np.ndarray:
        """Stage positions in ``c_r^2 / R`` of the rows' ``z`` (m)."""
        return (np.asarray(z) - z0) / self.delta_unit

    def in_range(self) -> bool:
        """Whether the ripple lies in the closed form's checked ranges (:data:`RANGES`)."""
        lo1, hi1, *_ = RANGES["xi1"]
        lo2, hi2, *_ = RANGES["xi2"]
        return lo1 <= self.xi1 <= hi1 and lo2 <= self.xi2 <= hi2

    def cycle(self, top: float) -> AnalyticCycle:
        """The analytic cycle to the stage position ``top`` (clipped to the cycle's range)."""
        hi = RANGES["delta_max"][1]
        depth = min(max(float(top), _DELTA_MIN), hi)
        return analytic_cycle(self.xi1, self.xi2, depth, compliance=self.compliance)


def folds(d: Dimless, c_max: float, together: bool = False) -> np.ndarray:
    """The folds of the stage position along ``0 < C <= c_max``, ascending.

    Examples
    --------
    >>> d = Dimless(0.0, 0.0, 1.0, 1.0, 1.0, 0.0)
    >>> [round(float(c), 6) for c in folds(d, 3.0)]  # JKR under a rigid stage: C = 18^(-1/3)
    [0.381571]
    """
    c = sample_grid(d.xi1, c_max, POINTS_PER_PERIOD)
    slope = stage_slope(c, d.xi1, d.xi2, d.compliance)
    if together:
        vec = lambda x: stage_slope(x, d.xi1, d.xi2, d.compliance)  # noqa: E731
        return sign_changes(vec, c, slope, stage_slope_fn(d.xi1, d.xi2, d.compliance))
    return np.array(roots_of(stage_slope_fn(d.xi1, d.xi2, d.compliance), c, slope), dtype=float)


def sign_changes(fun, c: np.ndarray, vals: np.ndarray, scalar=None) -> np.ndarray:
    """The roots of ``fun`` (vectorized) in each interval of ``c`` where ``vals = fun(c)``
    changes sign: from :data:`VECTOR_MIN` brackets on refined together by the Illinois rule
    (regula falsi that halves the kept end's value when one end stays twice) to
    :data:`ROOT_TOL`, below it one by one by :func:`solver.reference.guduru.roots_of`'s Brent
    on ``scalar`` (``fun`` of one float; by default ``fun`` on a one-element array).

    The folds of a fine ripple are many (27 jumps on (100, 0.02): 126 folds to C = 4), and
    refining each with a scalar Brent made two thirds of a closed-form fit's time: one
    vectorized step serves every bracket (126 folds: 11 ms instead of 32 ms; the roots agree
    to 2e-14). Illinois takes ~25 steps where Brent takes ~6 a root, so a few brackets are
    faster one by one (11 folds: 8 ms against 17 ms).

    Examples
    --------
    >>> c = np.linspace(0.0, 80.0, 4000)  # 25 roots of cos: refined together
    >>> r = sign_changes(np.cos, c, np.cos(c))
    >>> r.size, float(np.max(np.abs(r - (np.arange(25) + 0.5) * np.pi))) < 1e-12
    (25, True)
    >>> sign_changes(np.cos, c[:10], np.cos(c[:10])).tolist()  # no sign change
    []
    """
    sg = np.sign(vals)
    i = np.nonzero(sg[:-1] * sg[1:] < 0)[0]
    if i.size < VECTOR_MIN:
        one = scalar if scalar is not None else (lambda x: float(fun(np.array([x]))[0]))
        return np.array(roots_of(one, c, vals), dtype=float)
    a, b, fa, fb = c[i].copy(), c[i + 1].copy(), vals[i].copy(), vals[i + 1].copy()
    x = 0.5 * (a + b)
    if i.size == 0:
        return x
    side = np.zeros(i.size)
    for _ in range(_ROOT_STEPS):
        last = x
        x = (a * fb - b * fa) / (fb - fa)
        x = np.where(np.isfinite(x) & (x > a) & (x < b), x, 0.5 * (a + b))
        if np.all(np.abs(x - last) <= ROOT_TOL * np.maximum(1.0, np.abs(x))):
            break
        fx = fun(x)
        keep_a = np.sign(fx) == np.sign(fb)  # the root lies in (a, x): x is the new b
        fa = np.where(keep_a & (side == -1), 0.5 * fa, fa)
        fb = np.where(~keep_a & (side == 1), 0.5 * fb, fb)
        b, fb = np.where(keep_a, x, b), np.where(keep_a, fx, fb)
        a, fa = np.where(keep_a, a, x), np.where(keep_a, fa, fx)
        side = np.where(keep_a, -1, 1)
        if np.all((b - a <= ROOT_TOL * np.maximum(1.0, np.abs(x))) | (fx == 0.0)):
            break
    return x


def assign(
    m: Measurement,
    d: Dimless,
    z0: float,
    contact: np.ndarray | None = None,
    together: bool = False,
) -> tuple[np.ndarray, AnalyticCycle, np.ndarray]:
    """``(branch, cycle, folds)``: each row's branch index (:data:`FREE` off the surface) on the
    cycle traced to the record's deepest point, that cycle and the folds the indices count.
    With ``contact`` (the rows the record shows in contact) the record decides contact or
    separation and the cycle only which branch (:func:`_as_recorded`).

    The branch of a row is where the traced path (approach or retraction, as the row's direction)
    stands at the row's stage position; branch ``b`` is the stretch between fold ``b - 1`` and
    fold ``b``.

    Examples
    --------
    JKR under a rigid stage: one fold (C = 18^(-1/3)); separated rows are free, touching rows on
    the stable branch 1 beyond it:

    >>> from study.fit_curve.data import from_arrays
    >>> d = Dimless(0.0, 0.0, 1.0, 1.0, 1.0, 0.0)
    >>> m = from_arrays([-0.5, 0.5, 1.0, -0.3, -0.5], [0.0] * 5)
    >>> assign(m, d, 0.0)[0].tolist()
    [-1, 1, 1, 1, -1]
    """
    lv = d.level(m.z, z0)
    cyc = d.cycle(float(np.max(lv)))
    fl = folds(d, cyc.c_max, together)
    c = np.empty(lv.size)
    a, r = m.approach_slice, m.retraction_slice
    c[a] = np.interp(lv[a], cyc.approach.delta, cyc.approach.c)
    c[r] = np.interp(lv[r], cyc.retraction.delta[::-1], cyc.retraction.c[::-1])
    branch = np.where(c > 0.0, np.searchsorted(fl, c), FREE)
    if contact is not None:
        branch = _as_recorded(branch, contact, m)
    return branch, cyc, fl


def _as_recorded(branch: np.ndarray, contact: np.ndarray, m: Measurement) -> np.ndarray:
    """The branches with the record's own contact and separation: a row the record shows off
    the surface is free; one it shows in contact that the cycle puts off it takes the branch of
    its direction's nearest row in contact (a finite-range contact jumps in before, and comes off
    after, the zero-range one: those rows lie on that branch's stretch the cycle skips)."""
    out = np.where(contact, branch, FREE)
    for sl in (m.approach_slice, m.retraction_slice):
        seg = out[sl]  # a view: filled in place
        known = np.nonzero(seg != FREE)[0]
        want = np.nonzero(contact[sl] & (seg == FREE))[0]
        if want.size == 0:
            continue
        if known.size == 0:
            # the cycle has this direction off the surface everywhere: the last stable branch
            seg[want] = int(np.max(branch)) if np.any(branch != FREE) else 1
            continue
        nearest = known[np.argmin(np.abs(known[None, :] - want[:, None]), axis=1)]
        seg[want] = seg[nearest]
    return out


def _edges(fl: np.ndarray, c_max: float) -> np.ndarray:
    return np.concatenate([[sample_grid(0.0, 1.0, POINTS_PER_PERIOD)[0]], fl, [c_max]])


def model_rows(
    m: Measurement, d: Dimless, z0: float, branch: np.ndarray, c_max: float, together: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """``(F, C)`` of each row on its branch at its stage position (both 0 for a free row).

    A row whose stage position lies past its branch's end (the candidate moved the fold) takes
    the end: the misfit stays continuous and tells the least squares to move the fold back.

    Examples
    --------
    >>> from study.fit_curve.data import from_arrays
    >>> d = Dimless(0.0, 0.0, 1.0, 1.0, 1.0, 0.0)
    >>> F, C = model_rows(from_arrays([1.0, 0.5], [0.0, 0.0]), d, 0.0, np.array([1, 1]), 3.0)
    >>> from solver.reference import jkr_delta
    >>> [round(float(x), 12) for x in jkr_delta(C)]  # back on the JKR curve at Delta = 1, 0.5
    [1.0, 0.5]
    """
    lv = d.level(m.z, z0)
    edges = _edges(folds(d, c_max, together), c_max)
    F = np.zeros(lv.size)
    C = np.zeros(lv.size)
    on = branch != FREE
    if not np.any(on):
        return F, C
    b = np.clip(branch[on], 0, edges.size - 2)
    lo, hi = edges[b], edges[b + 1]
    target = lv[on]
    # the stage position is monotone between two folds: bisect on the branch's own sense
    sense = np.sign(
        stage_position(hi, d.xi1, d.xi2, d.compliance)
        - stage_position(lo, d.xi1, d.xi2, d.compliance)
    )
    a, z = lo.copy(), hi.copy()
    for _ in range(_BISECT):
        mid = 0.5 * (a + z)
        up = sense * (stage_position(mid, d.xi1, d.xi2, d.compliance) - target) < 0.0
        a, z = np.where(up, mid, a), np.where(up, z, mid)
    c = 0.5 * (a + z)
    for _ in range(_NEWTON):
        # Newton polishes the bisection to rounding: the misfit then is smooth in the parameters
        # down to the least squares' finite-difference steps
        s = stage_slope(c, d.xi1, d.xi2, d.compliance)
        step = (stage_position(c, d.xi1, d.xi2, d.compliance) - target) / np.where(
            s == 0.0, math.inf, s
        )
        c = np.clip(c - step, lo, hi)
    C[on] = c
    F[on] = guduru_force(c, d.xi1, d.xi2)
    return F, C
