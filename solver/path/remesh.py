"""Moving the adaptive mesh with the contact edge during path following.

Units contract: gap-equation units (``D``, ``H``, ``u`` in eps; ``rho`` in sqrt(R eps)); energies in
(8 w / 3) R eps.  The method is described in docs/jkr-side.md.

After each accepted state the path follower asks :meth:`Remesher.fit` whether the state's
refinement set (:func:`solver.path.adaptive_mesh.refinement_set`) still lies well inside the mesh's fine
zones.  If not, :meth:`Remesher.rebuild` lays out a new mesh around the state, carries the gap over
by linear interpolation (the gap, not the displacement: interpolating positive gaps keeps them
positive; where the zones of the two meshes overlap their nodes coincide and the carried gap is
exact) and solves the state again on the new mesh at the same ``D``:

* on a branch, by Newton; the new state is the same physical state, discretized anew, if it lies
  within :data:`REMESH_CLOSE` of the old one (:attr:`RemeshOutcome.moved`); where Newton does not
  stay near it, by the energy descent (the finer discretization's branch may end before the
  coarser one's: the path follower then records a jump);
* right after a jump, by the energy descent: the old mesh may have resolved the new edge coarsely,
  and the jump continues on the new mesh.

Both solves certify stability as always.  Energies of two discretizations differ by their
discretization error, so a rebuild also returns the offset ``E_old(state) - E_new(carried state)``
that keeps the recorded energy continuous along a branch (the energy balance
``dPi/dD = (9 pi / 8) F`` holds across a remesh up to the second-order change of the solve).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from solver.path.adaptive_mesh import (
    OUTSIDE,
    SET_ELEMENTS,
    SETTLE_SET_ELEMENTS,
    MeshPlan,
    Zone,
    refinement_set,
)
from solver.status import NotConverged
from solver.system.axisym import AxisymSystem, State

#: Gaps beyond this (eps) carry less than 3e-3 of the peak traction: a change there is no jump
#: (and the two meshes' last nodes differ, so the far tail is compared by extrapolation).
H_FAR = 10.0
#: A state solved again on a new mesh may move by this much (eps) and still be the same state:
#: the discretization changes u by ~1e-3 at the edge, the smallest physical jumps move it by ~0.1.
REMESH_CLOSE = 0.05


@dataclass
class RemeshOutcome:
    system: AxisymSystem
    state: State
    energy_offset: float
    #: largest relative gap change of the solve on the new mesh (:func:`_moved`)
    moved: float
    #: the new mesh's fine zones
    zone: list[Zone]


class Remesher:
    """Keeps the fine zone of the mesh on the state's refinement set.

    Parameters
    ----------
    plan : MeshPlan
        Spacings, margins and the domain.
    make_system : callable
        ``make_system(edges) -> AxisymSystem`` (the scene's gap on the new mesh).
    zone : list of (lo, hi, h)
        The fine zones of the starting mesh.
    tol, max_iter, max_descent_iter
        Newton's and the descent's tolerances (:class:`solver.settings.Settings`).
    """

    def __init__(
        self,
        plan: MeshPlan,
        make_system: Callable[[np.ndarray], AxisymSystem],
        zone: list[Zone],
        tol: float,
        max_iter: int,
        max_descent_iter: int,
    ):
        self.plan = plan
        self.make_system = make_system
        self.zone = zone
        self.tol = tol
        self.max_iter = max_iter
        self.max_descent_iter = max_descent_iter
        self.n_remesh = 0
        self.max_nodes = 0

    def fit(self, system: AxisymSystem, st: State) -> int:
        """How the mesh's fine zone holds the state's refinement set
        (:meth:`solver.path.adaptive_mesh.MeshPlan.fit`: FITS, REMESH or OUTSIDE)."""
        return self.plan.fit(self.zone, refinement_set(system.op.rho, st.h))

    def fit_gap(self, system: AxisymSystem, h: np.ndarray) -> int:
        """As :meth:`fit`, for a gap on the system's mesh (a predicted state's)."""
        return self.plan.fit(self.zone, refinement_set(system.op.rho, h))

    def rebuild(
        self, system: AxisymSystem, st: State, after_jump: bool, coarsen: float = 1.0
    ) -> RemeshOutcome:
        """A new mesh around ``st`` and the state solved on it at the same D (module docstring):
        Newton from the carried-over gap on a branch, the energy descent after a jump or where
        Newton does not stay near it."""
        rho = system.op.rho
        rs = refinement_set(rho, st.h)
        # On a branch the edge keeps the direction that brought it near the zone's boundary;
        # after a jump nothing is known of where it goes next.
        lead = None if after_jump else self.plan.lead(self.zone, rs)
        # (a jump's wide bands get finer elements: SETTLE_SET_ELEMENTS)
        elements = SETTLE_SET_ELEMENTS if after_jump else SET_ELEMENTS
        edges, zone = self.plan.edges(rs, lead, coarsen, elements)
        new_sys = self.make_system(edges)
        new_sys.prefix.tail_hint = dict(system.prefix.tail_hint)  # the same state's soft mode
        u0 = _carried(st, new_sys)
        new = None
        if not after_jump:
            try:
                new = new_sys.newton(u0, st.d, self.tol, self.max_iter)
            except NotConverged:
                pass  # e.g. the carried state is close to a fold of the new discretization
            if new is not None and _moved(st, new_sys.op.rho, new) > REMESH_CLOSE:
                new = None
        if new is None:
            new = new_sys.minimize(u0, st.d, self.tol, self.max_descent_iter)
        offset = st.energy - new_sys.energy(u0, st.d)
        # Compared on the old nodes: the new mesh is the finer one where the state varies, so
        # interpolating it there adds no error of the old mesh's coarse elements.
        return RemeshOutcome(new_sys, new, offset, _moved(st, new_sys.op.rho, new), zone)

    def carry(self, out: RemeshOutcome, st: State) -> RemeshOutcome | None:
        """``st`` solved again on ``out``'s mesh (Newton from the carried gap, at ``st.d``), or
        None where that mesh does not resolve it or holds no state near it.

        A step refused after a rebuild (the new mesh's branch ended within it: its state moved)
        leaves the bisection's next probes between ``st`` and the refused state, whose edges
        ``out``'s mesh already resolves: carried onto it, ``st`` lets them run there without a
        mesh of their own each."""
        sys_new = out.system
        rho = sys_new.op.rho
        u0 = _carried(st, sys_new)
        try:
            new = sys_new.newton(u0, st.d, self.tol, self.max_iter)
        except NotConverged:
            return None
        moved = _moved(st, rho, new)
        if moved > REMESH_CLOSE or self.plan.fit(out.zone, refinement_set(rho, new.h)) == OUTSIDE:
            return None
        return RemeshOutcome(sys_new, new, st.energy - sys_new.energy(u0, st.d), moved, out.zone)

    def accept(self, out: RemeshOutcome) -> None:
        """The path goes on on ``out``'s mesh."""
        self.zone = out.zone
        self.n_remesh += 1
        self.max_nodes = max(self.max_nodes, out.system.n)


def _carried(st: State, system: AxisymSystem) -> np.ndarray:
    """``st`` carried onto ``system``'s mesh: its gap interpolated (positive gaps stay positive),
    as the displacement there."""
    return system.g0 - st.d - np.interp(system.op.rho, st.rho, st.h)


def _moved(st: State, rho: np.ndarray, new: State) -> float:
    """How far ``new`` (a state on the mesh ``rho``) moved from ``st``: the largest gap change on
    ``st``'s nodes relative to the gap, where either gap is within the force range (H <
    :data:`H_FAR`).

    Between coarse nodes a linear interpolant misses the curvature of what it interpolates, and
    the ripple's profile is in the gap where the surface is open and in the displacement where
    it is in contact (the gap flat there): the gap interpolated read 0.06-0.08 at a crest 5 eps off
    contact at (50, 0.4, mu = 20), on elements of 0.09 (every step there refused as a jump, in
    series of 6-7 rebuilds down to the smallest step), the displacement interpolated as much
    inside the contacts (3x the jumps at (20, 0.4, mu = 20)).  So each node takes the smaller of
    the two changes: a true move shows in both (the smooth field's error is ~1e-3 eps), an
    interpolant's artefact in one.  Where the meshes share nodes (the fine zones) both are exact.
    """
    h0 = st.h
    by_gap = np.interp(st.rho, rho, new.h)
    by_u = h0 + st.u - np.interp(st.rho, rho, new.u)  # (g0 - D, exact on either mesh)
    near = np.minimum(np.minimum(by_gap, by_u), h0) < H_FAR
    if not near.any():
        return 0.0
    change = np.minimum(np.abs(by_gap[near] - h0[near]), np.abs(by_u[near] - h0[near]))
    return float(np.max(change / np.maximum(h0[near], 1.0)))
