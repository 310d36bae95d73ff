"""The JKR sphere (seed A4): load and approach against contact radius.

Units contract: Guduru units, as :mod:`solver.reference` states them.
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
