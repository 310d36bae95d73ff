"""Struve functions H_0, H_1 tabulated once and interpolated, for many Guduru cycles at one go.

Units contract: pure functions of a real argument ``z = xi1 C`` (dimensionless); no physical
units.

Guduru's curve (A1)-(A2) needs ``H_0(xi1 C)`` and ``H_1(xi1 C)`` at every contact radius the
cycle visits, and its folds and minima are refined by brentq one scalar at a time, so one
:func:`~solver.reference.analytic_cycle` costs 20-40 ms, most of it in scipy's Struve functions
(about 15 us an element).  A table of the physics prior (thousands of cycles over a box of
ripples) evaluates the same two smooth functions over and over.  :class:`StruveTable` samples
them once on a uniform grid of ``z`` and interpolates by cubic Hermite with their exact
derivatives (``H_0' = 2/pi - H_1``, ``H_1' = H_0 - H_1 / z``): the error is at most ``h^4/384
max|H^(4)|``, about 1e-11 at the default step ``h = 1/128`` (measured against scipy below
z = 150: 3e-12).  :func:`tabulated_struve` routes Guduru's functions through a table inside a
``with`` block; outside the table's range the exact functions are used.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from solver.reference.struve import struve_safe

__all__ = ["DEFAULT_STEP", "StruveTable", "tabulated_struve"]

#: Grid step in z of the table (error ~ step^4 / 384, see the module docstring).
DEFAULT_STEP = 1.0 / 128.0


class StruveTable:
    """``(H_0(z), H_1(z))`` by cubic Hermite interpolation on ``0 <= z <= z_max``.

    Parameters
    ----------
    z_max : float
        Largest argument tabulated (> 0); beyond it the exact functions are evaluated.
    step : float
        Grid step in z.
    """

    def __init__(self, z_max: float, step: float = DEFAULT_STEP):
        if not (z_max > 0 and math.isfinite(z_max)):
            raise ValueError(f"z_max = {z_max!r} must be finite and > 0")
        if not (0 < step <= 0.1):
            raise ValueError(f"step = {step!r} is outside (0, 0.1]")
        n = math.ceil(z_max / step) + 1
        self.step = float(step)
        self.z = np.arange(n) * self.step
        self.z_max = float(self.z[-1])
        self.h0 = struve_safe(0, self.z)  # numpy arrays; _scalar reads them as floats
        self.h1 = struve_safe(1, self.z)
        self.d0 = 2.0 / math.pi - self.h1
        # H_1 ~ 2 z^2 / (3 pi) at small z, so H_1 / z -> 0 and H_1'(0) = 0
        with np.errstate(invalid="ignore", divide="ignore"):
            self.d1 = np.where(self.z > 0, self.h0 - self.h1 / self.z, 0.0)

    def _hermite(self, v, d, i, t):
        h = self.step
        t2, t3 = t * t, t * t * t
        return (
            (2 * t3 - 3 * t2 + 1) * v[i]
            + (t3 - 2 * t2 + t) * h * d[i]
            + (-2 * t3 + 3 * t2) * v[i + 1]
            + (t3 - t2) * h * d[i + 1]
        )

    def _scalar(self, z: float) -> tuple[float, float]:
        a = abs(z)
        i = int(a / self.step)
        t = a / self.step - i
        h = self.step
        t2, t3 = t * t, t * t * t
        w = (2 * t3 - 3 * t2 + 1, (t3 - 2 * t2 + t) * h, -2 * t3 + 3 * t2, (t3 - t2) * h)
        h0 = w[0] * self.h0[i] + w[1] * self.d0[i] + w[2] * self.h0[i + 1] + w[3] * self.d0[i + 1]
        h1 = w[0] * self.h1[i] + w[1] * self.d1[i] + w[2] * self.h1[i + 1] + w[3] * self.d1[i + 1]
        return (float(h0) if z >= 0 else -float(h0)), float(h1)

    def __call__(self, z) -> tuple[np.ndarray, np.ndarray]:
        """``(H_0(z), H_1(z))`` with the shape of ``z``; negative ``z`` by the functions' parity
        (H_0 odd, H_1 even)."""
        z = np.asarray(z, dtype=float)
        if z.size == 1 and abs(float(z.flat[0])) < self.z_max:
            # brentq's scalar calls, most of a cycle's: plain floats, no array overhead
            v = self._scalar(float(z.flat[0]))
            return np.full(z.shape, v[0]), np.full(z.shape, v[1])
        a = np.abs(z)
        inside = a <= self.z_max
        i = np.minimum((np.where(inside, a, 0.0) / self.step).astype(int), len(self.z) - 2)
        t = np.where(inside, a, 0.0) / self.step - i
        h0 = self._hermite(self.h0, self.d0, i, t)
        h1 = self._hermite(self.h1, self.d1, i, t)
        if not np.all(inside):
            out = ~inside
            h0 = np.where(out, 0.0, h0)
            h1 = np.where(out, 0.0, h1)
            h0[out] = struve_safe(0, a[out])
            h1[out] = struve_safe(1, a[out])
        return np.sign(z) * h0, h1


@contextmanager
def tabulated_struve(z_max: float, step: float = DEFAULT_STEP) -> Iterator[StruveTable]:
    """Inside the block, Guduru's functions (and so :func:`~solver.reference.analytic_cycle`)
    take H_0 and H_1 from a :class:`StruveTable` up to ``z_max``.  Not thread-safe: the switch
    is module state of :mod:`solver.reference.guduru`, restored on exit.

    Examples
    --------
    >>> from solver.reference.guduru import guduru_force
    >>> with tabulated_struve(10.0):
    ...     f = guduru_force(np.array([1.0]), 5.0, 0.02)
    >>> bool(np.isfinite(f[0]))
    True
    """
    from solver.reference import guduru

    table = StruveTable(z_max, step)
    before = guduru.STRUVE01
    guduru.STRUVE01 = table
    try:
        yield table
    finally:
        guduru.STRUVE01 = before
