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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solver.equilibrium import AxisymSystem, NotConverged, State, contact_measures

__all__ = ["PathFollower", "PathOutcome", "Track", "contact_measures"]

#: A corrected state may differ from the tangent prediction by this fraction of the predicted move
#: (plus an absolute floor) and still count as the same branch.  A jump changes u by O(0.1-1) eps.
BRANCH_REL = 0.5
BRANCH_ABS = 2e-3
#: After a failed step of the smallest size, an energy descent that moves u by more than this (eps)
#: is a jump; the smallest physical jumps (a shallow trough closing) move u by ~2 A_hat >~ 0.1.
JUMP_ABS = 0.02
#: A continuation step may move u by at most MOVE_PER_D |dD| + JUMP_ABS.
MOVE_PER_D = 3.0


@dataclass
class Track:
    """Recorded states of one direction."""

    d: list = field(default_factory=list)
    force: list = field(default_factory=list)
    energy: list = field(default_factory=list)
    contact_radius: list = field(default_factory=list)
    contact_fraction: list = field(default_factory=list)


@dataclass
class PathOutcome:
    approach: Track
    retraction: Track
    jumps: list
    pressures: dict
    n_iterations: int
    max_residual: float
    n_bisections: int
    converged: bool
    message: str
    warnings: list


class PathFollower:
    """Walks the schedule on a system; ``baseline`` picks the dense-LU corrector (axisymmetric only).

    The system (:class:`~solver.equilibrium.AxisymSystem` or :class:`~solver.equilibrium2d.System2D`)
    provides ``newton``, ``tangent``, ``minimize`` on its unknown vector ``State.x`` (the
    displacement on the radial mesh; the nodal forces on the 2D grid), ``displacement(x)`` (the
    surface displacement of an unknown, linear), ``contact_measures(h)`` and
    ``pressure_snapshot(p)``.  Branch and jump tests compare displacements, in eps, either way.
    """

    def __init__(
        self, system: AxisymSystem, schedule, settings, d_min_step: float, baseline=False,
        progress=None,
    ):  # fmt: skip
        self.sys = system
        self.progress = progress
        self.schedule = np.asarray(schedule, float)
        self.s = settings
        self.d_min = d_min_step
        self.baseline = baseline
        self.pressure_at = set(settings.pressure_at)
        self.n_iter = 0
        self.max_res = 0.0
        self.n_bisect = 0
        self.jumps: list[dict] = []
        self.pressures: dict = {}
        self._prev: tuple[float, np.ndarray] | None = None

    # --- recording ----------------------------------------------------------------------------
    def _record(self, track: Track, st: State, direction: str):
        rc, frac = self.sys.contact_measures(st.h)
        track.d.append(st.d)
        track.force.append(st.force)
        track.energy.append(st.energy)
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

    # --- one continuation step ----------------------------------------------------------------
    def _correct(self, u0, d, chol=None):
        if self.baseline:
            return self.sys.newton_lu(u0, d, self.s.tol, self.s.max_iter)
        return self.sys.newton(u0, d, self.s.tol, self.s.max_iter, chol=chol)

    def _try_step(self, cur: State, d: float) -> State | None:
        if self.baseline:
            x_pred = cur.x  # plain Newton from the previous state
            move = 0.0
        else:
            t = self.sys.tangent(cur)
            step = d - cur.d
            dx = t * step
            if self._prev is not None and self._prev[0] != cur.d:
                # Second-order predictor from the tangent of the previous state on this branch.
                d_prev, t_prev = self._prev
                dx += 0.5 * step**2 * (t - t_prev) / (cur.d - d_prev)
            x_pred = cur.x + dx
            # Branch tests compare displacements (eps) whatever the system's unknown is.
            du = self.sys.displacement(dx)
            u_pred = cur.u + du
            move = float(np.max(np.abs(du)))
        try:
            # (the radial system reuses the last Hessian factor; the 2D one has none)
            new = self._correct(
                x_pred, d, getattr(cur, "chol", None) if not self.baseline else None
            )
        except NotConverged:
            return None
        if self.baseline:
            move = float(np.max(np.abs(new.u - cur.u)))
            dev = 0.0 if move < 0.1 else math.inf
        else:
            dev = float(np.max(np.abs(new.u - u_pred)))
        if dev > BRANCH_REL * move + BRANCH_ABS:
            return None  # converged, but far from the prediction: another branch
        if float(np.max(np.abs(new.u - cur.u))) > MOVE_PER_D * abs(d - cur.d) + JUMP_ABS:
            # Near a fold du/dD diverges and the prediction itself is unreliable; on a regular
            # branch a surface point in contact moves with the sphere (|du/dD| ~ 1).
            return None
        if not self.baseline:
            self._prev = (cur.d, t)
        return new

    def advance(self, cur: State, d_target: float, track: Track, direction: str) -> State:
        """Move from ``cur`` to ``d_target`` on the current branch, bisecting towards folds and
        jumping where the branch ends."""
        targets = [d_target]
        while targets:
            d = targets[-1]
            new = self._try_step(cur, d)
            if new is not None:
                cur = new
                targets.pop()
                self._record(track, cur, direction)
                continue
            if abs(d - cur.d) > 1.000001 * self.d_min:
                self.n_bisect += 1
                targets.append(0.5 * (cur.d + d))
                continue
            # The branch ends between cur.d and d: the state jumps at fixed d.
            new = self.sys.minimize(cur.x, d, self.s.tol, self.s.max_descent_iter)
            change = float(np.max(np.abs(new.u - cur.u)))
            # A jump lowers the energy below the old branch's continuation over the bracket,
            # dPi = (9 pi / 8) F dD (trapezoid; its error bounds the tolerance).  A steep but
            # continuous stretch near a fold that the step test refused does not.
            dd = d - cur.d
            k = 9.0 * math.pi / 8.0
            excess = new.energy - cur.energy - k * 0.5 * (new.force + cur.force) * dd
            tol_e = k * abs(new.force - cur.force) * abs(dd) + 1e-10 * max(1.0, abs(cur.energy))
            if change > 1e-3 and excess < -tol_e:
                rc0, _ = self.sys.contact_measures(cur.h)
                rc1, _ = self.sys.contact_measures(new.h)
                self.jumps.append(
                    {
                        "direction": direction,
                        "d": d,
                        "d_before": cur.d,
                        "force_before": cur.force,
                        "force_after": new.force,
                        "contact_radius_before": rc0,
                        "contact_radius_after": rc1,
                        "energy_before": cur.energy,
                        "energy_after": new.energy,
                        "size": change,
                    }
                )
                self._prev = None  # a new branch: no tangent history
            cur = new
            targets.pop()
            self._record(track, cur, direction)
        return cur

    # --- the whole cycle ----------------------------------------------------------------------
    def run(self) -> PathOutcome:
        sch = self.schedule
        app, ret = Track(), Track()
        warnings: list[str] = []
        try:
            cur = self.sys.minimize(
                np.zeros(self.sys.n), sch[0], self.s.tol, self.s.max_descent_iter
            )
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
            # Detached means back on the unique separated state the approach started from.
            if abs(ret.force[-1] - app.force[0]) > 1e-6 * max(1.0, abs(app.force[0])):
                step = sch[1] - sch[0]
                k = 0
                while abs(cur.force) > 1e-4 and k < len(sch):
                    k += 1
                    cur = self.advance(cur, sch[0] - k * step, ret, "retraction")
                warnings.append(
                    f"not detached at the schedule's start D = {sch[0]:.3g}; retraction extended "
                    f"to D = {cur.d:.3g}"
                )
            ok, msg = True, ""
        except NotConverged as exc:
            ok, msg = False, f"not converged near D = {self._last_d(app, ret):.4g}: {exc}"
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
        )

    @staticmethod
    def _last_d(app: Track, ret: Track) -> float:
        if ret.d:
            return ret.d[-1]
        return app.d[-1] if app.d else math.nan
