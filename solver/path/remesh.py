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

from solver.path.adaptive_mesh import MeshPlan, Zone, refinement_set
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
        edges, zone = self.plan.edges(rs, lead, coarsen)
        new_sys = self.make_system(edges)
        new_sys.prefix.tail_hint = dict(system.prefix.tail_hint)  # the same state's soft mode
        h0 = np.interp(new_sys.op.rho, rho, st.h)
        u0 = new_sys.g0 - st.d - h0
        new = None
        if not after_jump:
            try:
                new = new_sys.newton(u0, st.d, self.tol, self.max_iter)
            except NotConverged:
                pass  # e.g. the carried state is close to a fold of the new discretization
            if (
                new is not None
                and _moved(np.interp(rho, new_sys.op.rho, new.h), st.h) > REMESH_CLOSE
            ):
                new = None
        if new is None:
            new = new_sys.minimize(u0, st.d, self.tol, self.max_descent_iter)
        offset = st.energy - new_sys.energy(u0, st.d)
        # Compared on the old nodes: the new mesh is the finer one where the state varies, so
        # interpolating its gap there adds no error of the old mesh's coarse elements.
        back = np.interp(rho, new_sys.op.rho, new.h)
        return RemeshOutcome(new_sys, new, offset, _moved(back, st.h), zone)

    def accept(self, out: RemeshOutcome) -> None:
        """The path goes on on ``out``'s mesh."""
        self.zone = out.zone
        self.n_remesh += 1
        self.max_nodes = max(self.max_nodes, out.system.n)


def _moved(h: np.ndarray, h0: np.ndarray) -> float:
    """How far a state moved from another: the largest gap change relative to the gap, where
    either gap is within the force range (H < :data:`H_FAR`)."""
    near = np.minimum(h, h0) < H_FAR
    if not near.any():
        return 0.0
    return float(np.max(np.abs(h[near] - h0[near]) / np.maximum(h0[near], 1.0)))
