"""The displacement-controlled approach-retraction cycle along Guduru's folded curve (JKR limit):
the stable states visited, the jumps at its folds, pull-off and the loop area.

Units contract: Guduru units, as :mod:`solver.reference` states them.
Dissipated energy ``W_d`` (loop integral of ``F dDelta``) in units of ``3 pi w c_r^2``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from solver.params import RANGES, check_value
from solver.reference.guduru import (
    Validity,
    check_ripple,
    guduru_ddelta_dc,
    guduru_delta,
    guduru_dforce_dc,
    guduru_force,
    guduru_validity,
    roots_of,
    sample_grid,
    scalar_fn,
)
from solver.result import scalars

__all__ = [
    "AnalyticCycle",
    "AnalyticJump",
    "CyclePath",
    "analytic_cycle",
    "pull_off_at_depths",
    "stage_position",
    "stage_position_fn",
    "stage_slope",
    "stage_slope_fn",
]


@dataclass
class CyclePath:
    """Stable states visited in one direction, in the order visited (jumps appear as two consecutive
    entries with the same ``delta``)."""

    delta: np.ndarray
    force: np.ndarray
    c: np.ndarray

    def to_dict(self) -> dict:
        return {k: [float(x) for x in getattr(self, k)] for k in ("delta", "force", "c")}


@dataclass(frozen=True)
class AnalyticJump:
    """An instability at fixed ``delta``: the contact radius jumps from ``c_before`` to ``c_after``
    (``c = 0`` is the separated state)."""

    direction: str  # "approach" or "retraction"
    delta: float
    force_before: float
    force_after: float
    c_before: float
    c_after: float


#: The cycle's scalars in the order its summary lists them.
_SUMMARY = (
    "xi1", "xi2", "delta_max", "c_max", "pull_off_force", "pull_off_c", "dissipated_energy",
    "detach_delta", "n_jumps",
)  # fmt: skip


@dataclass
class AnalyticCycle:
    """The displacement-controlled approach-retraction cycle on Guduru's curve (JKR limit).

    ``pull_off_force`` is ``-min F`` over the retraction path (positive; 0.5 for JKR);
    ``dissipated_energy`` the loop integral of ``F dDelta`` (positive, units ``3 pi w c_r^2``);
    ``jumps`` includes the jump into contact and the final detachment.
    """

    xi1: float
    xi2: float
    delta_max: float
    c_max: float
    approach: CyclePath
    retraction: CyclePath
    jumps: list[AnalyticJump]
    pull_off_force: float
    pull_off_c: float
    dissipated_energy: float
    detach_delta: float
    validity: Validity = field(repr=False)
    #: ``-min F`` on the retraction from the *outermost* stable state at ``delta_max`` (the
    #: largest contact radius where Guduru's curve is stable at that approach) instead of the
    #: state the approach's fold jumps reach: the other end of what a finite-range contact may
    #: hold at ``delta_max`` (:func:`_outermost_pull_off`); ``pull_off_force`` where the curve
    #: has one stable state there.  Only with ``analytic_cycle(..., outermost=True)`` (a sixth of
    #: the cycle's cost), else nan.
    pull_off_outermost: float = math.nan

    @property
    def n_jumps(self) -> int:
        return len(self.jumps)

    def summary(self) -> dict:
        """Scalars, JSON-ready."""
        return scalars(self, _SUMMARY) | {"valid": self.validity.valid}

    def to_dict(self, curves: bool = True) -> dict:
        out = self.summary()
        out["validity"] = self.validity.to_dict()
        out["jumps"] = [vars(j).copy() for j in self.jumps]
        if curves:
            out["approach"] = self.approach.to_dict()
            out["retraction"] = self.retraction.to_dict()
        return out


def stage_position(c, xi1: float, xi2: float, compliance: float = 0.0):
    """The stage position of the states of radius ``c`` on Guduru's curve: ``Delta + compliance
    F`` (the sphere's approach plus the spring's stretch; ``Delta`` itself on a rigid stage),
    ``compliance`` in ``(c_r^2 / R) / (3 pi R w)``.

    Examples
    --------
    >>> float(stage_position(1.0, 0.0, 0.0, 0.0)) == float(guduru_delta(np.array([1.0]), 0.0, 0.0)[0])
    True
    """
    d = guduru_delta(c, xi1, xi2)
    if compliance == 0.0:
        return d
    return d + compliance * guduru_force(c, xi1, xi2)


def stage_slope(c, xi1: float, xi2: float, compliance: float = 0.0):
    """``d stage / dC`` of :func:`stage_position`: a state is stable under the stage's control
    iff it is positive.

    Examples
    --------
    >>> abs(float(stage_slope(18 ** (-1 / 3), 0.0, 0.0))) < 1e-12  # JKR detachment, rigid stage
    True
    """
    d = guduru_ddelta_dc(c, xi1, xi2)
    if compliance == 0.0:
        return d
    return d + compliance * guduru_dforce_dc(c, xi1, xi2)


def stage_position_fn(xi1: float, xi2: float, compliance: float = 0.0) -> Callable[[float], float]:
    """:func:`stage_position` as a function of one float ``C`` (for brentq; the same numbers).

    Examples
    --------
    >>> stage_position_fn(5.0, 0.02, 0.1)(1.3) == float(stage_position(np.array([1.3]), 5.0, 0.02, 0.1)[0])
    True
    """
    return _on_stage(guduru_delta, guduru_force, xi1, xi2, compliance)


def stage_slope_fn(xi1: float, xi2: float, compliance: float = 0.0) -> Callable[[float], float]:
    """:func:`stage_slope` as a function of one float ``C`` (for brentq; the same numbers).

    Examples
    --------
    >>> stage_slope_fn(5.0, 0.02, 0.1)(1.3) == float(stage_slope(np.array([1.3]), 5.0, 0.02, 0.1)[0])
    True
    """
    return _on_stage(guduru_ddelta_dc, guduru_dforce_dc, xi1, xi2, compliance)


def _on_stage(sphere, load, xi1: float, xi2: float, compliance: float):
    # the sphere's term plus the spring's (compliance times the load's), on floats
    d = scalar_fn(sphere, xi1, xi2)
    if compliance == 0.0:
        return d
    f = scalar_fn(load, xi1, xi2)
    return lambda c: d(c) + compliance * f(c)


class _Curve:
    """Guduru's curve sampled on a grid, with its folds (zeros of dDelta/dC) located exactly."""

    def __init__(
        self, xi1: float, xi2: float, c_max: float, points_per_period: int, compliance: float = 0.0
    ):
        self.xi1, self.xi2, self.compliance = xi1, xi2, compliance
        self.c = sample_grid(xi1, c_max, points_per_period)
        self.delta = self.stage(self.c)
        self.force = guduru_force(self.c, xi1, xi2)
        self.d_fun = stage_position_fn(xi1, xi2, compliance)
        self.f_fun = scalar_fn(guduru_force, xi1, xi2)
        self.dd_fun = stage_slope_fn(xi1, xi2, compliance)
        self.df_fun = scalar_fn(guduru_dforce_dc, xi1, xi2)
        self.folds = np.array(roots_of(self.dd_fun, self.c, self.dstage_dc(self.c)), dtype=float)

    def stage(self, c):
        return stage_position(c, self.xi1, self.xi2, self.compliance)

    def dstage_dc(self, c):
        return stage_slope(c, self.xi1, self.xi2, self.compliance)

    @property
    def c_max(self) -> float:
        return float(self.c[-1])

    def branch(self, c0: float) -> tuple[float, float]:
        """The stable interval (between folds) containing ``c0``; its upper end is ``inf`` beyond
        the last fold found on the grid."""
        k = int(np.searchsorted(self.folds, c0))
        lo = self.folds[k - 1] if k > 0 else 0.0
        hi = self.folds[k] if k < len(self.folds) else math.inf
        return float(lo), float(hi)

    def cross_up(self, c_from: float, level: float) -> float | None:
        """Smallest ``C > c_from`` where Delta rises through ``level``: where the contact stops
        growing at fixed Delta = level (the contact grows while Delta > Delta_eq(C))."""
        i = int(np.searchsorted(self.c, c_from, side="right"))
        above = np.nonzero(self.delta[i:] > level)[0]
        if len(above) == 0:
            return None
        j = i + int(above[0])
        lo = self.c[j - 1] if j > i else c_from
        return optimize.brentq(lambda x: self.d_fun(x) - level, lo, self.c[j], xtol=1e-14)

    def cross_down(self, c_from: float, level: float) -> float | None:
        """Largest ``C < c_from`` where Delta falls below ``level`` going to smaller C: where the
        contact stops shrinking at fixed Delta = level; ``None`` means it shrinks to zero."""
        i = int(np.searchsorted(self.c, c_from, side="left"))
        below = np.nonzero(self.delta[:i] < level)[0]
        if len(below) == 0:
            return None
        j = int(below[-1])
        hi = self.c[j + 1] if j + 1 < i else c_from
        return optimize.brentq(lambda x: self.d_fun(x) - level, self.c[j], hi, xtol=1e-14)

    def samples(self, a: float, b: float) -> np.ndarray:
        """Grid points strictly inside (a, b) plus both ends, ascending."""
        inner = self.c[(self.c > a) & (self.c < b)]
        return np.concatenate([[a], inner, [b]])

    def work(self, a: float, b: float) -> float:
        """int_a^b F dDelta along the curve = int_a^b F(C) Delta'(C) dC (composite Gauss-Legendre,
        panels no longer than a quarter ripple period: the integrand is smooth on a branch)."""
        if b <= a:
            return 0.0
        h = 0.05 if self.xi1 == 0.0 else min(0.05, 0.5 * math.pi / self.xi1)
        n = max(1, math.ceil((b - a) / h))
        x, w = np.polynomial.legendre.leggauss(16)
        edges = np.linspace(a, b, n + 1)
        mid = 0.5 * (edges[1:] + edges[:-1])[:, None]
        half = 0.5 * (edges[1:] - edges[:-1])[:, None]
        cc = (mid + half * x).ravel()
        g = guduru_force(cc, self.xi1, self.xi2) * self.dstage_dc(cc)
        return float(np.sum((half * w).ravel() * g))

    def min_force(self, a: float, b: float) -> tuple[float, float]:
        """Minimum of F over [a, b] and where: ends plus the zeros of dF/dC inside."""
        cs = self.samples(a, b)
        cand = [a, b, *roots_of(self.df_fun, cs, guduru_dforce_dc(cs, self.xi1, self.xi2))]
        vals = [self.f_fun(x) for x in cand]
        k = int(np.argmin(vals))
        return float(vals[k]), float(cand[k])


class _NeedLargerGrid(Exception):
    pass


def _trace(curve: _Curve, delta_max: float, delta_in: float):
    # Approach: separated (F = 0) until the surfaces touch at Delta = delta_in; the zero-size
    # contact then grows at fixed Delta (Gamma < 1 while Delta > Delta_eq(C)) to the first
    # up-crossing.
    jumps: list[AnalyticJump] = []
    app_c: list[np.ndarray] = []
    work = 0.0
    fold = None  # the upper fold the contact last jumped from
    for c_land, hi, top in _approach(curve, delta_in):
        if fold is None:
            jumps.append(AnalyticJump("approach", delta_in, 0.0, curve.f_fun(c_land), 0.0, c_land))
        else:
            jumps.append(AnalyticJump("approach", curve.d_fun(fold), curve.f_fun(fold),
                                      curve.f_fun(c_land), fold, c_land))  # fmt: skip
        if curve.d_fun(top) >= delta_max:
            c_top = optimize.brentq(lambda x: curve.d_fun(x) - delta_max, c_land, top, xtol=1e-14)
            app_c.append(curve.samples(c_land, c_top))
            work += curve.work(c_land, c_top)
            break
        app_c.append(curve.samples(c_land, hi))
        work += curve.work(c_land, hi)
        fold = hi

    # Retraction from the top: down the stable branch; at its lower fold the contact shrinks at
    # fixed Delta to the next down-crossing, or to zero (detachment, F = 0 afterwards).
    ret_c: list[np.ndarray] = []
    f_min, c_at_min = math.inf, math.nan
    for lo, c_cur, d_fold, c_next in _retraction(curve, c_top):
        ret_c.append(curve.samples(lo, c_cur)[::-1])
        work -= curve.work(lo, c_cur)
        fm, cm = curve.min_force(lo, c_cur)
        if fm < f_min:
            f_min, c_at_min = fm, cm
        f_after = curve.f_fun(c_next) if c_next is not None else 0.0
        jumps.append(
            AnalyticJump("retraction", d_fold, curve.f_fun(lo), f_after, lo, c_next or 0.0)
        )
    detach = d_fold  # the last branch's lower fold: the contact shrank to zero there
    return app_c, ret_c, jumps, work, f_min, c_at_min, detach


def _approach(curve: _Curve, delta_in: float):
    """The approach's branches, in order, for as long as the caller asks: ``(c_land, hi, top)``
    for the branch the contact lands on at ``c_land`` (the first up-crossing at ``delta_in``,
    then the one at each upper fold's Delta), its upper fold ``hi`` (``inf`` beyond the grid's
    last) and its end on the grid ``top``; raises ``_NeedLargerGrid`` where the grid ends first."""
    c_land = curve.cross_up(0.0, delta_in)
    if c_land is None:
        raise _NeedLargerGrid
    while True:
        _, hi = curve.branch(c_land)
        yield c_land, hi, min(hi, curve.c_max)
        if not math.isfinite(hi):
            raise _NeedLargerGrid
        c_next = curve.cross_up(hi, curve.d_fun(hi))
        if c_next is None:
            raise _NeedLargerGrid
        c_land = c_next


def _default_c_max(xi1: float, xi2: float, delta_max: float) -> float:
    """The curve's first reach: the JKR contact at ``delta_max`` plus room for ripple excursions
    (Kesari amplitude, offset)."""
    return 1.5 * math.sqrt(delta_max + 1.0) + 4.0 * abs(xi2) * max(1.0, xi1) ** 0.25


def _on_curve(walk, xi1, xi2, delta_max, c_max=None, points_per_period=64, compliance=0.0):
    """``(curve, walk(curve))`` on the first curve whose grid the walk does not run off (the
    reach grown 1.5x at a time from :func:`_default_c_max`; a given ``c_max`` is not grown)."""
    explicit = c_max is not None
    c_max = c_max if explicit else _default_c_max(xi1, xi2, delta_max)
    while True:
        curve = _Curve(xi1, xi2, c_max, int(points_per_period), compliance)
        try:
            return curve, walk(curve)
        except _NeedLargerGrid:
            if explicit or c_max > 1e3:
                raise ValueError(
                    f"c_max = {c_max:g} is too small: the approach does not reach delta_max = "
                    f"{delta_max:g} on the curve (xi1 = {xi1:g}, xi2 = {xi2:g})"
                ) from None
            c_max *= 1.5


def _retraction(curve: _Curve, c_top: float):
    """The retraction's branches from the stable state ``c_top``, in order: ``(lo, c, d_fold,
    c_next)`` for the branch followed down from ``c`` to its lower fold ``lo`` at ``Delta =
    d_fold``, where the contact jumps at fixed Delta to the next down-crossing ``c_next`` or, at
    the last one (``c_next`` None), detaches."""
    c_cur = c_top
    while True:
        lo, _ = curve.branch(c_cur)
        d_fold = curve.d_fun(lo)
        c_next = curve.cross_down(lo, d_fold)
        yield lo, c_cur, d_fold, c_next
        if c_next is None:
            return
        c_cur = c_next


def _outermost_pull_off(curve: _Curve, delta_max: float) -> float:
    """``-min F`` on the retraction from the outermost stable state at ``delta_max``.

    Guduru's approach (:func:`analytic_cycle`) jumps at each fold, the latest moment a zero-range
    contact may: at ``delta_max`` it sits on the innermost branch it can reach.  Where the curve
    is multi-valued there (several stable contact radii at that approach, strong ripples with
    many rings), a finite-range contact snaps the next rings in before the fold and may end on an
    outer branch; the BEM at mu = 10 lands between the two (s = 1.354 at (22.78, 0.386, mu =
    11.2) between the innermost branch's 1.124 and the outermost's 1.420).  So the pull-off from
    the outermost branch is the bracket's other end (:mod:`study.surrogate.prior_fit` mixes
    the two).  The stable states at ``delta_max`` are the crossings of ``Delta(C) = delta_max``
    on the curve's grid where ``dDelta/dC > 0``.
    """
    d = curve.delta - delta_max
    idx = np.nonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0]
    c_top = math.nan
    for i in idx[::-1]:  # outermost first
        c = optimize.brentq(lambda x: curve.d_fun(x) - delta_max, curve.c[i], curve.c[i + 1],
                            xtol=1e-14)  # fmt: skip
        if curve.dd_fun(c) > 0.0:
            c_top = c
            break
    if not math.isfinite(c_top):
        return math.nan
    f_min = min(curve.min_force(lo, c)[0] for lo, c, _, _ in _retraction(curve, c_top))
    return -min(f_min, 0.0)


def _path(curve: _Curve, pieces: list[np.ndarray], head: list[float], tail: list[float]):
    """Concatenate branch samples, with separated states (F = 0, C = 0) at the Deltas ``head``
    before and ``tail`` after them."""
    c = np.concatenate(pieces)
    d = curve.stage(c)
    f = guduru_force(c, curve.xi1, curve.xi2)
    z_head, z_tail = np.zeros(len(head)), np.zeros(len(tail))
    return CyclePath(
        delta=np.concatenate([head, d, tail]),
        force=np.concatenate([z_head, f, z_tail]),
        c=np.concatenate([z_head, c, z_tail]),
    )


def analytic_cycle(
    xi1: float,
    xi2: float,
    delta_max: float = 1.0,
    c_max: float | None = None,
    points_per_period: int = 64,
    compliance: float = 0.0,
    outermost: bool = False,
) -> AnalyticCycle:
    """Quasi-static displacement-controlled approach to ``delta_max`` and retraction on Guduru's
    folded curve (A1, A2), zero-range (JKR) adhesion.

    Method. The curve is parametrized by the contact radius ``C``. At fixed ``Delta`` the
    contact grows where ``Delta > Delta_eq(C)`` (``Gamma < 1``) and shrinks where
    ``Delta < Delta_eq(C)``, so a state is stable iff ``dDelta/dC > 0``; folds are the zeros of
    ``dDelta/dC`` (found on a grid with ``points_per_period`` points per ripple period
    ``2 pi / xi1``, refined by brentq).

    * Approach: separated (``F = 0``) until the sphere touches the surface on the axis at
      ``Delta = 0``; the zero-size contact then grows at fixed ``Delta`` to the first ``C`` where
      ``Delta(C)`` rises through 0 (JKR: ``C = (8/9)^(1/3)``, ``F = -4/9``). Then along the stable
      branch; at each fold (local maximum of ``Delta(C)``) the contact jumps at fixed ``Delta``
      to the first larger ``C`` where ``Delta(C)`` rises through the fold value.
    * Retraction from ``delta_max``: down the stable branch; at each fold (local minimum) the
      contact jumps at fixed ``Delta`` to the largest smaller ``C`` where ``Delta(C)`` falls
      through the fold value, or, if there is none, detaches (``F = 0``; JKR:
      ``C = 18^(-1/3)``, ``Delta = -0.4368``, ``F = -5/18``).

    Touching at ``Delta = 0`` assumes the undeformed gap is smallest on the axis, true unless the
    ripple curvature beats the sphere's (``beta < -1``). For deep central troughs (``beta << -1``,
    outside :func:`guduru_validity`) the jump-in then lands on a compressive state and the loop
    integral can even come out negative: a symptom of the invalid full-contact assumption, not a
    bug of the path. Over valid scenes ``W_d >= 0``.

    Parameters
    ----------
    xi1, xi2 : float
        Ripple wavenumber and amplitude (``xi2 = 0``: JKR).
    delta_max : float
        Deepest approach, in ``(0, 5]``.
    c_max : float, optional
        Largest contact radius of the grid. By default it is found (and enlarged as needed) so that
        the approach reaches ``delta_max``; an explicit value too small for that raises ValueError.
    points_per_period : int
        Grid points per ripple period (>= 16).
    compliance : float
        The stage's compliance ``1/K`` in units of ``(c_r^2 / R) / (3 pi R w)`` (>= 0; 0 is a
        rigid stage). The stage position is then ``Delta + compliance F``: the cycle is traced,
        and its ``delta`` reported, in stage positions, a state is stable iff the stage position
        grows with ``C``, and ``dissipated_energy`` is the loop integral of ``F`` over the stage
        position. A very soft stage tends to load control (the smooth sphere then detaches at
        ``F = -1/2``, ``C = 2^(-1/3)``).
    outermost : bool
        Also compute ``pull_off_outermost``, the pull-off from the outermost stable state at
        ``delta_max`` (:func:`_outermost_pull_off`).

    Returns
    -------
    AnalyticCycle
        ``pull_off_force = -min F`` on the retraction path (positive; 0.5 for JKR, reached at
        ``C = 2^(-1/3)`` before the detachment at ``F = -5/18``), ``dissipated_energy`` = loop
        integral of ``F dDelta`` (approach then retraction; jumps at fixed Delta add nothing).

    Examples
    --------
    >>> c = analytic_cycle(0.0, 0.0)  # the smooth sphere: JKR
    >>> round(c.pull_off_force, 4)
    0.5
    >>> c = analytic_cycle(22.78, 0.386, outermost=True)  # four stable states at delta_max = 1
    >>> round(c.pull_off_force, 3), round(c.pull_off_outermost, 3)
    (1.538, 2.067)
    """
    xi1, xi2 = check_ripple(xi1, xi2)
    delta_max = check_value("delta_max", delta_max, *RANGES["delta_max"])
    compliance = check_value("compliance", compliance, 0.0, math.inf, hi_in=False)
    if int(points_per_period) < 16:
        raise ValueError(f"points_per_period = {points_per_period!r} is outside [16, inf)")
    if c_max is not None:
        c_max = check_value("c_max", c_max, 0.0, 1e3, lo_in=False)
    curve, traced = _on_curve(lambda c: _trace(c, delta_max, 0.0), xi1, xi2, delta_max, c_max,
                              points_per_period, compliance)  # fmt: skip
    app_c, ret_c, jumps, work, f_min, c_at_min, detach = traced
    d_start = min(detach, 0.0) - 0.1
    approach = _path(curve, app_c, [d_start, 0.0], [])
    retraction = _path(curve, ret_c, [], [detach, d_start])
    return AnalyticCycle(
        xi1=xi1,
        xi2=xi2,
        delta_max=delta_max,
        c_max=curve.c_max,
        approach=approach,
        retraction=retraction,
        jumps=jumps,
        pull_off_force=-min(f_min, 0.0),
        pull_off_c=c_at_min if f_min < 0.0 else 0.0,
        dissipated_energy=work,
        detach_delta=detach,
        validity=guduru_validity(xi1, xi2),
        pull_off_outermost=_outermost_pull_off(curve, delta_max) if outermost else math.nan,
    )


def pull_off_at_depths(xi1: float, xi2: float, deltas) -> np.ndarray:
    """Pull-off force of Guduru's cycle (:func:`analytic_cycle`) for each deepest approach in
    ``deltas``, from one walk of the approach: each branch's retraction is traced once.

    The approach jumps at the folds, so the branch the contact holds at ``delta_max`` changes
    only where ``delta_max`` passes a fold's Delta: the pull-off is a staircase in ``delta_max``
    (a finite-range contact, which snaps rings in before the fold, holds at ``delta_max`` the
    branch this cycle reaches deeper: :mod:`study.surrogate.prior_fit`, the depth shift).

    Parameters
    ----------
    xi1, xi2 : float
        Ripple wavenumber and amplitude.
    deltas : array_like
        Deepest approaches, each in ``(0, 5]``.

    Returns
    -------
    numpy.ndarray
        ``-min F`` on each retraction (positive), as ``analytic_cycle(xi1, xi2, d).pull_off_force``.

    Examples
    --------
    >>> from solver.reference import analytic_cycle
    >>> f = pull_off_at_depths(20.0, 0.386, [1.0, 1.3])
    >>> [round(float(v), 4) for v in f], round(analytic_cycle(20.0, 0.386, 1.3).pull_off_force, 4)
    ([1.6593, 1.9459], 1.9459)
    """
    xi1, xi2 = check_ripple(xi1, xi2)
    d = np.asarray(deltas, dtype=float)
    for v in d.ravel():
        check_value("delta_max", float(v), *RANGES["delta_max"])
    curve, branches = _on_curve(lambda c: _approach_branches(c, d), xi1, xi2, float(np.max(d)))
    out = np.empty(d.shape)
    for c_land, top, levels in branches:
        lo, _ = curve.branch(c_land)
        rest = list(_retraction(curve, c_land))[1:]  # the retraction below the branch's fold
        f_below = min((curve.min_force(a, c)[0] for a, c, _, _ in rest), default=math.inf)

        def f_min(level: float, lo=lo, c_land=c_land, top=top) -> float:
            c_top = optimize.brentq(lambda x: curve.d_fun(x) - level, c_land, top, xtol=1e-14)
            return curve.min_force(lo, c_top)[0]

        # min F over [lo, c_top] can only fall as c_top grows: where the shallowest and the
        # deepest level on the branch give the same minimum, every level between gives it too
        ks = sorted(levels, key=lambda k: d.flat[k])
        first, last = f_min(float(d.flat[ks[0]])), f_min(float(d.flat[ks[-1]]))
        for n, k in enumerate(ks):
            if n == 0 or first == last:
                f = first
            elif n == len(ks) - 1:
                f = last
            else:
                f = f_min(float(d.flat[k]))
            out.flat[k] = -min(f, f_below, 0.0)
    return out


def _approach_branches(curve: _Curve, deltas: np.ndarray) -> list[tuple[float, float, list[int]]]:
    """Guduru's approach (:func:`_approach`, ``_trace``'s walk) to the deepest of ``deltas``: the
    branches it holds them on, ``(c_land, top, levels)`` with ``levels`` the flat indices of the
    ``deltas`` reached between the landing ``c_land`` and the branch's end ``top``."""
    order = np.argsort(deltas, axis=None)
    flat = deltas.ravel()
    out: list[tuple[float, float, list[int]]] = []
    k = 0
    for c_land, _, top in _approach(curve, 0.0):
        d_top = curve.d_fun(top)
        levels = []
        while k < len(order) and d_top >= flat[order[k]]:
            levels.append(int(order[k]))
            k += 1
        if levels:
            out.append((c_land, top, levels))
        if k == len(order):
            return out
    return out  # (not reached: the walk ends by returning or raising)
