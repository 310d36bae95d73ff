"""Displacement-controlled path following: approach, then retraction, with jumps at folds.

Units contract: gap-equation units (``D`` in eps, ``rho`` in sqrt(R eps)); forces ``F`` in 3 pi R w.

The schedule is a sorted array of D values built from an integer counter (plus the D values at which
pressures are wanted), walked up on approach and down on retraction, so both directions hit
bit-identical D.  Each step is an Euler-Newton continuation: the exact tangent du/dD (two triangular
solves with the Hessian factor of the last state) predicts, Newton corrects, and the step is accepted
only when Newton converged onto a state whose Hessian is positive definite *and* that lies close to
the prediction.  The last condition catches the silent branch switch (Newton converging across a fold
onto another branch).  A failing step is halved down to ``d_d / 2**bisect_levels``, which locates the
fold; there the system jumps: the energy is descended at fixed D from the last stable state to the
next stable state, and the jump is recorded.

On the JKR side a :class:`~solver.path.remesh.Remesher` moves the radial mesh's fine zone with the
contact edge (docs/jkr-side.md): a step whose state the mesh no longer resolves is shortened, a
state near the zone's boundary is solved again on a new mesh, and where the new mesh holds no
state near it (the finer discretization's branch ended first) the descent there is the jump.  A
descent at the smallest step that releases no more energy than the trapezoid's error is no jump
but an element-scale snap of the edge (lattice trapping): counted as a mesh artefact.
"""

from __future__ import annotations

import math

import numpy as np

from solver.path.adaptive_mesh import FITS, OUTSIDE
from solver.path.remesh import REMESH_CLOSE, Remesher, RemeshOutcome
from solver.path.track import JumpRecord, PathOutcome, Track, schedule
from solver.status import NOT_CONVERGED, NOT_DETACHED, Flag, NotConverged
from solver.system.protocol import System, SystemState
from solver.units import ENERGY_PER_FD

__all__ = ["JumpRecord", "PathFollower", "PathOutcome", "Track", "schedule"]

#: A corrected state may differ from the tangent prediction by this fraction of the predicted move
#: (plus an absolute floor) and still count as the same branch.  A jump changes u by O(0.1-1) eps.
BRANCH_REL = 0.5
BRANCH_ABS = 2e-3
#: On the moving mesh a state up to this fraction of the predicted move from the prediction is
#: still on the branch if the energy balance holds across the step (see PathFollower._try_step).
BRANCH_REL_ENERGY = 1.5
#: After a failed step of the smallest size, an energy descent that moves u by more than this (eps)
#: is a jump; the smallest physical jumps (a shallow trough closing) move u by ~2 A_hat >~ 0.1.
JUMP_ABS = 0.02
#: Steps of up to this many smallest steps that move u faster than MOVE_PER_D allows are still
#: taken where the energy balance holds (near a fold, where the state runs away continuously).
ENERGY_STEPS = 4
#: After a jump, the mesh is rebuilt around the new state at most this many times in a row (each
#: rebuild halves the spacing of an edge the jump left on coarse elements, down to the fine one).
MAX_REMESH_CHAIN = 16
#: Spacing multiplier of the zones while a jump's descent goes on over several meshes.  At 4
#: (1.7 elements per cohesive zone at mu = 10) the edge was pinned on the coarse mesh after a
#: few iterations, and the descent went on over the fine meshes instead, crawling; at 2 it
#: carries the edge further per mesh (measured: the smooth sphere's pull-off at mu = 10 over
#: seven meshes of ~137 annuli instead of six of ~193; the cycle 0.94x, A2's ripple 0.86x at
#: mu = 10 and 0.87x at mu = 20; F_c, W_d within 1.5e-4 relative of the coarser setting's).
SETTLE_COARSEN = 2.0
#: A continuation step may move u by at most MOVE_PER_D max(1, mu) |dD| + JUMP_ABS.  In contact a
#: surface point moves with the sphere (|du/dD| ~ 1); where the edge sweeps over it the gap closes
#: by ~2 eps while the edge crosses one cohesive zone, 0.7455 mu^-3/2, which takes dD ~ 2 / mu, so
#: the fastest regular point moves at ~mu (measured: the 90th percentile of |du/dD| over the
#: accepted steps is 1.0, 1.0, 1.7, 2.4 at mu = 1, 2, 3, 4).
MOVE_PER_D = 3.0


class PathFollower:
    """Walks the schedule on a :class:`~solver.system.protocol.System` (the radial mesh's, the 2D
    grid's).  Branch and jump tests compare displacements,
    in eps, whatever the system's unknown is.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> from solver.settings import Settings
    >>> from solver.system.axisym import AxisymSystem
    >>> scene, s = seed_case("A2"), Settings(); res = s.resolve(scene)
    >>> out = PathFollower(AxisymSystem.of(scene), schedule(res), s, res.d_min_step).run()
    >>> out.converged, len(out.jumps)
    (True, 2)
    """

    def __init__(
        self, system: System, schedule, settings, d_min_step: float, progress=None,
        mu: float = 1.0, remesher: Remesher | None = None,
    ):  # fmt: skip
        self.sys = system
        self.move_per_d = MOVE_PER_D * max(1.0, mu)
        self.remesher = remesher
        #: E_old - E_new summed over the remeshes: keeps the recorded energy continuous
        self.energy_offset = 0.0
        self.progress = progress
        self.schedule = np.asarray(schedule, float)
        self.s = settings
        self.d_min = d_min_step
        self.pressure_at = set(settings.pressure_at)
        self.n_iter = 0
        self.max_res = 0.0
        self.n_bisect = 0
        self.n_snaps = 0
        self.jumps: list[JumpRecord] = []
        self.pressures: dict = {}
        self._prev: tuple[float, np.ndarray] | None = None
        self._history: list[SystemState] = []  # the states before ``cur`` on this branch (two)
        self._remesh: RemeshOutcome | None = None  # the new mesh the last accepted step asks for
        #: ``cur`` carried onto the mesh of a step refused after a rebuild (:meth:`_check_mesh`):
        #: the bisection goes on from it
        self._restart: SystemState | None = None

    # --- recording ----------------------------------------------------------------------------
    def _record(self, track: Track, st: SystemState, direction: str):
        rc, frac = self.sys.contact_measures(st.h)
        track.d.append(st.d)
        track.force.append(st.force)
        track.energy.append(st.energy + self.energy_offset)
        track.contact_radius.append(rc)
        track.contact_fraction.append(frac)
        self.n_iter += st.iterations
        self.max_res = max(self.max_res, st.residual)
        for dp in self.pressure_at:
            if st.d == dp:
                key = f"{direction}@{dp:g}"
                self.pressures[key] = {
                    "direction": direction,
                    "d": st.d,
                    **self.sys.pressure_snapshot(st.p),
                }

    # --- the moving mesh ----------------------------------------------------------------------
    def _switch(self, out: RemeshOutcome, same_state: bool = True) -> SystemState:
        """Continue on the new mesh of ``out``.  ``same_state``: the energy offset of carrying the
        state over keeps the recorded energy continuous (a branch's state, resolved on both
        meshes: the offset is their discretizations' difference, ~1e-5 of W_d's unit).  A state a
        jump left on the old mesh's coarse elements is no equilibrium of the new one, and the
        carried state's energy would count its interpolation error (~1e-3) as an offset: there
        the energies of the two meshes are compared as they are."""
        self.remesher.accept(out)
        self.sys = out.system
        if same_state:
            self.energy_offset += out.energy_offset
        # The tangent lives on the old mesh; the branch's earlier states stay where the state is
        # the same (their edges' positions, the transport predictor's history, are physical;
        # each state knows its own mesh), not across a jump.
        self._prev = None
        if not same_state:
            self._history = []
        return out.state

    def _settle(self, st: SystemState, direction: str, jump: str) -> SystemState:
        """Rebuild the mesh around ``st`` until it resolves it (after a jump the descent on a new
        mesh may carry the edge on, out of its fine zone again).

        ``jump`` says what a move off ``st`` on the new meshes is: ``"record"`` a jump at
        ``st.d`` (the finer discretization holds no state near ``st``), ``"extend"`` the jump
        just recorded (it went on on the new mesh), ``"none"`` the caller records it."""
        if self.remesher is None:
            return st
        first, sys0, e0 = st, self.sys, st.energy + self.energy_offset
        moved = 0.0
        # While the descent goes on from mesh to mesh (the edge pinned where the last mesh was
        # coarse, freed on the next), it runs on zones SETTLE_COARSEN times coarser, where each
        # iteration carries the edge further; the zones get the fine spacing once it stays.
        coarsen = SETTLE_COARSEN if jump != "none" else 1.0
        for _ in range(MAX_REMESH_CHAIN):
            if self.remesher.fit(self.sys, st) == FITS:
                break
            out = self.remesher.rebuild(self.sys, st, after_jump=True, coarsen=coarsen)
            if out.moved <= REMESH_CLOSE:
                coarsen = 1.0
            moved = max(moved, out.moved)
            st = self._switch(out, same_state=False)
        if st is first:
            return st
        if jump == "extend":
            rc1, _ = self.sys.contact_measures(st.h)
            last = self.jumps[-1]
            last.force_after = st.force
            last.contact_radius_after = rc1
            last.energy_after = st.energy + self.energy_offset
            # (at the same D, with the offset unchanged: what the descent went on to release)
            last.dissipation += first.energy - st.energy
        elif jump == "record" and moved > REMESH_CLOSE:
            self._record_jump(direction, first, sys0, e0, st, moved)
        return st

    def _record_jump(self, direction, before, sys0, e_before, after, size) -> None:
        """A jump at ``before.d`` found by solving the state again on a new mesh, if it released
        energy.  One that did not (the new discretization's state lies up to a few 1e-4 above
        the old one's: measured near the pull-off at mu = 20, where the vanishing contact's gap
        changes by more than REMESH_CLOSE between meshes) is no jump but the change of mesh:
        counted with the snaps as a mesh artefact, its energy difference taken into the offset
        as for any state carried over (the loop area, from the forces, is the same either way)."""
        if e_before - (after.energy + self.energy_offset) <= 0.0:
            self.n_snaps += 1
            self.energy_offset = e_before - after.energy
            return
        rc0, _ = sys0.contact_measures(before.h)
        rc1, _ = self.sys.contact_measures(after.h)
        e_after = after.energy + self.energy_offset
        self.jumps.append(
            JumpRecord(
                direction=direction,
                d=before.d,
                d_before=before.d,
                force_before=before.force,
                force_after=after.force,
                contact_radius_before=rc0,
                contact_radius_after=rc1,
                energy_before=e_before,
                energy_after=e_after,
                dissipation=e_before - e_after,
                size=size,
            )
        )

    def _check_mesh(
        self, cur: SystemState, new: SystemState, d: float
    ) -> tuple[bool, RemeshOutcome | None]:
        """Whether the mesh resolves the step's new state ``(ok, remesh)``: refused (``ok`` False)
        when the step was too long for the fine zone, or when the state, solved again on a new
        mesh around it, is not there (the finer discretization's branch ended within the step);
        at the smallest step both are taken as they come.  ``remesh`` is the new mesh to go on
        with, if one was built."""
        if self.remesher is None:
            return True, None
        fit = self.remesher.fit(self.sys, new)
        if fit == FITS:
            return True, None
        long_step = abs(d - cur.d) > 1.000001 * self.d_min
        if fit == OUTSIDE and long_step:
            return False, None
        out = self.remesher.rebuild(self.sys, new, after_jump=False)
        if out.moved > REMESH_CLOSE and long_step:
            # The bisection's next probes lie between cur and the refused state: cur goes on on
            # the new mesh where that holds it (else each probe built a mesh of its own: at
            # (50, 0.4, mu = 20) six in a row, 6.4 s of a 72 s cycle).
            back = self.remesher.carry(out, cur)
            if back is not None:
                self._restart = self._switch(back)
            return False, None
        return True, out

    def _beyond_mesh(self, cur: SystemState, u_pred: np.ndarray, d: float) -> bool:
        """Whether the step's predicted state already leaves the fine zone: a step longer than
        the smallest that :meth:`_check_mesh` would refuse after Newton's solve.  The predictor
        lags an advancing edge, so it seldom says so wrongly (measured on the smooth sphere: of
        the steps it refused, 26 of 26 at mu = 10 and 299 of 300 at mu = 20 were refused after
        the solve too); what it saves is the solve (the cycle at mu = 20 0.85x)."""
        if self.remesher is None or abs(d - cur.d) <= 1.000001 * self.d_min:
            return False
        return self.remesher.fit_gap(self.sys, self.sys.gap(u_pred, d)) == OUTSIDE

    def _remeshed(self, st: SystemState, out: RemeshOutcome | None, direction: str) -> SystemState:
        """Go on with the remeshed state; where it moved off ``st`` (the new mesh holds no stable
        state near it: its branch ended before the old mesh's, at the smallest step) the descent
        on the new mesh is a jump at ``st.d``, recorded with the energy it released."""
        if out is None:
            return st
        sys0, e0 = self.sys, st.energy + self.energy_offset
        new = self._switch(out, same_state=out.moved <= REMESH_CLOSE)
        if out.moved <= REMESH_CLOSE:
            return new
        new = self._settle(new, direction, "none")
        self._record_jump(direction, st, sys0, e0, new, out.moved)
        return new

    # --- one continuation step ----------------------------------------------------------------
    def _predict(self, cur: SystemState, d: float):
        """The step's start for Newton ``(x_pred, u_pred, move, t)``: the system's own predictor
        (the edge carried along where it moves fast, with the previous state's edge for a
        second-order shift) or the tangent's, second order from the previous state's tangent;
        ``u_pred`` the predicted displacement, ``move`` its largest change (eps), ``t`` the
        tangent.  None: the prediction already leaves the fine zone."""
        t = self.sys.tangent(cur)
        step = d - cur.d
        x_pred = self.sys.predict(cur, t, step, self._history)
        if x_pred is not None:
            dx = x_pred - cur.x
        else:
            dx = t * step
            if self._prev is not None and self._prev[0] != cur.d:
                # Second-order predictor from the tangent of the previous state on the branch.
                d_prev, t_prev = self._prev
                dx += 0.5 * step**2 * (t - t_prev) / (cur.d - d_prev)
            x_pred = cur.x + dx
        # Branch tests compare displacements (eps) whatever the system's unknown is.
        du = self.sys.displacement(dx)
        u_pred = cur.u + du
        if self._beyond_mesh(cur, u_pred, d):
            return None
        return x_pred, u_pred, float(np.max(np.abs(du))), t

    def _off_branch(self, cur: SystemState, new: SystemState, u_pred, move: float) -> bool:
        """Whether Newton's ``new`` lies too far from the prediction to be on ``cur``'s branch."""
        dev = float(np.max(np.abs(new.u - u_pred)))
        return dev > BRANCH_REL * move + BRANCH_ABS

    def _try_step(self, cur: SystemState, d: float) -> SystemState | None:
        pred = self._predict(cur, d)
        if pred is None:
            return None
        x_pred, u_pred, move, t = pred
        # What the tests below refuse whatever the energy says: farther from the prediction
        # than the branch allows, and (a step longer than ENERGY_STEPS smallest ones) a faster
        # move than MOVE_PER_D.  The 2D system gives up as soon as its iteration is bound to
        # end there (refused solves cost 2-5x an accepted step's there: docs/2d.md).
        bounds = [
            (u_pred, (BRANCH_REL if self.remesher is None else BRANCH_REL_ENERGY) * move
             + BRANCH_ABS)
        ]  # fmt: skip
        if abs(d - cur.d) > ENERGY_STEPS * self.d_min:
            bounds.append((cur.u, self.move_per_d * abs(d - cur.d) + JUMP_ABS))
        try:
            # (the radial system reuses the last Hessian factor; the 2D one has none)
            new = self.sys.newton(
                x_pred, d, self.s.tol, self.s.max_iter, chol=cur.chol, bounds=bounds
            )
        except NotConverged:
            return None
        if self._off_branch(cur, new, u_pred, move):
            # Converged, but far from the prediction: another branch, unless the move is within
            # the prediction's own size and the energy balance holds across the step.  Where the
            # edge crosses a fine mesh the discrete edge's speed is modulated by its place between
            # nodes, and the tangent, exact at the state, overshoots the step's mean move by up to
            # 2.5x (measured at mu = 14); a branch switch would lower the energy.
            dev = float(np.max(np.abs(new.u - u_pred)))
            if self.remesher is None or dev > BRANCH_REL_ENERGY * move + BRANCH_ABS:
                return None
            if self._energy_drop(cur, new):
                return None
        if float(np.max(np.abs(new.u - cur.u))) > self.move_per_d * abs(d - cur.d) + JUMP_ABS:
            # Near a fold du/dD diverges and the prediction itself is unreliable; on a regular
            # branch a surface point in contact moves with the sphere (|du/dD| ~ 1).  Within a
            # few of the smallest steps of it, the energy tells: a state on the same branch keeps
            # the energy balance (what the descent at the smallest step would find and keep).
            if abs(d - cur.d) > ENERGY_STEPS * self.d_min or self._energy_drop(cur, new):
                return None
        ok, remesh = self._check_mesh(cur, new, d)
        if not ok:
            return None  # the step was too long for the mesh: a shorter one
        self._prev = (cur.d, t)
        self._history = [*self._history[-1:], cur]
        self._remesh = remesh
        return new

    @staticmethod
    def _energy_excess(cur: SystemState, new: SystemState) -> tuple[float, float]:
        """``(excess, tol)``: the energy of ``new`` less that of ``cur`` continued along its branch,
        ``dPi = (9 pi / 8) F dD`` by the trapezoid rule over ``[cur.d, new.d]``, and a bound of the
        trapezoid's error.  A jump lowers the energy below the continuation: ``excess < -tol``."""
        dd = new.d - cur.d
        k = ENERGY_PER_FD
        excess = new.energy - cur.energy - k * 0.5 * (new.force + cur.force) * dd
        tol_e = k * abs(new.force - cur.force) * abs(dd) + 1e-10 * max(1.0, abs(cur.energy))
        return excess, tol_e

    def _energy_drop(self, cur: SystemState, new: SystemState) -> bool:
        """True when ``new`` lies below the continuation of ``cur``'s branch (a jump)."""
        excess, tol_e = self._energy_excess(cur, new)
        return excess < -tol_e

    def bisect(self, cur: SystemState, targets: list, track: Track, direction: str, step,
               arrive=None) -> tuple[SystemState, float | None, bool]:  # fmt: skip
        """Walk from ``cur`` through the stack of D ``targets`` (the last first) with ``step``
        (``step(cur, d)``: the accepted state or None), a refused step halved down to the
        smallest, which locates a fold; each accepted state recorded on ``track``.

        Returns ``(cur, None, False)`` once the stack is empty, ``(cur, d, False)`` where even
        the smallest step towards ``d = targets[-1]`` was refused (the branch ends between
        ``cur.d`` and ``d``: the caller jumps, then pops ``d``), or ``(end, None, True)`` where
        ``arrive(cur, new)`` ended the walk at an accepted ``new`` with the state it returned."""
        while targets:
            d = targets[-1]
            new = step(cur, d)
            if new is not None:
                if arrive is not None:
                    end = arrive(cur, new)
                    if end is not None:
                        return end, None, True
                cur = self._remeshed(new, self._remesh, direction)
                targets.pop()
                self._record(track, cur, direction)
                continue
            if self._restart is not None:
                # the same state, on the new mesh (a tangent of the old one's is no predictor)
                cur, self._restart, self._prev = self._restart, None, None
            if abs(d - cur.d) > 1.000001 * self.d_min:
                self.n_bisect += 1
                targets.append(0.5 * (cur.d + d))
                continue
            return cur, d, False
        return cur, None, False

    def advance(
        self, cur: SystemState, d_target: float, track: Track, direction: str
    ) -> SystemState:
        """Move from ``cur`` to ``d_target`` on the current branch, bisecting towards folds and
        jumping where the branch ends."""
        targets = [d_target]
        while True:
            cur, d, _ended = self.bisect(cur, targets, track, direction, self._try_step)
            if d is None:
                return cur
            # The branch ends between cur.d and d: the state jumps at fixed d.
            new = self.sys.minimize(cur.x, d, self.s.tol, self.s.max_descent_iter)
            change = float(np.max(np.abs(new.u - cur.u)))
            # A jump lowers the energy below the old branch's continuation over the bracket,
            # dPi = (9 pi / 8) F dD (trapezoid; its error bounds the tolerance).  A steep but
            # continuous stretch near a fold that the step test refused does not.
            excess, tol_e = self._energy_excess(cur, new)
            if change > 1e-3 and excess < -tol_e:
                rc0, _ = self.sys.contact_measures(cur.h)
                rc1, _ = self.sys.contact_measures(new.h)
                self.jumps.append(
                    JumpRecord(
                        direction=direction,
                        d=d,
                        d_before=cur.d,
                        force_before=cur.force,
                        force_after=new.force,
                        contact_radius_before=rc0,
                        contact_radius_after=rc1,
                        energy_before=cur.energy + self.energy_offset,
                        energy_after=new.energy + self.energy_offset,
                        dissipation=-excess,
                        size=change,
                    )
                )
                self._prev, self._history = None, []  # a new branch: no history
                cur = self._settle(new, direction, "extend")
            else:
                if change > 1e-3:
                    # Newton found no state within the smallest step but the energy balance held:
                    # the edge snapped over an element (lattice trapping), a mesh artefact.
                    self.n_snaps += 1
                cur = self._settle(new, direction, "record")
            targets.pop()
            self._record(track, cur, direction)

    # --- the whole cycle ----------------------------------------------------------------------
    def run(self) -> PathOutcome:
        sch = self.schedule
        app, ret = Track(), Track()
        warnings: list[str] = []
        try:
            cur = self.sys.minimize(
                np.zeros(self.sys.n), sch[0], self.s.tol, self.s.max_descent_iter
            )
            cur = self._settle(cur, "approach", "none")
            self._record(app, cur, "approach")
            total = 2 * (len(sch) - 1)
            for k, d in enumerate(sch[1:], 1):
                cur = self.advance(cur, d, app, "approach")
                if self.progress is not None:
                    self.progress(k, total)
            self._record(ret, cur, "retraction")
            self.n_iter -= cur.iterations  # the turning state is counted once
            for k, d in enumerate(sch[-2::-1], len(sch)):
                cur = self.advance(cur, d, ret, "retraction")
                if self.progress is not None:
                    self.progress(k, total)
            # Detached means back on the unique separated state the approach started from (on
            # the mesh the path ends on: forces of two discretizations differ).
            f_sep = app.force[0]
            if self.remesher is not None and self.remesher.n_remesh:
                f_sep = self.sys.minimize(
                    np.zeros(self.sys.n), sch[0], self.s.tol, self.s.max_descent_iter
                ).force
            if abs(ret.force[-1] - f_sep) > 1e-6 * max(1.0, abs(f_sep)):
                step = sch[1] - sch[0]
                k = 0
                while abs(cur.force) > 1e-4 and k < len(sch):
                    k += 1
                    cur = self.advance(cur, sch[0] - k * step, ret, "retraction")
                warnings.append(
                    Flag(
                        NOT_DETACHED,
                        f"not detached at the schedule's start D = {sch[0]:.3g}; retraction "
                        f"extended to D = {cur.d:.3g}",
                    )
                )
            ok, msg, code = True, "", ""
        except NotConverged as exc:
            ok, code = False, NOT_CONVERGED
            msg = f"not converged near D = {self._last_d(app, ret):.4g}: {exc}"
        return PathOutcome(
            app,
            ret,
            self.jumps,
            self.pressures,
            self.n_iter,
            self.max_res,
            self.n_bisect,
            ok,
            msg,
            warnings,
            self.n_snaps,
            code,
        )

    @staticmethod
    def _last_d(app: Track, ret: Track) -> float:
        if ret.d:
            return ret.d[-1]
        return app.d[-1] if app.d else math.nan
