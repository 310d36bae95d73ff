"""Maugis-Dugdale adhesive sphere (Maugis 1992): load-controlled pull-off against lambda.

Units contract: Maugis units, as in his paper: ``A = a (K / (pi w R^2))^(1/3)``,
``P_bar = P / (pi w R)``, ``lambda = 2 sigma0 (R / (pi w K^2))^(1/3)`` with ``K = 4 E* / 3``.
Divide ``P_bar`` by 3 for the seed's ``F = f / (3 pi R w)``.  At equal peak stress with the LJ 9-3
law (``sigma0 = 16 w / (9 sqrt(3) eps)``), ``lambda = 1.15701 mu`` (docs/physics.md §1.1).

Equations (with ``m = c / a`` the ratio of the cohesive-zone edge to the contact radius):

    (lambda A^2 / 2) [sqrt(m^2-1) + (m^2-2) arctan sqrt(m^2-1)]
        + (4 lambda^2 A / 3) [sqrt(m^2-1) arctan sqrt(m^2-1) - m + 1] = 1
    P_bar = A^3 - lambda A^2 [sqrt(m^2-1) + m^2 arctan sqrt(m^2-1)]
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

#: lambda_MD / mu at matched peak stress.
LAMBDA_PER_MU = 2.0 * (16.0 / (9.0 * math.sqrt(3.0))) * (9.0 / (16.0 * math.pi)) ** (1.0 / 3.0)


def _m_of(a: float, lam: float) -> float:
    def g(m):
        s = math.sqrt(m * m - 1.0)
        t = math.atan(s)
        return (
            lam * a * a / 2.0 * (s + (m * m - 2.0) * t)
            + 4.0 * lam**2 * a / 3.0 * (s * t - m + 1.0)
            - 1.0
        )

    hi = 2.0
    while g(hi) < 0.0:
        hi *= 2.0
    return optimize.brentq(g, 1.0, hi, xtol=1e-14, rtol=1e-14)


def md_load(a: float, lam: float) -> float:
    """Load P_bar at contact radius A (Maugis units).

    Examples
    --------
    >>> round(float(md_load(1.0, 1e3)), 3)  # the JKR limit: A^3 - sqrt(6 A^3) at large lambda
    -1.449
    """
    m = _m_of(a, lam)
    s = math.sqrt(m * m - 1.0)
    return a**3 - lam * a * a * (s + m * m * math.atan(s))


def md_pull_off(lam: float) -> float:
    """Load-controlled pull-off -min P_bar over A (units pi R w): 2 for lambda -> 0, 1.5 for
    lambda -> infinity.

    Examples
    --------
    >>> round(md_pull_off(1e-3), 3), round(md_pull_off(1e3), 3)  # DMT 2, JKR 1.5
    (2.0, 1.5)
    """
    if not lam > 0.0:
        raise ValueError(f"lambda = {lam!r} must be > 0")
    grid = np.geomspace(1e-3, 5.0, 400)
    vals = [md_load(a, lam) for a in grid]
    i = int(np.argmin(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    res = optimize.minimize_scalar(lambda a: md_load(a, lam), bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-12})  # fmt: skip
    return -float(min(res.fun, vals[i]))
