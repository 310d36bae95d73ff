"""Blocks of grid cells: the coarse lattice a large contact's preconditioner works on.

Units contract: none of its own.  Fields are flat arrays on a 2D operator's unknowns, a lattice
of ``(lx, ly)`` cells (the whole grid's ``(nx, ny)``, or the mirror-symmetric quarter's); a block
is ``bx x by`` cells, block ``(A, B)`` the cells ``A bx .. A bx + bx - 1`` along X and
``B by .. B by + by - 1`` along Y.  Only whole blocks count (``A < lx // bx``): the cells of a
partial block at the lattice's far edge belong to none.

``Z`` is the cells-by-blocks indicator matrix of a set of blocks; :func:`block_sums` is ``Z^T y``
(on every block), :func:`spread` is ``Z v``, and the operators' ``coarse_block`` is
``Z^T C_f Z``, from :func:`coarse_kernel`: for blocks on a lattice the sum of the cell kernel
over the pairs of cells of two blocks depends on their offset only,

    K_c(DX, DY) = sum_(di, dj) (bx - |di|) (by - |dj|) K(DX bx + di, DY by + dj),

``|di| < bx``, ``|dj| < by`` (the number of cell pairs at each offset).

Examples
--------
>>> import numpy as np
>>> blocks = block_ids(np.array([0, 1, 4, 19]), (5, 4), 2, 2)  # cells 0, 1, 4 share block 0
>>> blocks.tolist()  # cell 19 (X index 4) lies in a partial block
[0, 0, 0, -1]
>>> block_sums(np.arange(20.0), (5, 4), 2, 2)[[0]].tolist()  # cells 0, 1, 4, 5
[10.0]
"""

from __future__ import annotations

import numpy as np

__all__ = ["block_ids", "block_sums", "coarse_kernel", "spread"]


def _blocks_per_side(lattice: tuple[int, int], bx: int, by: int) -> tuple[int, int]:
    return lattice[0] // bx, lattice[1] // by


def block_ids(cells: np.ndarray, lattice: tuple[int, int], bx: int, by: int) -> np.ndarray:
    """The flat block index ``A (ly // by) + B`` of each flat cell index (``-1``: no whole block)."""
    ix, iy = np.divmod(np.asarray(cells), lattice[1])
    kx, ky = _blocks_per_side(lattice, bx, by)
    a, b = ix // bx, iy // by
    return np.where((a < kx) & (b < ky), a * ky + b, -1)


def block_sums(y: np.ndarray, lattice: tuple[int, int], bx: int, by: int) -> np.ndarray:
    """``Z^T y`` on every whole block (flat, ``(lx // bx) (ly // by)``)."""
    kx, ky = _blocks_per_side(lattice, bx, by)
    g = np.asarray(y).reshape(lattice)[: kx * bx, : ky * by]
    return g.reshape(kx, bx, ky, by).sum(axis=(1, 3)).ravel()


def spread(v: np.ndarray, blocks: np.ndarray, lattice: tuple[int, int], bx: int, by: int):
    """``Z v``: each cell of block ``blocks[k]`` gets ``v[k]`` (flat on the lattice; other cells 0)."""
    kx, ky = _blocks_per_side(lattice, bx, by)
    coarse = np.zeros(kx * ky)
    coarse[blocks] = v
    out = np.zeros(lattice)
    out[: kx * bx, : ky * by] = np.repeat(np.repeat(coarse.reshape(kx, ky), bx, axis=0), by, axis=1)
    return out.ravel()


def coarse_kernel(kernel: np.ndarray, bx: int, by: int, reach: tuple[int, int]) -> np.ndarray:
    """``K_c(DX, DY)`` for ``|DX| <= reach[0]``, ``|DY| <= reach[1]`` from the cell ``kernel``
    (circular, indexed by offset modulo its shape, as the operators keep it); returned circular
    too, of shape ``(2 reach_x + 1, 2 reach_y + 1)``.  The fine offsets it reads,
    ``|DX bx + di| <= reach_x bx + bx - 1``, must lie within the kernel's meaningful range."""
    mx, my = kernel.shape
    dx = np.arange(-reach[0], reach[0] + 1)
    dy = np.arange(-reach[1], reach[1] + 1)
    kc = np.zeros((dx.size, dy.size))
    for di in range(-(bx - 1), bx):
        rows = kernel[(dx * bx + di) % mx]
        for dj in range(-(by - 1), by):
            kc += (bx - abs(di)) * (by - abs(dj)) * rows[:, (dy * by + dj) % my]
    out = np.empty_like(kc)
    out[np.ix_(dx % dx.size, dy % dy.size)] = kc
    return out
