"""Non-periodic (free) elastic half-space on an ``n x n`` grid of square cells, applied by FFT.

Units contract
--------------
Lateral coordinates ``X = x / sqrt(R eps)``, cell side ``h`` in the same unit; displacement ``u`` in
``eps`` (toward the sphere); pressure ``P = p / (8 w / 3 eps)`` (attraction positive); nodal force
``q = h^2 P`` (pressure times cell area, X units).  Then (docs/physics.md §1.2-1.3)

    u_i = (8 mu^(3/2) / (3 pi)) sum_j I(x_i - x_j) P_j,
    I(x, y) = Phi(x+a, y+a) - Phi(x+a, y-a) - Phi(x-a, y+a) + Phi(x-a, y-a),   a = h / 2,
    Phi(X, Y) = X asinh(Y/|X|) + Y asinh(X/|Y|)

(Love's formula for uniform pressure on a square; self-influence ``8 a asinh(1)``).  The operator
``C_f = coef I / h^2`` (``u = C_f q``) is the force compliance: a convolution with an even kernel,
hence symmetric, and positive definite (the elastic energy ``q^T C_f q / 2`` is positive).  There is
no explicit stiffness matrix in 2D; see :mod:`solver.system.system2d` for how the Newton systems are
solved with ``C_f`` alone.

Why zero padding to ``m x m``, ``m >= 2n - 1`` (the next FFT-friendly length, about ``2n``): the
discrete free-space convolution over an ``n``-point axis involves offsets ``-(n-1) .. n-1``; a
circular convolution of length ``m`` holds them all without wrap-around, so the sphere never meets its periodic images ("DC-FFT", docs/physics.md §1.3).  The
kernel's transform is computed once; one application costs one ``rfft2`` and one ``irfft2`` of the
padded grid (done as separable transforms that skip the zero rows), ``O(n^2 log n)``.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft as sfft

from solver.units import FORCE_PER_P


def _phi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Phi(X, Y) = X asinh(Y/|X|) + Y asinh(X/|Y|), each term 0 where its prefactor is 0."""
    ax, ay = np.abs(x), np.abs(y)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(ax > 0, x * np.arcsinh(y / np.where(ax > 0, ax, 1.0)), 0.0)
        t2 = np.where(ay > 0, y * np.arcsinh(x / np.where(ay > 0, ay, 1.0)), 0.0)
    return t1 + t2


def love_square(x: np.ndarray, y: np.ndarray, a: float) -> np.ndarray:
    """Integral of ``1 / |(x, y) - x'|`` over the square ``[-a, a]^2`` (Love's formula, exact).

    Examples
    --------
    >>> round(float(love_square(np.array([100.0]), np.array([0.0]), 0.5)[0]) * 100.0, 4)  # far away: area / distance
    1.0
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    return _phi(x + a, y + a) - _phi(x + a, y - a) - _phi(x - a, y + a) + _phi(x - a, y - a)


def elastic_coefficient(mu: float) -> float:
    """8 mu^(3/2) / (3 pi): the normalized elastic coefficient of the gap equation (N1).

    Examples
    --------
    >>> round(elastic_coefficient(1.0), 6) == round(8.0 / (3.0 * math.pi), 6)
    True
    """
    return 8.0 * mu**1.5 / (3.0 * math.pi)


class FreeFFTOperator:
    """Force compliance ``C_f`` of the free half-space on an ``n x n`` grid of cells of side ``h``.

    Parameters
    ----------
    n : int
        Cells per side.
    h : float
        Cell side (units sqrt(R eps)).
    mu : float
        Tabor parameter (sets the elastic coefficient).
    workers : int
        Threads of ``scipy.fft`` (default 1: the solver runs one process per core).
    pad : int, optional
        Circular length of the padded grid (``>= 2n - 1``); default the next fast length.

    Attributes
    ----------
    x : ndarray
        Cell-centre coordinates along either axis, symmetric about 0 (the sphere axis).
    area : float
        Cell area ``h^2``.
    """

    def __init__(self, n: int, h: float, mu: float, workers: int = 1, pad: int | None = None):
        if int(n) < 2:
            raise ValueError(f"grid_n = {n!r} must be an integer >= 2")
        if not (h > 0 and math.isfinite(h)):
            raise ValueError(f"grid_h = {h!r} must be finite and > 0")
        self.n = int(n)
        self.h = float(h)
        self.mu = float(mu)
        self.workers = int(workers)
        self.coef = elastic_coefficient(mu)
        self.area = self.h**2
        self.x = (np.arange(self.n) - 0.5 * (self.n - 1)) * self.h
        # Offsets -(n-1) .. n-1 need a circular length >= 2n - 1; the next 5-smooth length keeps
        # the FFT fast whatever n is (2n with a large prime factor is several times slower).
        m = sfft.next_fast_len(2 * self.n - 1, real=True) if pad is None else int(pad)
        if m < 2 * self.n - 1:
            raise ValueError(f"pad = {pad} must be >= 2 grid_n - 1 = {2 * self.n - 1}")
        k = np.arange(m)
        off = np.where(k < self.n, k, k - m) * self.h
        kern = love_square(off[:, None], off[None, :], 0.5 * self.h) * (self.coef / self.area)
        unused = (k >= self.n) & (k <= m - self.n)  # offsets no pair of cells has
        kern[unused, :] = 0.0
        kern[:, unused] = 0.0
        self._shape = (m, m)
        self.pad = m
        self.kernel = kern
        self.kernel_hat = sfft.rfft2(kern, workers=self.workers)

    #: cells of the grid each unknown stands for (:class:`~solver.substrate.mirror2d.MirrorFFTOperator`: 4)
    multiplicity = 1

    @property
    def size(self) -> int:
        """Number of cells ``n^2`` (the unknowns)."""
        return self.n * self.n

    @property
    def self_compliance(self) -> float:
        """``C_f`` of a cell on itself."""
        return float(self.kernel[0, 0])

    def reduce(self, field: np.ndarray) -> np.ndarray:
        """A field on the ``n x n`` grid as the operator's unknowns (flat; here the whole grid)."""
        return np.ascontiguousarray(np.asarray(field, float).ravel())

    def unfold(self, a: np.ndarray) -> np.ndarray:
        """The unknowns ``a`` as a flat field on the whole ``n x n`` grid (here ``a`` itself)."""
        return np.asarray(a, float).ravel()

    def block(self, cells: np.ndarray) -> np.ndarray:
        """The dense block ``C_f[cells, cells]`` (flat cell indices), a new array."""
        ix, iy = np.divmod(np.asarray(cells), self.n)
        m = self.pad
        return self.kernel[(ix[:, None] - ix[None, :]) % m, (iy[:, None] - iy[None, :]) % m]

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates ``(X, Y)`` as ``n x n`` arrays (``X`` varies along axis 0)."""
        return np.meshgrid(self.x, self.x, indexing="ij")

    def apply(self, q: np.ndarray) -> np.ndarray:
        """``u = C_f q`` for nodal forces ``q`` (flat of length ``n^2`` or ``n x n``; same shape out)."""
        q = np.asarray(q, float)
        n, m, wk = self.n, self.pad, self.workers
        # Separable transforms that skip the zero padding: the row transforms of the forward
        # pass see only the n non-zero rows, and the inverse needs only the n rows it returns;
        # same result as rfft2/irfft2 of the padded grid with ~3/4 of the work.
        spec = sfft.rfft(q.reshape(n, n), n=m, axis=1, workers=wk)
        spec = sfft.fft(spec, n=m, axis=0, workers=wk, overwrite_x=True)
        spec *= self.kernel_hat
        rows = sfft.ifft(spec, axis=0, workers=wk, overwrite_x=True)[:n]
        out = sfft.irfft(rows, n=m, axis=1, workers=wk)[:, :n]
        return np.ascontiguousarray(out).reshape(q.shape)

    def displacement(self, pressure: np.ndarray) -> np.ndarray:
        """``u`` of a cell-wise pressure ``P`` (``C P = C_f (h^2 P)``)."""
        return self.apply(np.asarray(pressure, float) * self.area)

    def influence(self, pressure: np.ndarray) -> np.ndarray:
        """The bare Boussinesq integral ``sum_j I(x_i - x_j) P_j`` (no elastic coefficient)."""
        return self.displacement(pressure) / self.coef

    def dense(self) -> np.ndarray:
        """The ``n^2 x n^2`` matrix of ``C_f`` by direct summation of the kernel (small grids only)."""
        if self.size > 4096:
            raise ValueError(f"dense(): grid_n = {self.n} is too large (n^2 <= 4096 allowed)")
        i = np.arange(self.n)
        di = (i[:, None] - i[None, :]) % self._shape[0]
        # C[(a, b), (c, d)] = kernel[(a - c) mod m, (b - d) mod m]
        c = self.kernel[di[:, None, :, None], di[None, :, None, :]]
        return c.reshape(self.size, self.size)

    def force(self, pressure: np.ndarray) -> float:
        """Normalized load F = -(8 / 9 pi) sum_cells P h^2 (compressive positive), grid part only."""
        return FORCE_PER_P * self.area * float(np.sum(pressure))
