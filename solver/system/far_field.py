"""The 2D grid's rigid far field: the sphere's interaction with the plane outside the grid square.

Units contract: gap-equation units (``rho`` in sqrt(R eps), ``D`` and gaps in eps); energies in
(8 w / 3) R eps, forces in 3 pi R w.  Outside the square the half-space is taken rigid (its
deflection there is ~1e-2 of the gap), so the far field depends on D only: it leaves the
equilibrium unchanged and keeps ``dPi/dD = (9 pi / 8) F`` (docs/physics.md §5.3).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from solver.interaction.kernel import lj_all
from solver.units import FORCE_PER_P

__all__ = ["FarField"]


class FarField:
    """Rigid far field: interaction of the sphere with the plane outside the grid square.

    Parameters
    ----------
    half_side : float
        Half the side of the grid square (units sqrt(R eps)).
    gap : callable
        Undeformed gap at D = 0 as a function of the distance rho from the axis.
    rho_out : float
        Outer radius of the quadrature; the load beyond it is ~(16/9) 2 / rho_out^4.
    """

    def __init__(
        self, half_side: float, gap: Callable[[np.ndarray], np.ndarray], rho_out: float = 60.0,
        n: int = 6000,
    ):  # fmt: skip
        s = float(half_side)
        # Arc length of the circle of radius rho outside the square [-s, s]^2: 8 rho acos(s/rho)
        # between s and s sqrt(2), the whole circle beyond.  The acos has a square-root onset at
        # rho = s, so the nodes are graded as s + (rho_out - s) t^2.
        t = (np.arange(n) + 0.5) / n
        dt = 1.0 / n
        rho = s + (rho_out - s) * t**2
        drho = 2.0 * (rho_out - s) * t * dt
        arc = np.where(
            rho < s * math.sqrt(2.0),
            8.0 * rho * np.arccos(np.clip(s / rho, -1.0, 1.0)),
            2.0 * math.pi * rho,
        )
        self.weights = arc * drho
        self.g = np.asarray(gap(rho), float)
        self.rho = rho
        self._cache: tuple[float, float, float] | None = None

    def _eval(self, d: float) -> tuple[float, float]:
        if self._cache is None or self._cache[0] != d:
            h = self.g - d
            p, dp, psi = np.empty_like(h), np.empty_like(h), np.empty_like(h)
            lj_all(h, p, dp, psi)
            self._cache = (d, float(self.weights @ psi), FORCE_PER_P * float(self.weights @ p))
        return self._cache[1], self._cache[2]

    def energy(self, d: float) -> float:
        """Interaction energy outside the square, units (8w/3) R eps."""
        return self._eval(d)[0]

    def force(self, d: float) -> float:
        """Load carried outside the square, units 3 pi R w."""
        return self._eval(d)[1]
