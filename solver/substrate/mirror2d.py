"""The half-space's force compliance on fields mirror-symmetric in X and Y: a quarter of the grid.

Units contract: those of :mod:`solver.substrate.fft2d` (``X`` in sqrt(R eps), ``u`` in eps, nodal
forces ``q = h^2 P``).

A centred sphere on concentric or straight ripples is a scene symmetric under ``X -> -X`` and
``Y -> -Y``; its equilibria along the path are too, and ``C_f`` maps symmetric fields to
symmetric fields.  On an even ``n x n`` grid (cell centres at ``+-(k + 1/2) h``) a symmetric field
is fixed by its ``c x c`` quarter ``X, Y > 0`` (``c = n / 2``), each of whose cells stands for
four, and ``C_f`` restricted to such fields is

    (C q)_(a, b) = sum_(a', b') [K(a - a', b - b') + K(a + a' + 1, b - b') + K(a - a', b + b' + 1)
                                 + K(a + a' + 1, b + b' + 1)] q_(a', b'),

``K`` the cell kernel of :class:`~solver.substrate.fft2d.FreeFFTOperator`.  The four mirror
images of a half-sample-symmetric field are a half-sample-symmetric extension of period ``2N``
(``N >= n``: no offset ``|k| <= n - 1`` wraps), whose circular convolution with the even kernel
is diagonal in the DCT-II: ``u = IDCT-II(K_hat . DCT-II(q))``, ``K_hat`` the real DFT of the
kernel on the ``2N`` period (its first ``N x N`` modes).  An ``N x N`` DCT pair costs half an
``rfft2``/``irfft2`` pair of the ``2N``-padded grid (``python benchmarks/bench_2d.py``), on a
quarter of the unknowns.

Stability needs no other symmetry class: the Hessian ``S + W`` is a Z-matrix (see
:meth:`solver.system.system2d.System2D.certified`), its lowest mode is its positive Perron vector,
which the mirrors map to itself, so a symmetric certificate proves the whole grid stable.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import scipy.fft as sfft
import scipy.fftpack as fftpack

from solver.substrate.fft2d import FreeFFTOperator, _pair, love_square

__all__ = ["MirrorFFTOperator", "is_mirror_symmetric"]

#: From this DCT length on, :meth:`MirrorFFTOperator.apply` transforms only the quarter's rows
#: (four 1D passes instead of two 2D ones): 19% faster at N = 216, 13% at 160, even at 100,
#: slower below (the calls' overhead), measured on the 2-core AMD EPYC.
PRUNE_FROM = 100


class MirrorFFTOperator:
    """``C_f`` on the quarter ``X, Y > 0`` of an even ``nx x ny`` grid, for mirror-symmetric fields.

    Same interface as :class:`~solver.substrate.fft2d.FreeFFTOperator` (``apply``, ``size``,
    ``coordinates``, ``reduce``/``unfold``, ``block``), with ``multiplicity`` 4: sums over the grid
    are four times those over the unknowns.

    Parameters
    ----------
    n : int or (int, int)
        Cells along X and Y of the whole grid (each even, >= 2).
    h, mu, workers
        As :class:`~solver.substrate.fft2d.FreeFFTOperator`.

    Examples
    --------
    >>> import numpy as np
    >>> from solver.substrate.fft2d import FreeFFTOperator
    >>> full, quarter = FreeFFTOperator(8, 0.3, 1.0), MirrorFFTOperator(8, 0.3, 1.0)
    >>> q = quarter.unfold(np.arange(16.0))  # a symmetric field on the 8 x 8 grid
    >>> bool(np.allclose(quarter.unfold(quarter.apply(quarter.reduce(q))), full.apply(q)))
    True
    """

    multiplicity = 4

    def __init__(self, n, h, mu: float, workers: int = 1):
        nx, ny = _pair(n, "grid_n")
        if any(int(k) != k or int(k) < 2 or int(k) % 2 for k in (nx, ny)):
            raise ValueError(
                f"grid_n = {n!r} must be an even integer >= 2 for the mirror-symmetric quarter"
            )
        self.full = FreeFFTOperator((int(nx), int(ny)), h, mu, workers)
        full = self.full
        self.nx, self.ny, self.hx, self.hy = full.nx, full.ny, full.hx, full.hy
        self.shape, self.spacing, self.mu, self.workers = full.shape, full.spacing, full.mu, workers
        self.area, self.x, self.y, self.coef = full.area, full.x, full.y, full.coef
        self.cx, self.cy = self.nx // 2, self.ny // 2
        # per axis the period 2N, N >= n (5-smooth: 216 for n = 202 runs 15% faster than 210)
        offs, self._n_dct = [], []
        for k_n, step in zip(self.shape, self.spacing, strict=True):
            big = 2 * sfft.next_fast_len(k_n, real=True)
            k = np.arange(big)
            off = np.where(k <= big // 2, k, k - big)
            offs.append((off * step, np.abs(off) > k_n - 1))  # offsets no pair of cells has
            self._n_dct.append(big // 2)
        (ox, far_x), (oy, far_y) = offs
        kern = love_square(ox[:, None], oy[None, :], 0.5 * self.hx, 0.5 * self.hy)
        kern *= self.coef / self.area
        kern[far_x, :] = 0.0
        kern[:, far_y] = 0.0
        ndx, ndy = self._n_dct
        self.kernel_hat = np.ascontiguousarray(sfft.rfft2(kern, workers=workers).real[:ndx, :ndy])
        self._buf = np.zeros((ndx, ndy))
        # The transforms, chosen once.  One worker: scipy.fftpack's DCTs, the same pocketfft
        # kernels without scipy.fft's dispatch (7 us a call: 16% of an application at n = 54);
        # its inverse DCT is unnormalized, so the kernel it multiplies carries the 1 / (4 N_x N_y).
        if workers == 1:
            self._dct, self._idct = fftpack.dct, fftpack.idct
            self._dctn, self._idctn = fftpack.dctn, fftpack.idctn
            self._hat = self.kernel_hat / (4.0 * ndx * ndy)
        else:
            self._dct, self._idct = (
                partial(sfft.dct, workers=workers),
                partial(sfft.idct, workers=workers),
            )
            self._dctn, self._idctn = (
                partial(sfft.dctn, workers=workers),
                partial(sfft.idctn, workers=workers),
            )
            self._hat = self.kernel_hat

    @property
    def square(self) -> bool:
        """Whether the whole grid is square with square cells."""
        return self.full.square

    @property
    def n(self) -> int:
        """Cells per side of the whole grid (square grids)."""
        return self.full.n

    @property
    def h(self) -> float:
        """Cell side (square cells)."""
        return self.full.h

    @property
    def size(self) -> int:
        """Number of unknowns ``(nx / 2) (ny / 2)``."""
        return self.cx * self.cy

    @property
    def self_compliance(self) -> float:
        """``C_f`` of a grid cell on itself (the quarter's diagonal adds the mirror images)."""
        return self.full.self_compliance

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates ``(X, Y)`` of the whole grid (``nx x ny``, ``X`` along axis 0)."""
        return self.full.coordinates()

    def reduce(self, field: np.ndarray) -> np.ndarray:
        """The quarter ``X, Y > 0`` of a field on the ``nx x ny`` grid (flat, ``cx cy``)."""
        g = np.asarray(field, float).reshape(self.nx, self.ny)
        return np.ascontiguousarray(g[self.cx :, self.cy :]).ravel()

    def unfold(self, a: np.ndarray) -> np.ndarray:
        """The symmetric field on the whole grid (flat, ``nx ny``) whose quarter is ``a``."""
        q = np.asarray(a, float).reshape(self.cx, self.cy)
        top = np.concatenate([q[::-1, ::-1], q[::-1, :]], axis=1)
        bottom = np.concatenate([q[:, ::-1], q], axis=1)
        return np.concatenate([top, bottom], axis=0).ravel()

    def apply(self, q: np.ndarray) -> np.ndarray:
        """``u = C q`` on the quarter (flat ``cx cy`` or ``cx x cy``; same shape out): one DCT pair."""
        q = np.asarray(q, float)
        cx, cy = self.cx, self.cy
        ndx, ndy = self._n_dct
        if max(ndx, ndy) >= PRUNE_FROM:
            # the rows beyond the quarter are zero on the way in and not wanted on the way out
            spec = self._dct(q.reshape(cx, cy), type=2, n=ndy, axis=1)
            spec = self._dct(spec, type=2, n=ndx, axis=0, overwrite_x=True)
            spec *= self._hat
            rows = self._idct(spec, type=2, axis=0, overwrite_x=True)[:cx]
            out = self._idct(rows, type=2, axis=1)[:, :cy]
        else:
            buf = self._buf
            buf[:cx, :cy] = q.reshape(cx, cy)
            spec = self._dctn(buf, type=2)
            spec *= self._hat
            out = self._idctn(spec, type=2, overwrite_x=True)[:cx, :cy]
        return np.ascontiguousarray(out).reshape(q.shape)

    @property
    def lattice(self) -> tuple[int, int]:
        """The unknowns' lattice, the quarter's ``(nx / 2, ny / 2)`` (:mod:`solver.substrate.blocks2d`)."""
        return (self.cx, self.cy)

    def coarse_block(self, blocks: np.ndarray, bx: int, by: int) -> np.ndarray:
        """``Z^T C Z`` of the quarter's operator on ``blocks`` of ``bx x by`` quarter cells:
        each entry the coarse kernel summed over a block's four mirror images (a whole block's
        mirror image is a whole block of the mirrored lattice: block ``A`` -> ``-A - 1``).

        Examples
        --------
        >>> op = MirrorFFTOperator((12, 8), (0.1, 0.3), 1.0)
        >>> z = np.zeros((24, 2)); z[[0, 1, 4, 5], 0] = 1.0; z[[18, 19, 22, 23], 1] = 1.0
        >>> bool(np.allclose(op.coarse_block(np.array([0, 5]), 2, 2), z.T @ op.dense() @ z))
        True
        """
        kx, ky = self.cx // bx, self.cy // by
        kc = self.full._coarse(bx, by, (2 * kx - 1, 2 * ky - 1))
        a, b = np.divmod(np.asarray(blocks), ky)
        mx, my = kc.shape
        dx = ((a[:, None] - a[None, :]) % mx, (a[:, None] + a[None, :] + 1) % mx)
        dy = ((b[:, None] - b[None, :]) % my, (b[:, None] + b[None, :] + 1) % my)
        return sum(kc[ix, iy] for ix in dx for iy in dy)

    def block(self, cells: np.ndarray) -> np.ndarray:
        """The dense block of the quarter's operator on ``cells`` (flat quarter indices): each
        entry the sum of the kernel over a cell's four mirror images, gathered from the whole
        grid's :meth:`~solver.substrate.fft2d.FreeFFTOperator.offset_table` (a mirrored offset
        ``a_i + a_j + 1`` is at most ``nx - 1``)."""
        a, b = np.divmod(np.asarray(cells, dtype=np.intp), self.cy)
        table, ny = self.full.offset_table(), self.ny
        xm = np.abs(a[:, None] - a[None, :]) * ny
        xp = (a[:, None] + a[None, :] + 1) * ny
        ym = np.abs(b[:, None] - b[None, :])
        yp = b[:, None] + b[None, :] + 1
        out = table[xm + ym]
        out += table[xm + yp]
        out += table[xp + ym]
        out += table[xp + yp]
        return out

    def dense(self) -> np.ndarray:
        """The ``size x size`` matrix of the quarter's operator (small grids only)."""
        if self.size > 4096:
            raise ValueError(
                f"dense(): a quarter of {self.cx} x {self.cy} cells is too large (4096 allowed)"
            )
        return self.block(np.arange(self.size))


def is_mirror_symmetric(field: np.ndarray, rtol: float = 1e-12) -> bool:
    """Whether an ``n x n`` field is symmetric under ``X -> -X`` and ``Y -> -Y`` (to ``rtol`` of
    its largest value)."""
    g = np.asarray(field, float)
    tol = rtol * max(float(np.max(np.abs(g))), math.ulp(1.0))
    return bool(np.max(np.abs(g - g[::-1, :])) <= tol and np.max(np.abs(g - g[:, ::-1])) <= tol)
