"""Kesari's envelope of Guduru's oscillating curve (seed A5, A6).

Units contract: Guduru units, as :mod:`solver.reference` states them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from solver.reference.jkr import jkr_delta, jkr_force

__all__ = ["Envelope", "kesari_envelope"]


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

    Examples
    --------
    >>> e = kesari_envelope(np.array([1.0]), 20.0, 0.02)
    >>> bool(e.force_upper[0] >= e.force_lower[0])
    True
    """
    if datum not in ("mean", "centre"):
        raise ValueError(f"datum = {datum!r}: allowed values are 'mean' and 'centre'")
    C = np.asarray(C, dtype=float)
    amp_d = math.sqrt(8.0 / (9.0 * math.pi)) * abs(xi2) * math.sqrt(xi1) * np.sqrt(C)
    amp_f = math.sqrt(2.0 / math.pi) * abs(xi2) * math.sqrt(xi1) * C**1.5
    d0 = jkr_delta(C) + (4.0 * xi2 / (3.0 * math.pi) if datum == "centre" else 0.0)
    f0 = jkr_force(C)
    return Envelope(d0 - amp_d, d0 + amp_d, f0 - amp_f, f0 + amp_f)
