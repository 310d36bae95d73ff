"""Guduru's regime field: where his zero-range (JKR-limit) solution says a ripple strengthens.

Units contract: ``xi1``, ``xi2`` dimensionless (Guduru units, see :mod:`solver.params`); ``delta_max``
in ``c_r^2 / R``; pull-off forces ``F_c`` in ``3 pi R w`` (positive); the regime variable
``s = ln(F_c / F_c,JKR)`` is dimensionless with ``F_c,JKR = 1/2``, the smooth sphere's pull-off in
the same limit.  Numbers in, numbers out: no plotting here (the overlay is drawn by
:mod:`study.plots.phase`).

The pull-off is the displacement-controlled one of :func:`solver.reference.analytic_cycle` (the
sweep's BEM cycles are displacement controlled too), so ``s > 0`` (strengthening) where Guduru's
``F_c > 1/2`` and ``s < 0`` (weakening) below.  Where :func:`solver.reference.guduru_validity` says
the full-contact assumption fails the field is still computed, and ``valid`` marks it False.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.params import RANGES, check_value
from solver.reference import analytic_cycle, guduru_validity

__all__ = ["JKR_PULL_OFF", "GuduruRegime", "guduru_pull_off", "guduru_regime"]

#: The smooth sphere's pull-off in the JKR limit (displacement or load control alike), 3 pi R w.
JKR_PULL_OFF = 0.5


@dataclass(frozen=True)
class GuduruRegime:
    """Guduru's pull-off and regime on the grid ``xi1 x xi2``; 2-D fields are ``(n_xi2, n_xi1)``
    (rows follow ``xi2``, as :func:`numpy.meshgrid` and matplotlib's ``contour`` expect).

    Attributes
    ----------
    xi1, xi2 : numpy.ndarray
        The grid axes (1-D).
    pull_off : numpy.ndarray
        Guduru's displacement-controlled ``F_c`` (NaN where the cycle could not be traced).
    s : numpy.ndarray
        ``ln(F_c / 0.5)``: > 0 strengthening, < 0 weakening, exactly 0 on ``xi2 = 0``.
    valid : numpy.ndarray of bool
        Whether Guduru's full-contact solution applies there (conditions (12) or (13)).
    delta_max : float
        Deepest approach of the cycle.

    Examples
    --------
    :func:`guduru_regime` fills it; ``strengthening`` is where ``s > 0``:

    >>> guduru_regime([3.0, 6.0], [-0.1, 0.1]).strengthening.shape
    (2, 2)
    """

    xi1: np.ndarray
    xi2: np.ndarray
    pull_off: np.ndarray
    s: np.ndarray
    valid: np.ndarray
    delta_max: float

    @property
    def strengthening(self) -> np.ndarray:
        """True where Guduru's ``F_c`` exceeds the smooth JKR value 1/2."""
        return self.s > 0.0


def guduru_pull_off(xi1: float, xi2: float, delta_max: float = 1.0, points_per_period: int = 32):
    """Guduru's displacement-controlled pull-off ``F_c`` of one ripple (positive, ``3 pi R w``).

    ``xi2 = 0`` returns 1/2 exactly (JKR) rather than the traced value, so that the regime field is
    exactly 0 on the smooth sphere and a contour at 0 does not wiggle along the axis.

    Parameters
    ----------
    xi1, xi2 : float
        Ripple wavenumber and amplitude.
    delta_max : float
        Deepest approach, in ``c_r^2 / R``.
    points_per_period : int
        Grid points per ripple period of the analytic cycle (32 gives the same F_c to 4 digits as
        the default 64 on the demo's range, at less cost; the field needs many cycles).

    Returns
    -------
    float
        ``F_c``, or NaN where the cycle cannot be traced (outside the analytic grid's reach).

    Examples
    --------
    The smooth sphere is JKR's 1/2 exactly; a ripple's is the analytic cycle's:

    >>> from solver.reference import analytic_cycle
    >>> guduru_pull_off(5.0, 0.0), guduru_pull_off(5.0, 0.1) == analytic_cycle(5.0, 0.1, points_per_period=32).pull_off_force
    (0.5, True)
    """
    if xi2 == 0.0:
        return JKR_PULL_OFF
    try:
        cyc = analytic_cycle(xi1, xi2, delta_max=delta_max, points_per_period=points_per_period)
    except ValueError:
        # c_max could not be made large enough: report a gap in the field, not a made-up value
        return math.nan
    return float(cyc.pull_off_force)


def _axis(name: str, values) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise ValueError(f"{name} must be a 1-D array of at least 2 values, got shape {arr.shape}")
    lo, hi, lo_in, hi_in = RANGES[name]
    for i, v in enumerate(arr):
        check_value(f"{name}[{i}]", float(v), lo, hi, lo_in, hi_in)
    if np.any(np.diff(arr) <= 0):
        raise ValueError(f"{name} must be strictly increasing")
    return arr


def guduru_regime(xi1, xi2, delta_max: float = 1.0, *, points_per_period: int = 32) -> GuduruRegime:
    """Guduru's pull-off, regime variable and validity on the grid ``xi1 x xi2``.

    Parameters
    ----------
    xi1, xi2 : array_like
        Strictly increasing 1-D grid axes (at least 2 values each) inside :data:`solver.params.RANGES`
        (``xi1 > 0`` where ``xi2 != 0``).
    delta_max : float
        Deepest approach of the displacement-controlled cycle, ``c_r^2 / R`` (the sweep's
        ``[run] delta_max``).
    points_per_period : int
        See :func:`guduru_pull_off`.

    Returns
    -------
    GuduruRegime

    Raises
    ------
    ValueError
        An axis that is not increasing, too short or outside the supported range (named), or a bad
        ``delta_max``.

    Notes
    -----
    One analytic cycle per grid point, ~20-100 ms each: a 40 x 30 grid takes ~0.5-1.5 min on one
    core.  The field does not depend on mu, so one field serves every panel of a figure.

    Examples
    --------
    >>> field = guduru_regime([3.0, 6.0], [0.0, 0.1])
    >>> field.s[0].tolist()  # exactly 0 on the smooth sphere, xi2 = 0
    [0.0, 0.0]
    """
    x1 = _axis("xi1", xi1)
    x2 = _axis("xi2", xi2)
    delta_max = check_value("delta_max", delta_max, *RANGES["delta_max"])
    fc = np.full((x2.size, x1.size), math.nan)
    valid = np.zeros((x2.size, x1.size), dtype=bool)
    for i, b in enumerate(x2):
        for j, a in enumerate(x1):
            if a == 0.0 and b != 0.0:
                continue  # no ripple of infinite wavelength with an amplitude: leave a gap
            fc[i, j] = guduru_pull_off(float(a), float(b), delta_max, points_per_period)
            valid[i, j] = guduru_validity(float(a), float(b)).valid
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.log(fc / JKR_PULL_OFF)
    s[x2 == 0.0, :] = 0.0  # the smooth sphere is neither: exactly on the boundary
    return GuduruRegime(xi1=x1, xi2=x2, pull_off=fc, s=s, valid=valid, delta_max=delta_max)
