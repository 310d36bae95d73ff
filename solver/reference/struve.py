"""Struve functions H_0, H_1, H_2 that stay finite where scipy's return NaN.

Units contract: pure functions of a real argument; no physical units.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, special

__all__ = ["struve_safe"]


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

    Examples
    --------
    >>> round(float(struve_safe(0, np.array([0.0]))[0]), 12), round(float(struve_safe(1, np.array([1e4]))[0]), 4)
    (0.0, 0.6437)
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
