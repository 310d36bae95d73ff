"""The JKR sphere (seed A4): load and approach against contact radius.

Units contract
--------------
Guduru units (:mod:`solver.units`): contact radius ``C = c / c_r``, approach ``Delta = delta R / c_r^2``
(``delta > 0`` pushes the sphere in), load ``F = f / (3 pi R w)`` compressive positive (pull-off
forces are reported positive, ``F_c = -min F``), ripple ``xi1 = k c_r``, ``xi2 = 3 pi A R / (4 c_r^2)``.
The Tabor parameter does not enter: these are zero-range (JKR-limit) references.
"""

from __future__ import annotations

import numpy as np

__all__ = ["jkr_delta", "jkr_force"]


def jkr_force(C):
    """JKR load ``F = C^3 - sqrt(2 C^3)`` (seed A4), compressive positive."""
    C = np.asarray(C, dtype=float)
    return C**3 - np.sqrt(2.0 * C**3)


def jkr_delta(C):
    """JKR approach ``Delta = C^2 - (2/3) sqrt(2 C)`` (seed A4)."""
    C = np.asarray(C, dtype=float)
    return C**2 - (2.0 / 3.0) * np.sqrt(2.0 * C)
