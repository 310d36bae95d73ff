"""The path's moving fine zone (:mod:`solver.path.adaptive_mesh`) for the equilibrium curve.

Units contract: gap-equation units (``rho`` in sqrt(R eps), ``u``, ``D``, ``H`` in eps, energies
in (8 w / 3) R eps).
"""

from __future__ import annotations

import math

import numpy as np

from solver.path.adaptive_mesh import refinement_set
from solver.path.tracer import MAX_CHORD, CurveState, corrector
from solver.status import MAX_ITER, NotConverged

__all__ = ["NECK_SHIFT", "MovingMesh"]

#: The moving mesh also refines where the gap is within this (eps) beyond the path's band.
NECK_SHIFT = 2.0


class MovingMesh:
    """The path's moving fine zone (:mod:`solver.path.adaptive_mesh`) for the curve: a mesh fine only
    around the contact edges, rebuilt around the state when the edge nears its boundary."""

    def __init__(self, plan, zone, make_system):
        self.plan, self.zone, self.make_system = plan, zone, make_system

    @staticmethod
    def refine(rho: np.ndarray, h: np.ndarray) -> list[tuple[float, float]]:
        """Where the mesh must be fine: the path's refinement set (1.05 < H < 3) and the same
        band NECK_SHIFT farther out in the gap, where the curve's unstable branch forms the neck
        before any gap is within the path's band (the path jumps over it)."""
        return refinement_set(rho, h) + refinement_set(rho, h - NECK_SHIFT)

    def fit(self, eq: CurveState) -> int:
        # (asked twice of an accepted state: once as the step's test, once for the rebuild)
        cached = getattr(eq, "fit_cache", None)
        if cached is not None and cached[0] is self.zone:
            return cached[1]
        fit = self.plan.fit(self.zone, self.refine(eq.sys.op.rho, eq.h))
        eq.fit_cache = (self.zone, fit)
        return fit

    def rebuild(self, eq: CurveState, tu: np.ndarray, td: float, tol: float):
        """The state of ``eq`` on a new mesh around it: the gap carried over, then corrected on
        the new mesh across the curve (the bordered system with the carried tangent: regular at
        folds too); with the energy offset old - new of the carried state (as solver.path.remesh
        does).  ``(state, tangent (tu, td), offset)``."""
        rho = eq.sys.op.rho
        edges, zone = self.plan.edges(self.refine(rho, eq.h))
        system = self.make_system(edges)
        rho2 = system.op.rho
        base = CurveState(system, system.g0 - eq.d - np.interp(rho2, rho, eq.h), eq.d)
        offset = eq.energy() - base.energy()
        base.factor()
        # the tangent carried as the gap's rate dH/ds = -tD - tu, unit length on the new mesh
        n2 = system.n
        tu2 = -td + np.interp(rho2, rho, td + tu)
        norm = math.sqrt(float(tu2 @ tu2) / n2 + td * td)
        tu2, td2 = tu2 / norm, td / norm
        new, _its, _nf = corrector(base, tu2, td2, 0.0, n2, tol)
        if new is None:
            # the carried state far from the new mesh's (an edge that the old mesh held on
            # coarse elements): Newton, a fresh factor at every iterate
            base.factor()
            new, _its, _nf = corrector(base, tu2, td2, 0.0, n2, tol, max_refresh=MAX_CHORD)
        if new is None:
            raise NotConverged(MAX_ITER, "no state on the new mesh")
        self.zone = zone
        return new, (tu2, td2), offset
