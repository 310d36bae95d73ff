"""The zero-range (JKR) limit of a BEM quantity, extrapolated in the Tabor parameter.

Units contract: whatever the values carry (``F_c`` in 3 pi R w, ``W_d`` in 3 pi w c_r^2); ``mu``
dimensionless.  Numbers in, numbers out: no solver runs and no plotting here.

As mu grows the Lennard-Jones range shrinks against the elastic deformation and the BEM's ``F_c``
and ``W_d`` approach the zero-range values (JKR for the smooth sphere, Guduru's solution where it
holds), with a correction that falls as a power of mu (the cohesive zone, ``0.7455 mu^-3/2`` in
sqrt(R eps), is ``0.39 mu^-2`` of the JKR radius).  Three values at the largest mu fix

    v(mu) = v_inf + a mu^-q

exactly; the same fit through the three next-largest values gives a second estimate, and their
difference is the error bar (the estimate's own convergence).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


@dataclass(frozen=True)
class Extrapolation:
    """``v_inf`` with its error bar, the exponent ``q`` and the ``mu`` used.

    Examples
    --------
    >>> Extrapolation(0.5, 0.01, 1.0, (2.0, 4.0, 8.0)).to_dict()["limit"]
    0.5
    """

    limit: float
    error: float
    exponent: float
    mus: tuple[float, ...]

    def to_dict(self) -> dict:
        return {
            "limit": self.limit,
            "error": self.error,
            "exponent": self.exponent,
            "mus": list(self.mus),
        }


def _three_point(mu: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """``(v_inf, q)`` of ``v = v_inf + a mu^-q`` through three points (mu increasing)."""
    d1, d2 = v[0] - v[1], v[1] - v[2]
    if d1 == 0.0 or d2 == 0.0 or (d1 > 0) != (d2 > 0):
        raise ValueError("extrapolation needs values that change monotonically with mu")
    target = d1 / d2

    def ratio(q: float) -> float:
        p = mu**-q
        return (p[0] - p[1]) / (p[1] - p[2]) - target

    lo, hi = 1e-3, 20.0
    if ratio(lo) * ratio(hi) > 0:
        raise ValueError(
            f"no power law mu^-q with 0 < q < 20 fits the values (difference ratio {target:.3g})"
        )
    q = brentq(ratio, lo, hi, xtol=1e-12)
    p = mu**-q
    a = d2 / (p[1] - p[2])
    return float(v[2] - a * p[2]), float(q)


def extrapolate_mu(mus, values) -> Extrapolation:
    """The ``mu -> inf`` limit of ``values`` (module docstring).

    Parameters
    ----------
    mus, values : array_like
        At least three (better four or more) values at distinct mu, in any order.

    Raises
    ------
    ValueError
        Fewer than three points, values that do not change monotonically over the last three,
        or no power law that fits them.

    Examples
    --------
    Values of ``0.5 + 1 / mu`` extrapolate to 0.5 with exponent 1:

    >>> mus = np.array([2.0, 4.0, 8.0, 16.0])
    >>> ex = extrapolate_mu(mus, 0.5 + 1.0 / mus)
    >>> round(ex.limit, 9), round(ex.exponent, 6), ex.error < 1e-9
    (0.5, 1.0, True)
    """
    mu = np.asarray(mus, dtype=float)
    v = np.asarray(values, dtype=float)
    if mu.shape != v.shape or mu.size < 3:
        raise ValueError("mus and values: at least three pairs of the same length")
    order = np.argsort(mu)
    mu, v = mu[order], v[order]
    limit, q = _three_point(mu[-3:], v[-3:])
    if mu.size >= 4:
        try:
            second, _ = _three_point(mu[-4:-1], v[-4:-1])
            error = abs(limit - second)
        except ValueError:
            error = abs(limit - v[-1])
    else:
        error = abs(limit - v[-1])
    if not math.isfinite(limit):
        raise ValueError("extrapolation did not give a finite limit")
    return Extrapolation(limit, error, q, tuple(float(m) for m in mu[-3:]))
