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

from solver.substrate.fft2d import FreeFFTOperator, love_square

__all__ = ["MirrorFFTOperator", "is_mirror_symmetric"]

#: From this DCT length on, :meth:`MirrorFFTOperator.apply` transforms only the quarter's rows
#: (four 1D passes instead of two 2D ones): 19% faster at N = 216, 13% at 160, even at 100,
#: slower below (the calls' overhead), measured on the 2-core AMD EPYC.
PRUNE_FROM = 100


class MirrorFFTOperator:
    """``C_f`` on the quarter ``X, Y > 0`` of an even ``n x n`` grid, for mirror-symmetric fields.

    Same interface as :class:`~solver.substrate.fft2d.FreeFFTOperator` (``apply``, ``size``,
    ``coordinates``, ``reduce``/``unfold``, ``block``), with ``multiplicity`` 4: sums over the grid
    are four times those over the unknowns.

    Parameters
    ----------
    n : int
        Cells per side of the whole grid (even, >= 2).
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

    def __init__(self, n: int, h: float, mu: float, workers: int = 1):
        if int(n) < 2 or int(n) % 2:
            raise ValueError(
                f"grid_n = {n!r} must be an even integer >= 2 for the mirror-symmetric quarter"
            )
        self.full = FreeFFTOperator(int(n), h, mu, workers)
        self.n, self.h, self.mu, self.workers = self.full.n, self.full.h, self.full.mu, workers
        self.area, self.x, self.coef = self.full.area, self.full.x, self.full.coef
        self.c = self.n // 2
        # the period 2N, N >= n (5-smooth: 216 for n = 202 runs 15% faster than 210)
        big = 2 * sfft.next_fast_len(self.n, real=True)
        k = np.arange(big)
        off = np.where(k <= big // 2, k, k - big)
        kern = love_square(off[:, None] * self.h, off[None, :] * self.h, 0.5 * self.h)
        kern *= self.coef / self.area
        far = np.abs(off) > self.n - 1  # offsets no pair of cells has
        kern[far, :] = 0.0
        kern[:, far] = 0.0
        self._n_dct = big // 2
        self.kernel_hat = np.ascontiguousarray(
            sfft.rfft2(kern, workers=workers).real[: self._n_dct, : self._n_dct]
        )
        self._buf = np.zeros((self._n_dct, self._n_dct))
        # The transforms, chosen once.  One worker: scipy.fftpack's DCTs, the same pocketfft
        # kernels without scipy.fft's dispatch (7 us a call: 16% of an application at n = 54);
        # its inverse DCT is unnormalized, so the kernel it multiplies carries the 1 / (2N)^2.
        if workers == 1:
            self._dct, self._idct = fftpack.dct, fftpack.idct
            self._dctn, self._idctn = fftpack.dctn, fftpack.idctn
            self._hat = self.kernel_hat / (2.0 * self._n_dct) ** 2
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
    def size(self) -> int:
        """Number of unknowns ``(n / 2)^2``."""
        return self.c * self.c

    @property
    def self_compliance(self) -> float:
        """``C_f`` of a grid cell on itself (the quarter's diagonal adds the mirror images)."""
        return self.full.self_compliance

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates ``(X, Y)`` of the whole grid (``n x n``, ``X`` along axis 0)."""
        return self.full.coordinates()

    def reduce(self, field: np.ndarray) -> np.ndarray:
        """The quarter ``X, Y > 0`` of a field on the ``n x n`` grid (flat, ``c^2``)."""
        g = np.asarray(field, float).reshape(self.n, self.n)
        return np.ascontiguousarray(g[self.c :, self.c :]).ravel()

    def unfold(self, a: np.ndarray) -> np.ndarray:
        """The symmetric field on the whole grid (flat, ``n^2``) whose quarter is ``a``."""
        q = np.asarray(a, float).reshape(self.c, self.c)
        top = np.concatenate([q[::-1, ::-1], q[::-1, :]], axis=1)
        bottom = np.concatenate([q[:, ::-1], q], axis=1)
        return np.concatenate([top, bottom], axis=0).ravel()

    def apply(self, q: np.ndarray) -> np.ndarray:
        """``u = C q`` on the quarter (flat ``c^2`` or ``c x c``; same shape out): one DCT pair."""
        q = np.asarray(q, float)
        c, big = self.c, self._n_dct
        if big >= PRUNE_FROM:
            # the rows beyond the quarter are zero on the way in and not wanted on the way out
            spec = self._dct(q.reshape(c, c), type=2, n=big, axis=1)
            spec = self._dct(spec, type=2, n=big, axis=0, overwrite_x=True)
            spec *= self._hat
            rows = self._idct(spec, type=2, axis=0, overwrite_x=True)[:c]
            out = self._idct(rows, type=2, axis=1)[:, :c]
        else:
            buf = self._buf
            buf[:c, :c] = q.reshape(c, c)
            spec = self._dctn(buf, type=2)
            spec *= self._hat
            out = self._idctn(spec, type=2, overwrite_x=True)[:c, :c]
        return np.ascontiguousarray(out).reshape(q.shape)

    def block(self, cells: np.ndarray) -> np.ndarray:
        """The dense block of the quarter's operator on ``cells`` (flat quarter indices): each
        entry the sum of the kernel over a cell's four mirror images."""
        a, b = np.divmod(np.asarray(cells), self.c)
        m, kern = self.full.pad, self.full.kernel
        dx = ((a[:, None] - a[None, :]) % m, (a[:, None] + a[None, :] + 1) % m)
        dy = ((b[:, None] - b[None, :]) % m, (b[:, None] + b[None, :] + 1) % m)
        return sum(kern[ix, iy] for ix in dx for iy in dy)

    def dense(self) -> np.ndarray:
        """The ``c^2 x c^2`` matrix of the quarter's operator (small grids only)."""
        if self.size > 4096:
            raise ValueError(f"dense(): grid_n = {self.n} is too large ((n/2)^2 <= 4096 allowed)")
        return self.block(np.arange(self.size))


def is_mirror_symmetric(field: np.ndarray, rtol: float = 1e-12) -> bool:
    """Whether an ``n x n`` field is symmetric under ``X -> -X`` and ``Y -> -Y`` (to ``rtol`` of
    its largest value)."""
    g = np.asarray(field, float)
    tol = rtol * max(float(np.max(np.abs(g))), math.ulp(1.0))
    return bool(np.max(np.abs(g - g[::-1, :])) <= tol and np.max(np.abs(g - g[:, ::-1])) <= tol)
