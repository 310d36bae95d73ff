"""What the path follower may call on a system, declared once (both systems implement it).

Units contract: gap-equation units (``D``, ``H`` and displacements in eps, ``P`` in 8 w / (3 eps),
energies in (8 w / 3) R eps); forces ``F`` in 3 pi R w.  The unknown ``x`` is the system's own
(the displacement on the radial mesh, the elastic nodal forces on the 2D grid); ``displacement``
maps it to the surface displacement, in which branch and jump tests compare states.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class SystemState(Protocol):
    """A converged, certified stable equilibrium at approach ``d``."""

    d: float
    x: np.ndarray
    u: np.ndarray
    h: np.ndarray
    p: np.ndarray
    force: float
    energy: float
    dp: np.ndarray
    iterations: int
    residual: float
    #: the Hessian factor that preconditions the next steps, or None (2D grid, dense baseline)
    chol: Any


@runtime_checkable
class System(Protocol):
    """Substrate + interaction + undeformed gap at fixed approach ``D``: the energy, its
    stationary points and their stability (:class:`solver.path.follower.PathFollower` drives it)."""

    #: number of unknowns
    n: int

    def newton(
        self,
        x0: np.ndarray,
        d: float,
        tol: float,
        max_iter: int,
        chol: Any = None,
        bounds: list[tuple[np.ndarray, float]] | None = None,
    ) -> SystemState:
        """Newton from ``x0`` to a stable equilibrium at ``d``; raises
        :class:`solver.status.NotConverged` (with its code) otherwise.  ``bounds``, pairs
        ``(u_ref, limit)``: a system may give up early (code ``off_branch``) once its iteration
        is bound to end farther than ``limit`` (max norm, eps) from a displacement ``u_ref``
        (the caller refuses such a state anyway)."""
        ...

    def tangent(self, s: SystemState) -> np.ndarray:
        """dx/dD along the branch through ``s``."""
        ...

    def predict(
        self, s: SystemState, t: np.ndarray, step: float, history: list
    ) -> np.ndarray | None:
        """The unknown predicted ``step`` ahead (a predictor of the system's own), or None where
        the tangent predicts."""
        ...

    def minimize(self, x0: np.ndarray, d: float, tol: float, max_iter: int) -> SystemState:
        """Descend the energy from ``x0`` at fixed ``d`` to a stable state (what a jump does)."""
        ...

    def energy(self, x: np.ndarray, d: float) -> float:
        """Total energy at the unknown ``x`` (inf where a gap is closed)."""
        ...

    def displacement(self, x: np.ndarray) -> np.ndarray:
        """Surface displacement of the unknown ``x`` (linear)."""
        ...

    def contact_measures(self, h: np.ndarray) -> tuple[float, float]:
        """Contact radius (rho units) and contact fraction of the gap ``h``."""
        ...

    def pressure_snapshot(self, p: np.ndarray) -> dict:
        """What a pressure record holds (coordinates and the pressure)."""
        ...
