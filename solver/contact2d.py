"""What a 2D contact is: its area, its extents across and along the ripples, its separate patches.

Units contract
--------------
In: a gap field ``H`` in eps on the 2D grid's ``nx x ny`` cells of sides ``cell = (hx, hy)``
(units sqrt(R eps); one number: square cells), ``X`` along axis 0
(:meth:`solver.substrate.fft2d.FreeFFTOperator.coordinates`).
Out (:class:`Contact2D`): area in ``c_r^2`` and extents in ``c_r`` when a ``c_r`` (in sqrt(R eps))
is given, as the record's contact radius (:mod:`solver.result`); in sqrt(R eps) units otherwise.

In contact
----------
A cell is in contact where its gap is at most the Lennard-Jones law's equilibrium spacing,
``H <= CONTACT_GAP = 1``: there ``P(H) = H^-3 - H^-9`` (:mod:`solver.interaction`) is zero or
compressive, the surfaces push each other apart.  The cohesive zone around it (``1 < H``, where
the surfaces still attract) is not contact: it is the force range, not the touching area.  This
is the radial solver's contact radius too (:func:`solver.system.axisym.contact_measures`), so a
concentric scene's area on the grid compares with ``pi C^2`` of the radial record.

Patches
-------
Separate contact patches are the connected components of the contact mask
(:func:`scipy.ndimage.label`) with 8-connectivity: cells touching at a corner belong to one patch.
A patch split only diagonally is a lattice artefact of the edge (the gap there is within a cell's
error of ``CONTACT_GAP``), while physically separate patches (one per ripple crest, the seed's
partial contact of A3/A4) are separated by a trough many cells wide (the grid has about 10 cells
per ripple wavelength, :mod:`solver.grid2d`).  Extents are those of the bounding box of all
contact cells (each cell counted whole): across the ripples along ``X`` (waviness ``U(X)`` varies
along ``X``, its crests run along ``Y``) and along them in ``Y``.

Examples
--------
>>> import numpy as np
>>> h = np.full((5, 5), 2.0); h[0, 0] = h[3:5, 3:5] = 0.9
>>> c = contact_metrics(h, cell=0.5)
>>> c.n_patches, c.area, c.extent_x, c.extent_y
(2, 1.25, 2.5, 2.5)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CONTACT_GAP", "Contact2D", "contact_mask", "contact_metrics"]

#: The gap (eps) at and below which a cell is in contact: the LJ traction's zero (see above).
CONTACT_GAP = 1.0
#: 8-connectivity for :func:`scipy.ndimage.label` (corner neighbours are one patch; see above).
_CONNECTIVITY = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class Contact2D:
    """One state's contact on the grid (units: see the module docstring)."""

    area: float
    extent_x: float
    extent_y: float
    n_patches: int


def contact_mask(h: np.ndarray) -> np.ndarray:
    """Cells in contact, ``H <= CONTACT_GAP`` (boolean array of ``h``'s shape).

    Examples
    --------
    >>> contact_mask(np.array([0.9, 1.0, 1.1])).tolist()
    [True, True, False]
    """
    return np.asarray(h) <= CONTACT_GAP


def contact_metrics(h: np.ndarray, cell, c_r: float | None = None) -> Contact2D:
    """Area, extents along X and Y, and number of separate patches of the contact ``H <= 1``.

    Parameters
    ----------
    h : ndarray
        Gap field in eps, ``nx x ny``, or flat of length ``n^2`` for a square grid (``X`` along
        axis 0).
    cell : float or (float, float)
        Cell sides ``(hx, hy)`` in sqrt(R eps) (> 0; one number: square cells).
    c_r : float, optional
        The JKR radius in sqrt(R eps): the lengths are then in ``c_r`` and the area in ``c_r^2``.

    Returns
    -------
    Contact2D
        Zeros when no cell is in contact.

    Raises
    ------
    ValueError
        ``h`` flat of a length that is not a square, not 2D, or ``cell`` / ``c_r`` not > 0.

    Examples
    --------
    >>> h = np.full((4, 4), 3.0); h[1:3, 0:4] = 0.5   # a band two cells wide along Y
    >>> contact_metrics(h, cell=1.0, c_r=2.0)
    Contact2D(area=2.0, extent_x=1.0, extent_y=2.0, n_patches=1)
    """
    from scipy import ndimage  # (only 2D runs pay for scipy.ndimage's import)

    cells = (cell, cell) if np.ndim(cell) == 0 else tuple(cell)
    if len(cells) != 2 or not all(math.isfinite(c) and c > 0.0 for c in cells):
        raise ValueError(f"cell = {cell!r} must be a cell side > 0 or two (units sqrt(R eps))")
    if c_r is not None and not (math.isfinite(c_r) and c_r > 0.0):
        raise ValueError(f"c_r = {c_r!r} must be > 0 (units sqrt(R eps))")
    m = contact_mask(h)
    if m.ndim == 1:
        n = math.isqrt(m.size)
        if n * n != m.size:
            raise ValueError(f"h: a flat gap field of {m.size} cells is not an n x n grid")
        m = m.reshape(n, n)
    if m.ndim != 2:
        raise ValueError(f"h: the gap field must be an nx x ny grid, got shape {m.shape}")
    scale = 1.0 if c_r is None else 1.0 / c_r
    if not m.any():
        return Contact2D(0.0, 0.0, 0.0, 0)
    _, n_patches = ndimage.label(m, structure=_CONNECTIVITY)
    ix = np.flatnonzero(m.any(axis=1))
    iy = np.flatnonzero(m.any(axis=0))
    lx, ly = cells[0] * scale, cells[1] * scale
    return Contact2D(
        area=float(np.count_nonzero(m)) * lx * ly,
        extent_x=float(ix[-1] - ix[0] + 1) * lx,
        extent_y=float(iy[-1] - iy[0] + 1) * ly,
        n_patches=int(n_patches),
    )
