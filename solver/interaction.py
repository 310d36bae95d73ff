"""Lennard-Jones 9-3 surface force law (Derjaguin approximation of the 12-6 pair potential).

Units contract: gap ``H = h / eps``; traction ``P = p / (8 w / 3 eps)`` with attraction positive;
energy per area ``Psi`` in units of ``(8 w / 3)`` so that ``dPsi/dH = P``.

    P(H)   = H^-3 - H^-9              zero at H = 1, peak 2/(3 sqrt 3) at H = 3^(1/6)
    Psi(H) = -1/(2 H^2) + 1/(8 H^8)   Psi(1) = -3/8 (= -w in physical units)
    P'(H)  = -3 H^-4 + 9 H^-10
"""

from __future__ import annotations

import numba
import numpy as np

#: Peak tension P at H = 3^(1/6) (sigma_th = 16 w / (9 sqrt 3 eps) in physical units).
PEAK_TRACTION = 2.0 / (3.0 * np.sqrt(3.0))
#: Gap of peak tension.
H_PEAK = 3.0 ** (1.0 / 6.0)


@numba.njit(cache=True, nogil=True, fastmath=False)
def lj_all(h, p, dp, psi):
    """Fill ``p``, ``dp`` and ``psi`` with P(H), P'(H) and Psi(H) in one pass over ``h``."""
    for i in range(h.shape[0]):
        r = 1.0 / h[i]
        r2 = r * r
        r3 = r2 * r
        r8 = r2 * r2 * r2 * r2
        r9 = r8 * r
        p[i] = r3 - r9
        dp[i] = -3.0 * r3 * r + 9.0 * r9 * r
        psi[i] = -0.5 * r2 + 0.125 * r8


def traction(h):
    """P(H) = H^-3 - H^-9 (attraction positive)."""
    h = np.asarray(h, dtype=float)
    return h**-3 - h**-9


def traction_slope(h):
    """dP/dH = -3 H^-4 + 9 H^-10."""
    h = np.asarray(h, dtype=float)
    return -3.0 * h**-4 + 9.0 * h**-10


def potential(h):
    """Psi(H) = -1/(2H^2) + 1/(8H^8), with dPsi/dH = P."""
    h = np.asarray(h, dtype=float)
    return -0.5 * h**-2 + 0.125 * h**-8
