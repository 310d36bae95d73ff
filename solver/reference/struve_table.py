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
        self.h0 = struve_safe(0, self.z)  # numpy arrays; scalar() reads them as lists
        self.h1 = struve_safe(1, self.z)
        self.d0 = 2.0 / math.pi - self.h1
        # H_1 ~ 2 z^2 / (3 pi) at small z, so H_1 / z -> 0 and H_1'(0) = 0
        with np.errstate(invalid="ignore", divide="ignore"):
            self.d1 = np.where(self.z > 0, self.h0 - self.h1 / self.z, 0.0)
        # each grid point's (H_0, H_0', H_1, H_1') in one row: the vectorized path gathers rows
        self._packed = np.stack([self.h0, self.d0, self.h1, self.d1], axis=-1)
        self._lists: tuple[list[float], ...] | None = None  # for scalar(), made on first use

    def scalar(self, z: float) -> tuple[float, float]:
        """``(H_0(z), H_1(z))`` of one float with ``|z| < z_max``: the arithmetic of
        :meth:`__call__` on Python floats (the table read as lists: a numpy element costs more
        than the interpolation), so the same numbers to the last bit at about half the cost.

        Examples
        --------
        >>> t = StruveTable(20.0)
        >>> t.scalar(3.7) == tuple(float(v[0]) for v in t(np.array([3.7, 4.0])))
        True
        """
        if self._lists is None:
            self._lists = (self.h0.tolist(), self.d0.tolist(), self.h1.tolist(), self.d1.tolist())
        v0, d0, v1, d1 = self._lists
        a = abs(z)
        i = int(a / self.step)
        t = a / self.step - i
        h = self.step
        t2, t3 = t * t, t * t * t
        w0, w1, w2, w3 = 2 * t3 - 3 * t2 + 1, (t3 - 2 * t2 + t) * h, -2 * t3 + 3 * t2, (t3 - t2) * h
        h0 = w0 * v0[i] + w1 * d0[i] + w2 * v0[i + 1] + w3 * d0[i + 1]
        h1 = w0 * v1[i] + w1 * d1[i] + w2 * v1[i + 1] + w3 * d1[i + 1]
        return (h0 if z >= 0 else -h0), h1

    def __call__(self, z) -> tuple[np.ndarray, np.ndarray]:
        """``(H_0(z), H_1(z))`` with the shape of ``z``; negative ``z`` by the functions' parity
        (H_0 odd, H_1 even)."""
        z = np.asarray(z, dtype=float)
        if z.size == 1 and abs(float(z.flat[0])) < self.z_max:
            # brentq's scalar calls, most of a cycle's: plain floats, no array overhead
            v = self.scalar(float(z.flat[0]))
            return np.full(z.shape, v[0]), np.full(z.shape, v[1])
        a = np.abs(z)
        inside = a <= self.z_max
        every = bool(np.all(inside))
        u = (a if every else np.where(inside, a, 0.0)) / self.step
        i = np.minimum(u.astype(int), len(self.z) - 2)
        t = u - i
        # cubic Hermite weights, shared by both functions; one gather of each end's four values
        h = self.step
        t2, t3 = t * t, t * t * t
        w0, w1, w2, w3 = 2 * t3 - 3 * t2 + 1, (t3 - 2 * t2 + t) * h, -2 * t3 + 3 * t2, (t3 - t2) * h
        lo, hi = self._packed[i], self._packed[i + 1]
        h0 = w0 * lo[..., 0] + w1 * lo[..., 1] + w2 * hi[..., 0] + w3 * hi[..., 1]
        h1 = w0 * lo[..., 2] + w1 * lo[..., 3] + w2 * hi[..., 2] + w3 * hi[..., 3]
        if not every:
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
