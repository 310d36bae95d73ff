"""Guduru's full-contact solution for the concentrically rippled sphere (seed A1-A3), its
validity verdict (conditions 12 and 13) and the load-controlled pull-off.

Units contract: Guduru units, as :mod:`solver.reference` states them.

Guduru's solution assumes one simply connected (full) contact disc. Where that assumption fails
(:func:`guduru_validity`) the curves are still computed, but they do not describe the physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy import optimize

from solver.params import RANGES, Condition, check_value, jump_to_contact, monotonicity
from solver.reference.jkr import jkr_delta_of
from solver.reference.struve import struve_safe

__all__ = [
    "PullOff",
    "Validity",
    "energy_release_rate",
    "guduru_ddelta_dc",
    "guduru_delta",
    "guduru_dforce_dc",
    "guduru_force",
    "guduru_hertz_force",
    "guduru_pull_off_load_control",
    "guduru_validity",
    "load_control_pull_off",
]


#: ``(H_0(z), H_1(z))`` from a table instead of scipy while set
#: (:func:`solver.reference.struve_table.tabulated_struve`); None: the exact functions.
STRUVE01 = None


def _struve01(C, xi1):
    z = xi1 * np.asarray(C, dtype=float)
    if STRUVE01 is not None:
        h0, h1 = STRUVE01(z)
        return z, h0, h1
    return z, struve_safe(0, z), struve_safe(1, z)


def _struve01_float(c: float, xi1: float) -> tuple[float, float, float]:
    # _struve01 of one float, in floats: the table's own scalar path where it applies (the
    # numbers _struve01 gives a one-element array), else that array path itself
    z = xi1 * c
    table = STRUVE01
    if table is not None and abs(z) < table.z_max:
        h0, h1 = table.scalar(z)
        return z, h0, h1
    _, h0, h1 = _struve01(np.array([c]), xi1)
    return z, float(h0[0]), float(h1[0])


# Each of Guduru's functions has one body, written for either kind of argument: arrays with
# (np.sqrt, _struve01), one float with (math.sqrt, _struve01_float) for brentq, whose scalar
# calls are most of a fine ripple's cycle and fit (through a one-element array a call of the
# stage slope costs an order of magnitude more: ~20 us against ~2 us on the AMD EPYC).
# The same operations in the same order: the same numbers to the last bit.
_ARRAY = (np.sqrt, _struve01)
_FLOAT = (math.sqrt, _struve01_float)


def _delta(C, xi1, xi2, sqrt, struve):
    if xi2 == 0.0:
        return jkr_delta_of(C, sqrt)
    _, h0, _ = struve(C, xi1)
    return jkr_delta_of(C, sqrt) + (2.0 / 3.0) * xi1 * xi2 * C * h0


def _hertz_force(C, xi1, xi2, sqrt, struve):
    if xi2 == 0.0:
        return C**3
    z, h0, h1 = struve(C, xi1)
    return C**3 + xi2 * C * (z * h0 - h1)


def _force(C, xi1, xi2, sqrt, struve):
    return _hertz_force(C, xi1, xi2, sqrt, struve) - sqrt(2.0 * C**3)


def _ddelta_dc(C, xi1, xi2, sqrt, struve):
    base = 2.0 * C - sqrt(2.0 / C) / 3.0
    if xi2 == 0.0:
        return base
    z, h0, h1 = struve(C, xi1)
    return base + (2.0 / 3.0) * xi1 * xi2 * (h0 + z * (2.0 / math.pi - h1))


def _dforce_dc(C, xi1, xi2, sqrt, struve):
    base = 3.0 * (C * C) - 3.0 * sqrt(0.5 * C)
    if xi2 == 0.0:
        return base
    z, h0, h1 = struve(C, xi1)
    return base + xi1 * xi2 * C * (h0 + z * (2.0 / math.pi - h1))


def guduru_delta(C, xi1: float, xi2: float):
    """Approach on the equilibrium curve, seed (A1):
    ``Delta = C^2 - (2/3) sqrt(2 C) + (2/3) xi1 xi2 C H0(xi1 C)``.

    Examples
    --------
    >>> round(float(guduru_delta(np.array([1.0]), 0.0, 0.0)[0]), 6)  # JKR: 1 - (2/3) sqrt 2
    0.057191
    """
    return _delta(np.asarray(C, dtype=float), xi1, xi2, *_ARRAY)


def guduru_hertz_force(C, xi1: float, xi2: float):
    """The adhesionless (Hertz-like) load ``F_H = C^3 + xi2 C [xi1 C H0(xi1 C) - H1(xi1 C)]`` that
    keeps a contact of radius ``C`` at the approach of (A1) without the JKR flat-punch term.

    This is the seed's ``C^3 + (2/(3 pi)) xi1^2 xi2 C^3 + xi2 C H1 - xi1 xi2 C^2 H2`` rewritten
    with the recurrence ``H0 + H2 = (2/z) H1 + 2 z / (3 pi)``: one Struve order fewer, and no
    cancellation between the two ``C^3`` ripple terms.

    Examples
    --------
    >>> float(guduru_hertz_force(np.array([1.0]), 0.0, 0.0)[0])  # Hertz: C^3
    1.0
    """
    return _hertz_force(np.asarray(C, dtype=float), xi1, xi2, *_ARRAY)


def guduru_force(C, xi1: float, xi2: float):
    """Load on the equilibrium curve, seed (A2): ``F = F_H(C) - sqrt(2 C^3)``.

    Examples
    --------
    >>> round(float(guduru_force(np.array([1.0]), 0.0, 0.0)[0]), 6)  # 1 - sqrt 2
    -0.414214
    """
    return _force(np.asarray(C, dtype=float), xi1, xi2, *_ARRAY)


def guduru_ddelta_dc(C, xi1: float, xi2: float):
    """``dDelta/dC`` along (A1), from ``H0' = 2/pi - H1``:
    ``2 C - sqrt(2 / C) / 3 + (2/3) xi1 xi2 [H0 + z (2/pi - H1)]``, ``z = xi1 C``.

    A state on the curve is stable under displacement control iff this is positive.

    Examples
    --------
    >>> c = np.array([1.0])
    >>> round(float(guduru_ddelta_dc(c, 5.0, 0.02)[0]), 6) == round(float((guduru_delta(c + 1e-6, 5.0, 0.02) - guduru_delta(c - 1e-6, 5.0, 0.02))[0] / 2e-6), 6)
    True
    """
    return _ddelta_dc(np.asarray(C, dtype=float), xi1, xi2, *_ARRAY)


def guduru_dforce_dc(C, xi1: float, xi2: float):
    """``dF/dC`` along (A2): ``3 C^2 - 3 sqrt(C / 2) + xi1 xi2 C [H0 + z (2/pi - H1)]``.

    A state on the curve is stable under load control iff this is positive.

    Examples
    --------
    The slope of :func:`guduru_force` (a central difference, good to ~h^2 |F'''| + eps/h ~ 1e-10):

    >>> h = 1e-6
    >>> slope = (guduru_force(1.0 + h, 5.0, 0.02) - guduru_force(1.0 - h, 5.0, 0.02)) / (2 * h)
    >>> bool(abs(guduru_dforce_dc(1.0, 5.0, 0.02) - slope) < 1e-6)
    True
    """
    return _dforce_dc(np.asarray(C, dtype=float), xi1, xi2, *_ARRAY)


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

    Examples
    --------
    >>> c = np.array([1.0])
    >>> round(float(energy_release_rate(c, guduru_force(c, 5.0, 0.02), 5.0, 0.02)[0]), 12)  # on the curve: G = w
    1.0
    """
    C = np.asarray(C, dtype=float)
    return (guduru_hertz_force(C, xi1, xi2) - np.asarray(F, dtype=float)) ** 2 / (2.0 * C**3)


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
    """Verdict on Guduru's solution for the ripple ``(xi1, xi2)``; see :class:`Validity`.

    Examples
    --------
    >>> v = guduru_validity(10.0, 0.02)
    >>> v.valid
    True
    """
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


class PullOff(NamedTuple):
    """Load-controlled pull-off: ``force = -min F`` (positive), at contact radius ``c`` and
    approach ``delta``."""

    force: float
    c: float
    delta: float


def sample_grid(
    xi1: float, c_max: float, points_per_period: int, c_min: float = 1e-4
) -> np.ndarray:
    # Geometric near C = 0 (where sqrt(C) terms vary fastest), uniform beyond; the uniform step
    # resolves the ripple period 2 pi / xi1 with `points_per_period` points.
    """Contact radii at which Guduru's curve is sampled: geometric near C = 0, then ``points_per_period`` per ripple period up to ``c_max``.

    Examples
    --------
    >>> c = sample_grid(10.0, 2.0, 64)
    >>> float(c[0]), float(c[-1]), bool(np.all(np.diff(c) > 0))
    (0.0001, 2.0, True)
    """
    h = 0.01 if xi1 == 0.0 else min(0.01, 2.0 * math.pi / xi1 / points_per_period)
    c_knee = min(0.05, c_max)
    head = np.geomspace(c_min, c_knee, 60)
    n = max(2, math.ceil((c_max - c_knee) / h) + 1)
    tail = np.linspace(c_knee, c_max, n)
    return np.unique(np.concatenate([head, tail]))


def roots_of(fun, c: np.ndarray, vals: np.ndarray) -> list[float]:
    """Sign changes of ``vals`` sampled at ``c``, refined with brentq on the scalar ``fun``.

    Examples
    --------
    >>> c = np.linspace(0.0, 3.0, 30)
    >>> [round(r, 12) for r in roots_of(lambda x: x - 1.0, c, c - 1.0)]
    [1.0]
    """
    s = np.sign(vals)
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
    return [optimize.brentq(fun, c[i], c[i + 1], xtol=1e-14, rtol=1e-14) for i in idx]


#: Guduru's vectorized functions and their one bodies (:func:`scalar_fn` runs them on floats).
_BODIES = {
    guduru_delta: _delta,
    guduru_hertz_force: _hertz_force,
    guduru_force: _force,
    guduru_ddelta_dc: _ddelta_dc,
    guduru_dforce_dc: _dforce_dc,
}


def scalar_fn(f, xi1, xi2):
    """``f(C, xi1, xi2)`` (vectorized in ``C``) as a function of a float ``C`` (for brentq):
    Guduru's own functions through their bodies on floats (the same numbers, an order of
    magnitude faster than a one-element array), any other ``f`` through a one-element array.

    Examples
    --------
    >>> f = scalar_fn(guduru_hertz_force, 0.0, 0.0)
    >>> f(2.0)
    8.0
    >>> scalar_fn(guduru_ddelta_dc, 5.0, 0.02)(1.3) == float(guduru_ddelta_dc(np.array([1.3]), 5.0, 0.02)[0])
    True
    """
    body = _BODIES.get(f)
    if body is not None:
        return lambda c: float(body(float(c), xi1, xi2, *_FLOAT))
    return lambda c: float(f(np.array([c]), xi1, xi2)[0])


def check_ripple(xi1: float, xi2: float) -> tuple[float, float]:
    """``(xi1, xi2)`` as floats within :data:`solver.params.RANGES`, else ``ValueError`` naming the parameter.

    Examples
    --------
    >>> check_ripple(10, 0.02)
    (10.0, 0.02)
    >>> check_ripple(0.0, 0.1)
    Traceback (most recent call last):
        ...
    ValueError: xi1 = 0 (infinite ripple wavelength) with xi2 = 0.1: a ripple needs xi1 in (0, 200]; use xi2 = 0 for the smooth sphere
    """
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

    Examples
    --------
    >>> p = load_control_pull_off(0.0, 0.0)  # JKR: -min F = 1/2 at C = 1/2
    >>> round(p.force, 6), round(p.c, 4)
    (0.5, 0.7937)
    """
    xi1, xi2 = check_ripple(xi1, xi2)
    c_max = check_value("c_max", c_max, 0.0, 1e3, lo_in=False)
    c = sample_grid(xi1, c_max, points_per_period)
    f = guduru_force(c, xi1, xi2)
    i = int(np.argmin(f))
    c_best, f_best = float(c[i]), float(f[i])
    if 0 < i < len(c) - 1:
        # Refine the grid minimum at the zero of dF/dC in the bracketing cells.
        df = scalar_fn(guduru_dforce_dc, xi1, xi2)
        lo, hi = c[i - 1], c[i + 1]
        if df(lo) < 0.0 < df(hi):
            c_best = optimize.brentq(df, lo, hi, xtol=1e-14, rtol=1e-14)
            f_best = min(f_best, float(guduru_force(np.array([c_best]), xi1, xi2)[0]))
    return PullOff(
        force=-f_best, c=c_best, delta=float(guduru_delta(np.array([c_best]), xi1, xi2)[0])
    )


def guduru_pull_off_load_control(xi1: float, xi2: float, c_max: float = 5.0) -> float:
    """``F_c = -min_{C <= c_max} F(C)`` of (A2), reported positive (docs/physics.md §4.4: 0.6618 for the
    seed case A2, 0.5706 for A3, 0.5 for JKR). See :func:`load_control_pull_off`.

    Examples
    --------
    >>> round(guduru_pull_off_load_control(0.0, 0.0), 6)
    0.5
    """
    return load_control_pull_off(xi1, xi2, c_max).force
