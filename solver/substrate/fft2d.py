"""Non-periodic (free) elastic half-space on an ``nx x ny`` grid of rectangular cells, applied by FFT.

Units contract
--------------
Lateral coordinates ``X = x / sqrt(R eps)``, cell sides ``hx`` (along ``X``, axis 0) and ``hy``
in the same unit (square cells: ``hx = hy = h``); displacement ``u`` in ``eps`` (toward the
sphere); pressure ``P = p / (8 w / 3 eps)`` (attraction positive); nodal force ``q = hx hy P``
(pressure times cell area, X units).  Then (docs/physics.md §1.2-1.3)

    u_i = (8 mu^(3/2) / (3 pi)) sum_j I(x_i - x_j) P_j,
    I(x, y) = Phi(x+a, y+b) - Phi(x+a, y-b) - Phi(x-a, y+b) + Phi(x-a, y-b),   a, b = hx/2, hy/2,
    Phi(X, Y) = X asinh(Y/|X|) + Y asinh(X/|Y|)

(Love's formula for uniform pressure on a rectangle; a square's self-influence ``8 a asinh(1)``).
Rectangular cells serve straight ripples, which vary along ``X`` only: the ripple's wavelength
asks for fine cells across the crests, the contact and its cohesive zone for no more than their
own resolution along them (:mod:`solver.grid2d`).  The operator
``C_f = coef I / (hx hy)`` (``u = C_f q``) is the force compliance: a convolution with an even kernel,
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

from solver.substrate.blocks2d import coarse_kernel
from solver.units import FORCE_PER_P


def _phi(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Phi(X, Y) = X asinh(Y/|X|) + Y asinh(X/|Y|), each term 0 where its prefactor is 0."""
    ax, ay = np.abs(x), np.abs(y)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(ax > 0, x * np.arcsinh(y / np.where(ax > 0, ax, 1.0)), 0.0)
        t2 = np.where(ay > 0, y * np.arcsinh(x / np.where(ay > 0, ay, 1.0)), 0.0)
    return t1 + t2


def love_square(x: np.ndarray, y: np.ndarray, a: float, b: float | None = None) -> np.ndarray:
    """Integral of ``1 / |(x, y) - x'|`` over the rectangle ``[-a, a] x [-b, b]`` (Love's
    formula, exact; ``b = a``, the square, by default).

    Examples
    --------
    >>> round(float(love_square(np.array([100.0]), np.array([0.0]), 0.5)[0]) * 100.0, 4)  # far away: area / distance
    1.0
    >>> round(float(love_square(np.array([0.0]), np.array([100.0]), 0.5, 0.1)[0]) * 100.0 / 0.2, 4)
    1.0
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    b = a if b is None else b
    return _phi(x + a, y + b) - _phi(x + a, y - b) - _phi(x - a, y + b) + _phi(x - a, y - b)


def _pair(value, name: str) -> tuple:
    """``(value, value)`` for a scalar, the pair itself for a pair (a grid's two axes)."""
    if np.ndim(value) == 0:
        return value, value
    if len(value) != 2:
        raise ValueError(f"{name} = {value!r} must be a number or a pair (X, Y)")
    return tuple(value)


def elastic_coefficient(mu: float) -> float:
    """8 mu^(3/2) / (3 pi): the normalized elastic coefficient of the gap equation (N1).

    Examples
    --------
    >>> round(elastic_coefficient(1.0), 6) == round(8.0 / (3.0 * math.pi), 6)
    True
    """
    return 8.0 * mu**1.5 / (3.0 * math.pi)


class FreeFFTOperator:
    """Force compliance ``C_f`` of the free half-space on an ``nx x ny`` grid of ``hx x hy`` cells.

    Parameters
    ----------
    n : int or (int, int)
        Cells along X and Y (one number: a square grid).
    h : float or (float, float)
        Cell sides ``hx, hy`` (units sqrt(R eps); one number: square cells).
    mu : float
        Tabor parameter (sets the elastic coefficient).
    workers : int
        Threads of ``scipy.fft`` (default 1: the solver runs one process per core).
    pad : int, optional
        Circular length of the padded grid along both axes (``>= 2 max(nx, ny) - 1``); default
        each axis's next fast length.

    Attributes
    ----------
    x, y : ndarray
        Cell-centre coordinates along X (``nx``) and Y (``ny``), symmetric about 0 (the axis).
    area : float
        Cell area ``hx hy``.
    n, h : int, float
        Cells per side and cell side of a square grid of square cells (ValueError otherwise).

    Examples
    --------
    >>> op = FreeFFTOperator((8, 4), (0.1, 0.2), 1.0)
    >>> op.shape, op.size, round(op.area, 12)
    ((8, 4), 32, 0.02)
    """

    def __init__(self, n, h, mu: float, workers: int = 1, pad: int | None = None):
        nx, ny = _pair(n, "grid_n")
        hx, hy = _pair(h, "grid_h")
        for name, v in (("grid_n", nx), ("grid_n", ny)):
            if int(v) != v or int(v) < 2:
                raise ValueError(f"{name} = {v!r} must be an integer >= 2")
        for v in (hx, hy):
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"grid_h = {v!r} must be finite and > 0")
        self.nx, self.ny = int(nx), int(ny)
        self.hx, self.hy = float(hx), float(hy)
        self.shape = (self.nx, self.ny)
        self.spacing = (self.hx, self.hy)
        self.mu = float(mu)
        self.workers = int(workers)
        self.coef = elastic_coefficient(mu)
        self.area = self.hx * self.hy
        self.x = (np.arange(self.nx) - 0.5 * (self.nx - 1)) * self.hx
        self.y = (np.arange(self.ny) - 0.5 * (self.ny - 1)) * self.hy
        # Offsets -(n-1) .. n-1 need a circular length >= 2n - 1 per axis; the next 5-smooth
        # length keeps the FFT fast whatever n is (2n with a large prime factor is several
        # times slower).
        if pad is None:
            pads = tuple(sfft.next_fast_len(2 * k - 1, real=True) for k in self.shape)
        else:
            if int(pad) < 2 * max(self.shape) - 1:
                raise ValueError(f"pad = {pad} must be >= 2 grid_n - 1 = {2 * max(self.shape) - 1}")
            pads = (int(pad), int(pad))
        self.pads = pads
        offs = []
        for k_n, m, step in zip(self.shape, pads, self.spacing, strict=True):
            k = np.arange(m)
            offs.append((np.where(k < k_n, k, k - m) * step, (k >= k_n) & (k <= m - k_n)))
        (ox, unused_x), (oy, unused_y) = offs
        kern = love_square(ox[:, None], oy[None, :], 0.5 * self.hx, 0.5 * self.hy)
        kern *= self.coef / self.area
        kern[unused_x, :] = 0.0  # offsets no pair of cells has
        kern[:, unused_y] = 0.0
        self.kernel = kern
        self.kernel_hat = sfft.rfft2(kern, workers=self.workers)

    #: cells of the grid each unknown stands for (:class:`~solver.substrate.mirror2d.MirrorFFTOperator`: 4)
    multiplicity = 1

    @property
    def square(self) -> bool:
        """Whether the grid is square with square cells (``n``, ``h`` and ``pad`` then exist)."""
        return self.nx == self.ny and self.hx == self.hy

    def _square(self, name: str):
        if not self.square:
            raise ValueError(
                f"{name} is defined for a square grid of square cells; this one is "
                f"{self.nx} x {self.ny} cells of {self.hx:.4g} x {self.hy:.4g}: use "
                "shape / spacing"
            )

    @property
    def n(self) -> int:
        """Cells per side (square grids)."""
        self._square("n")
        return self.nx

    @property
    def h(self) -> float:
        """Cell side (square cells)."""
        self._square("h")
        return self.hx

    @property
    def pad(self) -> int:
        """Circular length of the padded grid (square grids)."""
        self._square("pad")
        return self.pads[0]

    @property
    def size(self) -> int:
        """Number of cells ``nx ny`` (the unknowns)."""
        return self.nx * self.ny

    @property
    def self_compliance(self) -> float:
        """``C_f`` of a cell on itself."""
        return float(self.kernel[0, 0])

    def reduce(self, field: np.ndarray) -> np.ndarray:
        """A field on the ``nx x ny`` grid as the operator's unknowns (flat; here the whole grid)."""
        return np.ascontiguousarray(np.asarray(field, float).ravel())

    def unfold(self, a: np.ndarray) -> np.ndarray:
        """The unknowns ``a`` as a flat field on the whole ``nx x ny`` grid (here ``a`` itself)."""
        return np.asarray(a, float).ravel()

    def offset_table(self) -> np.ndarray:
        """The kernel at the offsets ``(i, j) >= 0`` of two cells, flat (``i ny + j``): ``C_f`` is
        even in the offset (Love's formula), so these serve every pair (formed once)."""
        table = self.__dict__.get("_offset_table")
        if table is None:
            table = np.ascontiguousarray(self.kernel[: self.nx, : self.ny]).ravel()
            self.__dict__["_offset_table"] = table
        return table

    def block(self, cells: np.ndarray) -> np.ndarray:
        """The dense block ``C_f[cells, cells]`` (flat cell indices), a new array: one gather
        from :meth:`offset_table` by the pairs' absolute offsets (the contact preconditioner's
        build; 2-2.4x faster than indexing the padded kernel by wrapped offsets at 500-1500
        cells, the same entries to 1e-15 of the largest: the kernel at a negative offset is
        Love's formula evaluated there)."""
        ix, iy = np.divmod(np.asarray(cells, dtype=np.intp), self.ny)
        dx = np.abs(ix[:, None] - ix[None, :])
        dx *= self.ny
        dx += np.abs(iy[:, None] - iy[None, :])
        return self.offset_table()[dx]

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates ``(X, Y)`` as ``nx x ny`` arrays (``X`` varies along axis 0)."""
        return np.meshgrid(self.x, self.y, indexing="ij")

    @property
    def lattice(self) -> tuple[int, int]:
        """The unknowns' lattice (here the whole grid's ``(nx, ny)``: :mod:`solver.substrate.blocks2d`)."""
        return self.shape

    def coarse_block(self, blocks: np.ndarray, bx: int, by: int) -> np.ndarray:
        """``Z^T C_f Z`` on ``blocks`` of ``bx x by`` cells (flat block indices,
        :mod:`solver.substrate.blocks2d`), a new array.

        Examples
        --------
        >>> op = FreeFFTOperator((6, 4), (0.1, 0.3), 1.0)
        >>> z = np.zeros((24, 2)); z[[0, 1, 4, 5], 0] = 1.0; z[[18, 19, 22, 23], 1] = 1.0
        >>> bool(np.allclose(op.coarse_block(np.array([0, 5]), 2, 2), z.T @ op.dense() @ z))
        True
        """
        kx, ky = self.nx // bx, self.ny // by
        kc = self._coarse(bx, by, (kx - 1, ky - 1))
        a, b = np.divmod(np.asarray(blocks), ky)
        mx, my = kc.shape
        return kc[(a[:, None] - a[None, :]) % mx, (b[:, None] - b[None, :]) % my]

    def _coarse(self, bx: int, by: int, reach: tuple[int, int]) -> np.ndarray:
        """The coarse kernel of ``bx x by`` blocks (cached: one per block shape and reach)."""
        cache = self.__dict__.setdefault("_coarse_cache", {})
        key = (bx, by, reach)
        if key not in cache:
            cache[key] = coarse_kernel(self.kernel, bx, by, reach)
        return cache[key]

    def apply(self, q: np.ndarray) -> np.ndarray:
        """``u = C_f q`` for nodal forces ``q`` (flat of length ``nx ny`` or ``nx x ny``; same shape out)."""
        q = np.asarray(q, float)
        (nx, ny), (mx, my), wk = self.shape, self.pads, self.workers
        # Separable transforms that skip the zero padding: the row transforms of the forward
        # pass see only the nx non-zero rows, and the inverse needs only the nx rows it returns;
        # same result as rfft2/irfft2 of the padded grid with ~3/4 of the work.
        spec = sfft.rfft(q.reshape(nx, ny), n=my, axis=1, workers=wk)
        spec = sfft.fft(spec, n=mx, axis=0, workers=wk, overwrite_x=True)
        spec *= self.kernel_hat
        rows = sfft.ifft(spec, axis=0, workers=wk, overwrite_x=True)[:nx]
        out = sfft.irfft(rows, n=my, axis=1, workers=wk)[:, :ny]
        return np.ascontiguousarray(out).reshape(q.shape)

    def displacement(self, pressure: np.ndarray) -> np.ndarray:
        """``u`` of a cell-wise pressure ``P`` (``C P = C_f (hx hy P)``)."""
        return self.apply(np.asarray(pressure, float) * self.area)

    def influence(self, pressure: np.ndarray) -> np.ndarray:
        """The bare Boussinesq integral ``sum_j I(x_i - x_j) P_j`` (no elastic coefficient)."""
        return self.displacement(pressure) / self.coef

    def dense(self) -> np.ndarray:
        """The ``nx ny x nx ny`` matrix of ``C_f`` by direct summation of the kernel (small grids only)."""
        if self.size > 4096:
            raise ValueError(
                f"dense(): a grid of {self.nx} x {self.ny} is too large (4096 cells allowed)"
            )
        return self.block(np.arange(self.size))

    def force(self, pressure: np.ndarray) -> float:
        """Normalized load F = -(8 / 9 pi) sum_cells P hx hy (compressive positive), grid part only."""
        return FORCE_PER_P * self.area * float(np.sum(pressure))
