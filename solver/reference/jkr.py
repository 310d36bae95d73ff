"""The JKR sphere (seed A4): load and approach against contact radius.

Units contract: Guduru units, as :mod:`solver.reference` states them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["jkr_delta", "jkr_force"]


def jkr_force(C):
    """JKR load ``F = C^3 - sqrt(2 C^3)`` (seed A4), compressive positive.

    Examples
    --------
    >>> round(float(jkr_force(0.5 ** (1 / 3))), 12)  # the load-controlled pull-off
    -0.5
    """
    C = np.asarray(C, dtype=float)
    return C**3 - np.sqrt(2.0 * C**3)


def jkr_delta(C):
    """JKR approach ``Delta = C^2 - (2/3) sqrt(2 C)`` (seed A4).

    Examples
    --------
    >>> float(jkr_delta(2.0))  # 4 - 4/3
    2.666666666666667
    """
    return jkr_delta_of(np.asarray(C, dtype=float), np.sqrt)


def jkr_delta_of(C, sqrt):
    """:func:`jkr_delta`'s one body, with ``sqrt`` for the argument's kind: ``np.sqrt`` on
    arrays, ``math.sqrt`` on a float (brentq's calls: the same numbers, no array overhead).

    Examples
    --------
    >>> import math
    >>> jkr_delta_of(2.0, math.sqrt) == float(jkr_delta(2.0))
    True
    """
    return C * C - (2.0 / 3.0) * sqrt(2.0 * C)
