"""Analytic references in the JKR (zero-range adhesion) limit: JKR, Guduru's full-contact solution,
Kesari's envelope and the displacement-controlled path along Guduru's folded curve.

Units contract
--------------
Everything is in the seed's Guduru units (see :mod:`solver.params`):

* contact radius ``C = c / c_r`` with the JKR radius ``c_r = (9 pi R^2 w / (4 E*))^(1/3)``;
* approach ``Delta = delta R / c_r^2`` (``delta > 0`` pushes the sphere in);
* load ``F = f / (3 pi R w)``, **compressive positive** (JKR pull-off under load control is
  ``F = -1/2``); pull-off forces ``F_c`` are reported positive (``F_c = -min F``);
* energy release rate ``Gamma = G / w``;
* dissipated energy ``W_d`` (loop integral of ``F dDelta``) in units of ``3 pi w c_r^2``;
* ripple ``xi1 = k c_r`` (wavenumber) and ``xi2 = 3 pi A R / (4 c_r^2)`` (signed amplitude;
  ``xi2 < 0`` is a central trough). ``xi2 = 0`` is the smooth (JKR) sphere.

Guduru's solution assumes one simply connected (full) contact disc. Where that assumption fails
(:func:`guduru_validity`) the curves below are still computed, but they do not describe the physics.

The Tabor parameter ``mu`` does not enter: these are zero-range limits of the LJ problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy import integrate, optimize, special

from solver.params import RANGES, Condition, check_value, jump_to_contact, monotonicity

__all__ = [
    "AnalyticCycle",
    "AnalyticJump",
    "CyclePath",
    "Envelope",
    "PullOff",
    "Validity",
    "analytic_cycle",
    "energy_release_rate",
    "guduru_ddelta_dc",
    "guduru_delta",
    "guduru_dforce_dc",
    "guduru_force",
    "guduru_hertz_force",
    "guduru_pull_off_load_control",
    "guduru_validity",
    "jkr_delta",
    "jkr_force",
    "kesari_envelope",
    "load_control_pull_off",
    "struve_safe",
]

# --- Struve functions ---------------------------------------------------------------------------


def _struve_quad(n: int, z: float) -> float:
    """H_n(z) from its Poisson-type integral with t = sin(theta) (smooth integrand, no endpoint
    singularity): H_n(z) = 2 (z/2)^n / (sqrt(pi) Gamma(n + 1/2)) int_0^{pi/2} cos^2n sin(z sin)."""
    pref = 2.0 * (0.5 * z) ** n / (math.sqrt(math.pi) * math.gamma(n + 0.5))
    # ~z/pi oscillations on [0, pi/2]: give quad enough subintervals for z up to ~1e4.
    limit = max(200, int(abs(z)) + 50)
    val, _ = integrate.quad(
        lambda th: math.cos(th) ** (2 * n) * math.sin(z * math.sin(th)),
        0.0,
        0.5 * math.pi,
        limit=limit,
        epsabs=1e-13,  # tighter settings trip quad's roundoff detection near zeros of H_n
        epsrel=1e-12,
    )
    return pref * val


def struve_safe(n: int, z):
    """Struve function ``H_n(z)`` for ``n`` in {0, 1, 2}, finite everywhere.

    ``scipy.special.struve`` returns NaN in narrow windows around some zeros of ``H_0`` (for example
    ``z = 25.76537``; scipy issues #5979, #19580). Wherever it is not finite the value is recomputed
    from the integral representation by ``scipy.integrate.quad``.

    Parameters
    ----------
    n : int
        Order, 0, 1 or 2.
    z : float or array_like
        Real argument.

    Returns
    -------
    float or numpy.ndarray
        ``H_n(z)`` with the shape of ``z``.
    """
    if n not in (0, 1, 2):
        raise ValueError(f"n = {n!r}: struve_safe supports orders n in {{0, 1, 2}}")
    z_arr = np.asarray(z, dtype=float)
    out = np.asarray(special.struve(n, z_arr), dtype=float)
    bad = ~np.isfinite(out) & np.isfinite(z_arr)
    if np.any(bad):
        out = np.array(out, copy=True)
        out[bad] = [_struve_quad(n, float(zz)) for zz in z_arr[bad]]
    return float(out) if out.ndim == 0 else out


# --- JKR (A4) -----------------------------------------------------------------------------------


def jkr_force(C):
    """JKR load ``F = C^3 - sqrt(2 C^3)`` (seed A4), compressive positive."""
    C = np.asarray(C, dtype=float)
    return C**3 - np.sqrt(2.0 * C**3)


def jkr_delta(C):
    """JKR approach ``Delta = C^2 - (2/3) sqrt(2 C)`` (seed A4)."""
    C = np.asarray(C, dtype=float)
    return C**2 - (2.0 / 3.0) * np.sqrt(2.0 * C)


# --- Guduru's full-contact solution (A1-A3) -----------------------------------------------------


def _struve01(C, xi1):
    z = xi1 * np.asarray(C, dtype=float)
    return z, struve_safe(0, z), struve_safe(1, z)


def guduru_delta(C, xi1: float, xi2: float):
    """Approach on the equilibrium curve, seed (A1):
    ``Delta = C^2 - (2/3) sqrt(2 C) + (2/3) xi1 xi2 C H0(xi1 C)``."""
    C = np.asarray(C, dtype=float)
    if xi2 == 0.0:
        return jkr_delta(C)
    _, h0, _ = _struve01(C, xi1)
    return jkr_delta(C) + (2.0 / 3.0) * xi1 * xi2 * C * h0


def guduru_hertz_force(C, xi1: float, xi2: float):
    """The adhesionless (Hertz-like) load ``F_H = C^3 + xi2 C [xi1 C H0(xi1 C) - H1(xi1 C)]`` that
    keeps a contact of radius ``C`` at the approach of (A1) without the JKR flat-punch term.

    This is the seed's ``C^3 + (2/(3 pi)) xi1^2 xi2 C^3 + xi2 C H1 - xi1 xi2 C^2 H2`` rewritten
    with the recurrence ``H0 + H2 = (2/z) H1 + 2 z / (3 pi)``: one Struve order fewer, and no
    cancellation between the two ``C^3`` ripple terms.
    """
    C = np.asarray(C, dtype=float)
    if xi2 == 0.0:
        return C**3
    z, h0, h1 = _struve01(C, xi1)
    return C**3 + xi2 * C * (z * h0 - h1)


def guduru_force(C, xi1: float, xi2: float):
    """Load on the equilibrium curve, seed (A2): ``F = F_H(C) - sqrt(2 C^3)``."""
    C = np.asarray(C, dtype=float)
    return guduru_hertz_force(C, xi1, xi2) - np.sqrt(2.0 * C**3)


def guduru_ddelta_dc(C, xi1: float, xi2: float):
    """``dDelta/dC`` along (A1), from ``H0' = 2/pi - H1``:
    ``2 C - sqrt(2 / C) / 3 + (2/3) xi1 xi2 [H0 + z (2/pi - H1)]``, ``z = xi1 C``.

    A state on the curve is stable under displacement control iff this is positive.
    """
    C = np.asarray(C, dtype=float)
    base = 2.0 * C - np.sqrt(2.0 / C) / 3.0
    if xi2 == 0.0:
        return base
    z, h0, h1 = _struve01(C, xi1)
    return base + (2.0 / 3.0) * xi1 * xi2 * (h0 + z * (2.0 / math.pi - h1))


def guduru_dforce_dc(C, xi1: float, xi2: float):
    """``dF/dC`` along (A2): ``3 C^2 - 3 sqrt(C / 2) + xi1 xi2 C [H0 + z (2/pi - H1)]``.

    A state on the curve is stable under load control iff this is positive.
    """
    C = np.asarray(C, dtype=float)
    base = 3.0 * C**2 - 3.0 * np.sqrt(0.5 * C)
    if xi2 == 0.0:
        return base
    z, h0, h1 = _struve01(C, xi1)
    return base + xi1 * xi2 * C * (h0 + z * (2.0 / math.pi - h1))


def energy_release_rate(C, F, xi1: float, xi2: float):
    """Dimensionless energy release rate ``Gamma = G / w = (F_H(C) - F)^2 / (2 C^3)``, seed (A3).

    At a fixed contact radius ``C``, ``Gamma = 1`` on the equilibrium curve (A2). A load below
    it (more tensile, ``F < F_H - sqrt(2 C^3)``) gives ``Gamma > 1``: the interface crack at the
    contact edge advances and the contact shrinks. A load between the curve and ``F_H`` gives
    ``Gamma < 1``: the contact grows. Above ``F_H`` the edge is in compression; the square then
    hides the sign of the stress intensity factor (the contact grows there as well).

    Parameters
    ----------
    C : float or array_like
        Contact radius ``c / c_r`` (> 0).
    F : float or array_like
        Applied load ``f / (3 pi R w)``, compressive positive.
    xi1, xi2 : float
        Ripple wavenumber and amplitude.

    Returns
    -------
    float or numpy.ndarray
    """
    C = np.asarray(C, dtype=float)
    return (guduru_hertz_force(C, xi1, xi2) - np.asarray(F, dtype=float)) ** 2 / (2.0 * C**3)


# --- Kesari's envelope (A5, A6) -----------------------------------------------------------------


class Envelope(NamedTuple):
    """Lower and upper envelope of the folded curve at contact radii ``C`` (seed A5, A6)."""

    delta_lower: np.ndarray
    delta_upper: np.ndarray
    force_lower: np.ndarray
    force_upper: np.ndarray


def kesari_envelope(C, xi1: float, xi2: float, datum: str = "mean") -> Envelope:
    """Kesari's envelope of the oscillating Guduru curve, valid for ``xi1 C >> 1``:

    ``Delta = C^2 - (2/3) sqrt(2C) +/- (8/(9 pi))^(1/2) |xi2| xi1^(1/2) C^(1/2)``  (A5),
    ``F = C^3 - sqrt(2 C^3) +/- (2/pi)^(1/2) |xi2| xi1^(1/2) C^(3/2)``  (A6).

    The seed's garbled factor is ``|xi2|``; the amplitudes follow from ``H0 ~ Y0 + 2/(pi z)`` and
    ``H1 ~ Y1 + 2/pi`` with ``|Y0|, |Y1| <~ (2/(pi z))^(1/2)``.

    Parameters
    ----------
    C : array_like
        Contact radii.
    xi1, xi2 : float
        Ripple wavenumber and amplitude.
    datum : {"mean", "centre"}
        ``"mean"`` (default) is (A5) as printed: the approach measured from the ripple's mean plane.
        Guduru's (A1) measures it from the surface point on the axis, which lies ``A`` (i.e.
        ``4 xi2 / (3 pi)`` in units of ``c_r^2 / R``) from the mean plane: the ``2/(pi z)`` part of
        ``H0`` leaves this constant in (A1). ``"centre"`` adds it, so that the Delta envelope bounds
        (A1) directly. The load envelope is the same for both (the ``2/pi`` parts cancel in F).

    Returns
    -------
    Envelope
    """
    if datum not in ("mean", "centre"):
        raise ValueError(f"datum = {datum!r}: allowed values are 'mean' and 'centre'")
    C = np.asarray(C, dtype=float)
    amp_d = math.sqrt(8.0 / (9.0 * math.pi)) * abs(xi2) * math.sqrt(xi1) * np.sqrt(C)
    amp_f = math.sqrt(2.0 / math.pi) * abs(xi2) * math.sqrt(xi1) * C**1.5
    d0 = jkr_delta(C) + (4.0 * xi2 / (3.0 * math.pi) if datum == "centre" else 0.0)
    f0 = jkr_force(C)
    return Envelope(d0 - amp_d, d0 + amp_d, f0 - amp_f, f0 + amp_f)


# --- validity -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Validity:
    """Whether Guduru's full-contact solution applies: it does if the gap is monotonic (condition
    12) or the ripple troughs jump into contact (condition 13)."""

    valid: bool
    monotonicity: Condition
    jump_to_contact: Condition
    reason: str

    def to_dict(self) -> dict:
        return {
            "valid": self.valid,
            "reason": self.reason,
            "monotonicity": self.monotonicity.to_dict(),
            "jump_to_contact": self.jump_to_contact.to_dict(),
        }


def guduru_validity(xi1: float, xi2: float) -> Validity:
    """Verdict on Guduru's solution for the ripple ``(xi1, xi2)``; see :class:`Validity`."""
    m = monotonicity(xi1, xi2)
    j = jump_to_contact(xi1, xi2)
    if m.holds:
        reason = "gap is monotonic (12): the contact stays one disc"
    elif j.holds:
        reason = "gap not monotonic, but the troughs jump into contact (13): full contact"
    else:
        reason = "neither (12) nor (13) holds: partial (ring) contact, Guduru's solution not valid"
    return Validity(
        valid=bool(m.holds or j.holds), monotonicity=m, jump_to_contact=j, reason=reason
    )


# --- load-controlled pull-off -------------------------------------------------------------------


class PullOff(NamedTuple):
    """Load-controlled pull-off: ``force = -min F`` (positive), at contact radius ``c`` and
    approach ``delta``."""

    force: float
    c: float
    delta: float


def _grid(xi1: float, c_max: float, points_per_period: int, c_min: float = 1e-4) -> np.ndarray:
    # Geometric near C = 0 (where sqrt(C) terms vary fastest), uniform beyond; the uniform step
    # resolves the ripple period 2 pi / xi1 with `points_per_period` points.
    h = 0.01 if xi1 == 0.0 else min(0.01, 2.0 * math.pi / xi1 / points_per_period)
    c_knee = min(0.05, c_max)
    head = np.geomspace(c_min, c_knee, 60)
    n = max(2, math.ceil((c_max - c_knee) / h) + 1)
    tail = np.linspace(c_knee, c_max, n)
    return np.unique(np.concatenate([head, tail]))


def _roots_of(fun, c: np.ndarray, vals: np.ndarray) -> list[float]:
    """Sign changes of ``vals`` sampled at ``c``, refined with brentq on the scalar ``fun``."""
    s = np.sign(vals)
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
    return [optimize.brentq(fun, c[i], c[i + 1], xtol=1e-14, rtol=1e-14) for i in idx]


def _scalar(f, xi1, xi2):
    return lambda c: float(f(np.array([c]), xi1, xi2)[0])


def _check_ripple(xi1: float, xi2: float) -> tuple[float, float]:
    xi1 = check_value("xi1", xi1, *RANGES["xi1"])
    xi2 = check_value("xi2", xi2, *RANGES["xi2"])
    if xi1 == 0.0 and xi2 != 0.0:
        raise ValueError(
            f"xi1 = 0 (infinite ripple wavelength) with xi2 = {xi2:g}: a ripple needs xi1 in "
            f"(0, {RANGES['xi1'][1]:g}]; use xi2 = 0 for the smooth sphere"
        )
    return xi1, xi2


def load_control_pull_off(
    xi1: float, xi2: float, c_max: float = 5.0, points_per_period: int = 64
) -> PullOff:
    """Guduru's load-controlled pull-off: the global minimum of (A2) over ``0 < C <= c_max``.

    Under load control the contact radius only decreases while the load is lowered and each fold
    of ``F(C)`` is crossed by a jump to smaller ``C``; detachment happens when the load passes the
    lowest value of ``F`` on ``(0, C_start]``. ``c_max`` stands for the largest contact reached.

    Returns
    -------
    PullOff
        ``force = -min F`` (positive; 0.5 for JKR, at ``C = 2^(-1/3)``).
    """
    xi1, xi2 = _check_ripple(xi1, xi2)
    c_max = check_value("c_max", c_max, 0.0, 1e3, lo_in=False)
    c = _grid(xi1, c_max, points_per_period)
    f = guduru_force(c, xi1, xi2)
    i = int(np.argmin(f))
    c_best, f_best = float(c[i]), float(f[i])
    if 0 < i < len(c) - 1:
        # Refine the grid minimum at the zero of dF/dC in the bracketing cells.
        df = _scalar(guduru_dforce_dc, xi1, xi2)
        lo, hi = c[i - 1], c[i + 1]
        if df(lo) < 0.0 < df(hi):
            c_best = optimize.brentq(df, lo, hi, xtol=1e-14, rtol=1e-14)
            f_best = min(f_best, float(guduru_force(np.array([c_best]), xi1, xi2)[0]))
    return PullOff(
        force=-f_best, c=c_best, delta=float(guduru_delta(np.array([c_best]), xi1, xi2)[0])
    )


def guduru_pull_off_load_control(xi1: float, xi2: float, c_max: float = 5.0) -> float:
    """``F_c = -min_{C <= c_max} F(C)`` of (A2), reported positive (physics.md §4.4: 0.6618 for the
    seed case A2, 0.5706 for A3, 0.5 for JKR). See :func:`load_control_pull_off`."""
    return load_control_pull_off(xi1, xi2, c_max).force


# --- displacement-controlled cycle --------------------------------------------------------------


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

    @property
    def n_jumps(self) -> int:
        return len(self.jumps)

    def summary(self) -> dict:
        """Scalars, JSON-ready."""
        return {
            "xi1": self.xi1,
            "xi2": self.xi2,
            "delta_max": self.delta_max,
            "c_max": self.c_max,
            "pull_off_force": self.pull_off_force,
            "pull_off_c": self.pull_off_c,
            "dissipated_energy": self.dissipated_energy,
            "detach_delta": self.detach_delta,
            "n_jumps": self.n_jumps,
            "valid": self.validity.valid,
        }

    def to_dict(self, curves: bool = True) -> dict:
        out = self.summary()
        out["validity"] = self.validity.to_dict()
        out["jumps"] = [vars(j).copy() for j in self.jumps]
        if curves:
            out["approach"] = self.approach.to_dict()
            out["retraction"] = self.retraction.to_dict()
        return out


class _Curve:
    """Guduru's curve sampled on a grid, with its folds (zeros of dDelta/dC) located exactly."""

    def __init__(self, xi1: float, xi2: float, c_max: float, points_per_period: int):
        self.xi1, self.xi2 = xi1, xi2
        self.c = _grid(xi1, c_max, points_per_period)
        self.delta = guduru_delta(self.c, xi1, xi2)
        self.force = guduru_force(self.c, xi1, xi2)
        self.d_fun = _scalar(guduru_delta, xi1, xi2)
        self.f_fun = _scalar(guduru_force, xi1, xi2)
        self.dd_fun = _scalar(guduru_ddelta_dc, xi1, xi2)
        self.df_fun = _scalar(guduru_dforce_dc, xi1, xi2)
        self.folds = np.array(
            _roots_of(self.dd_fun, self.c, guduru_ddelta_dc(self.c, xi1, xi2)), dtype=float
        )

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
        g = guduru_force(cc, self.xi1, self.xi2) * guduru_ddelta_dc(cc, self.xi1, self.xi2)
        return float(np.sum((half * w).ravel() * g))

    def min_force(self, a: float, b: float) -> tuple[float, float]:
        """Minimum of F over [a, b] and where: ends plus the zeros of dF/dC inside."""
        cs = self.samples(a, b)
        cand = [a, b, *_roots_of(self.df_fun, cs, guduru_dforce_dc(cs, self.xi1, self.xi2))]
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
    c_land = curve.cross_up(0.0, delta_in)
    if c_land is None:
        raise _NeedLargerGrid
    jumps.append(AnalyticJump("approach", delta_in, 0.0, curve.f_fun(c_land), 0.0, c_land))
    while True:
        _, hi = curve.branch(c_land)
        top = min(hi, curve.c_max)
        if curve.d_fun(top) >= delta_max:
            c_top = optimize.brentq(lambda x: curve.d_fun(x) - delta_max, c_land, top, xtol=1e-14)
            app_c.append(curve.samples(c_land, c_top))
            work += curve.work(c_land, c_top)
            break
        if not math.isfinite(hi):
            raise _NeedLargerGrid
        app_c.append(curve.samples(c_land, hi))
        work += curve.work(c_land, hi)
        d_fold = curve.d_fun(hi)
        c_next = curve.cross_up(hi, d_fold)
        if c_next is None:
            raise _NeedLargerGrid
        jumps.append(
            AnalyticJump("approach", d_fold, curve.f_fun(hi), curve.f_fun(c_next), hi, c_next)
        )
        c_land = c_next

    # Retraction from the top: down the stable branch; at its lower fold the contact shrinks at
    # fixed Delta to the next down-crossing, or to zero (detachment, F = 0 afterwards).
    ret_c: list[np.ndarray] = []
    f_min, c_at_min = math.inf, math.nan
    c_cur = c_top
    while True:
        lo, _ = curve.branch(c_cur)
        ret_c.append(curve.samples(lo, c_cur)[::-1])
        work -= curve.work(lo, c_cur)
        fm, cm = curve.min_force(lo, c_cur)
        if fm < f_min:
            f_min, c_at_min = fm, cm
        d_fold = curve.d_fun(lo)
        c_next = curve.cross_down(lo, d_fold)
        f_after = curve.f_fun(c_next) if c_next is not None else 0.0
        jumps.append(
            AnalyticJump("retraction", d_fold, curve.f_fun(lo), f_after, lo, c_next or 0.0)
        )
        if c_next is None:
            detach = d_fold
            break
        c_cur = c_next
    return app_c, ret_c, jumps, work, f_min, c_at_min, detach


def _path(curve: _Curve, pieces: list[np.ndarray], head: list[float], tail: list[float]):
    """Concatenate branch samples, with separated states (F = 0, C = 0) at the Deltas ``head``
    before and ``tail`` after them."""
    c = np.concatenate(pieces)
    d = guduru_delta(c, curve.xi1, curve.xi2)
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

    Returns
    -------
    AnalyticCycle
        ``pull_off_force = -min F`` on the retraction path (positive; 0.5 for JKR, reached at
        ``C = 2^(-1/3)`` before the detachment at ``F = -5/18``), ``dissipated_energy`` = loop
        integral of ``F dDelta`` (approach then retraction; jumps at fixed Delta add nothing).
    """
    xi1, xi2 = _check_ripple(xi1, xi2)
    delta_max = check_value("delta_max", delta_max, *RANGES["delta_max"])
    if int(points_per_period) < 16:
        raise ValueError(f"points_per_period = {points_per_period!r} is outside [16, inf)")
    explicit = c_max is not None
    if explicit:
        c_max = check_value("c_max", c_max, 0.0, 1e3, lo_in=False)
    else:
        # JKR contact at delta_max plus room for ripple excursions (Kesari amplitude, offset).
        c_max = 1.5 * math.sqrt(delta_max + 1.0) + 4.0 * abs(xi2) * max(1.0, xi1) ** 0.25
    while True:
        curve = _Curve(xi1, xi2, c_max, int(points_per_period))
        try:
            app_c, ret_c, jumps, work, f_min, c_at_min, detach = _trace(curve, delta_max, 0.0)
            break
        except _NeedLargerGrid:
            if explicit or c_max > 1e3:
                raise ValueError(
                    f"c_max = {c_max:g} is too small: the approach does not reach delta_max = "
                    f"{delta_max:g} on the curve (xi1 = {xi1:g}, xi2 = {xi2:g})"
                ) from None
            c_max *= 1.5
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
    )
