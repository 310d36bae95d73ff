"""The Lennard-Jones 9-3 law's compiled pass over a gap array (for the numba kernels and systems).

Units contract: those of :mod:`solver.interaction` (gap ``H`` in eps, traction ``P`` in
8 w / (3 eps), energy per area ``Psi`` in 8 w / 3).  The law itself, its constants and the lengths
that follow from it are :class:`solver.interaction.LennardJones`; this module only holds the loop
that numba compiles (kept apart so that importing the law does not import numba).
"""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True, fastmath=False)
def lj_all(h, p, dp, psi):
    """Fill ``p``, ``dp`` and ``psi`` with P(H), P'(H) and Psi(H) in one pass over ``h``.

    Examples
    --------
    >>> import numpy as np
    >>> h = np.array([1.0, 2.0]); p, dp, psi = (np.empty(2) for _ in range(3))
    >>> lj_all(h, p, dp, psi); float(p[0]), float(psi[0])
    (0.0, -0.375)
    """
    for i in range(h.shape[0]):
        r = 1.0 / h[i]
        r2 = r * r
        r3 = r2 * r
        r8 = r2 * r2 * r2 * r2
        r9 = r8 * r
        p[i] = r3 - r9
        dp[i] = -3.0 * r3 * r + 9.0 * r9 * r
        psi[i] = -0.5 * r2 + 0.125 * r8
