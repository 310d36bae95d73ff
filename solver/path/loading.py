"""Loading as instruments do: a spring of stiffness K between a moving stage and the sphere.

Units contract: gap-equation units inside (``D`` and the stage ``S`` in eps, energies in
(8 w / 3) R eps, the spring ``K'`` in energy per eps^2 from :func:`solver.units.stiffness_to_bem`);
forces ``F`` in 3 pi R w.  :mod:`solver.record` converts (stage positions in c_r^2 / R).

With the stage at ``S`` the combined energy is ``Pi(u, D) + (1/2) K' (S - D)^2``; at fixed control
``c = K' S`` (at ``K' = 0`` the applied load, ``c = ENERGY_PER_FD F``) it is, up to a constant,

    E_c(u, D) = Pi(u, D) - c D + (1/2) K' D^2,      dE_c/dD = g(D) = K' D + ENERGY_PER_FD F - c.

A state stable with the spring is stable under displacement control (a principal submatrix of a
positive definite matrix is positive definite), and it is stable with the spring iff
``K' + k_D > 0``, ``k_D = ENERGY_PER_FD dF/dD`` along the displacement-controlled branch (the Schur
complement of the u-block): so the instrument's path is the displacement-controlled branches
walked in D as long as the control ``c(D) = K' D + ENERGY_PER_FD F(D)`` keeps growing (approach) or
falling (retraction), each state certified twice (the system's Hessian certificate, then
``K' + k_D > 0`` from the branch's exact tangent).  Where ``c`` turns (a fold in the stage
position, or in the load) the state jumps at fixed control: the combined energy is descended by
moving D downhill (``-sign g``) along displacement-controlled branches (their own jumps included)
until ``g`` changes sign on one branch, where the landing state is the root (Illinois' regula
falsi); the jump is recorded with the combined energy it released.  ``K = inf`` is not run here:
it is :class:`solver.path.follower.PathFollower` as it was.

Load control (``K = 0``): from the separated start the load is never held (every separated state
has ``dF/dD < 0``), so the sphere jumps in at the start's load; the load then rises until D reaches
the schedule's end and falls until no state holds it: the sphere detaches and does not come back
(the applied tension does unbounded work), so the loop does not close and ``W_d`` is undefined.
"""

from __future__ import annotations

import math

import numpy as np

from solver.path.follower import JumpRecord, PathFollower, PathOutcome, Track
from solver.status import NOT_CONVERGED, UNSTABLE, NotConverged
from solver.system.protocol import System, SystemState
from solver.units import ENERGY_PER_FD, FORCE_PER_P

__all__ = ["Scratch", "StageFollower", "force_slope", "start_distances"]

#: The descent's step in D grows by this factor while the combined energy keeps falling the same
#: way (a detachment under a soft spring may land hundreds of eps away), up to MAX_DESCENT_STEP
#: schedule steps.
DESCENT_GROWTH = 2.0
MAX_DESCENT_STEP = 4096.0
#: Steps of a jump's descent and of its root refinement before the run stops as not converged.
MAX_DESCENT_STEPS = 400
MAX_ROOT_STEPS = 80
#: The root of g is taken when |g| is below this (relative to max(1, |c|); Newton's tolerance of
#: 1e-7 eps on u leaves the force ~1e-9) or the bracket in D is shorter than ROOT_D (eps).
ROOT_G = 1e-9
ROOT_D = 1e-10
#: A jump's landing may lie above its start's combined energy by no more than this (relative to
#: max(1, |E|)): Newton's tolerance leaves the energies ~1e-12, the root's |g| ~1e-9 * dD.
ENERGY_TOL = 1e-8
#: A soft spring holds a separated sphere only where K' > -k_D ~ ENERGY_PER_FD (16/9) / H^3 (the
#: rigid far field): the start moves out by this factor per try until it is stable, up to FAR_MAX.
FAR_GROWTH = 1.5
FAR_MAX = 1e4
#: Far out the separated branch is smooth on its own scale: steps of this fraction of the gap.
FAR_STEP = 0.1


class Scratch(Track):
    """The states a jump's descent passes through (not the instrument's path: not reported)."""


def force_slope(system: System, st: SystemState) -> float:
    """``k_D = ENERGY_PER_FD dF/dD`` along the displacement-controlled branch through ``st``, from
    its exact tangent: ``dH/dD = -1 - du/dD`` and ``F = FORCE_PER_P sum(area P)``.  The radial
    system only (its unknown is the displacement).

    Examples
    --------
    >>> from solver.params import Scene
    >>> from solver.system.axisym import AxisymSystem
    >>> system = AxisymSystem.of(Scene(0.0, 0.0, 1.0))
    >>> st = system.minimize(np.zeros(system.n), -3.0, 1e-10, 200)
    >>> force_slope(system, st) < 0.0  # the separated sphere: attraction grows as it nears
    True
    """
    area = getattr(system, "area", None)
    if area is None:
        raise ValueError("a stage spring is implemented on the radial mesh only")
    du = system.displacement(system.tangent(st))
    return ENERGY_PER_FD * FORCE_PER_P * float(np.sum(area * st.dp * (-1.0 - du)))


def start_distances(g0_min: float, d_start: float) -> np.ndarray:
    """Approaches from far out to ``d_start`` for a soft spring's start, geometric in the gap to
    the lowest undeformed point ``g0_min`` (the separated branch is smooth on that scale).

    Examples
    --------
    >>> d = start_distances(1.0, -5.0)
    >>> bool(np.all(np.diff(d) > 0)), bool(d[-1] < -5.0), bool(d[0] < -1e3)
    (True, True, True)
    """
    gap = g0_min - d_start
    n = math.ceil(math.log(FAR_MAX / gap) / math.log(1.0 + FAR_STEP))
    return g0_min - gap * (1.0 + FAR_STEP) ** np.arange(n, 0, -1)


class StageFollower(PathFollower):
    """The instrument's cycle with a spring ``k`` (BEM units, ``0 <= k < inf``) between the stage
    and the sphere: approach until D reaches the schedule's end, retraction until the sphere is
    off the surface with the stage back at its start (``k > 0``) or detached (``k = 0``).

    The walk in D reuses :class:`~solver.path.follower.PathFollower`'s steps (predictor, corrector, branch
    test, moving mesh); its displacement-controlled jumps serve only the descents of the stage's
    own jumps, which are what this follower records.

    Examples
    --------
    A2 with a spring of K = 2 (3 pi R w / (c_r^2 / R)) between the stage and the sphere:

    >>> from solver.params import seed_case
    >>> from solver.path.track import schedule
    >>> from solver.settings import Settings
    >>> from solver.system.axisym import AxisymSystem
    >>> from solver.units import stiffness_to_bem
    >>> s = Settings(); res = s.resolve(seed_case("A2")); system = AxisymSystem.of(seed_case("A2"))
    >>> f = StageFollower(system, schedule(res), s, res.d_min_step, stiffness_to_bem(2.0, 1.0), res.d_d, float(system.g0.min()))
    >>> out = f.run()
    >>> out.converged, len(out.jumps) >= 2
    (True, True)
    """

    def __init__(self, system, schedule, settings, d_min_step, k: float, d_d: float,
                 g0_min: float, progress=None, mu: float = 1.0, remesher=None):  # fmt: skip
        super().__init__(system, schedule, settings, d_min_step, progress, mu, remesher)
        self.k = float(k)
        self.d_d = float(d_d)
        self.g0_min = float(g0_min)
        self.stage_jumps: list[JumpRecord] = []
        #: D of the start (outside the jump-in distance: only the separated branch lies beyond)
        self.d0 = float(schedule[0])

    # --- the control and the combined energy --------------------------------------------------
    def control(self, st: SystemState) -> float:
        """``c = K' D + ENERGY_PER_FD F``: ``K' S`` at equilibrium with the spring (the load at 0)."""
        return self.k * st.d + ENERGY_PER_FD * st.force

    def slope(self, st: SystemState) -> float:
        """``dc/dD = K' + k_D`` along the branch: positive iff ``st`` is stable with the spring."""
        return self.k + force_slope(self.sys, st)

    def combined(self, st: SystemState, c: float) -> float:
        """``E_c`` at control ``c`` (the recorded energy, remesh offsets included)."""
        return st.energy + self.energy_offset - c * st.d + 0.5 * self.k * st.d**2

    # --- steps ---------------------------------------------------------------------------------
    def _step(self, cur: SystemState, d: float) -> SystemState | None:
        """A step of the displacement-controlled corrector, kept only if the new state is stable
        with the spring and the control moved the walk's way (else the follower's branch history
        is restored: the state is not the branch's)."""
        saved = (self._prev, self._history)
        new = self._try_step(cur, d)
        if new is not None:
            s = 1.0 if d > cur.d else -1.0
            if self.slope(new) > 0.0 and s * (self.control(new) - self.control(cur)) > 0.0:
                return new
        self._prev, self._history = saved
        self._remesh = None
        return None

    def _solve_at(self, a: SystemState, d: float, direction: str) -> SystemState:
        """The displacement-controlled state at ``d`` reached from ``a`` (its jumps included)."""
        return self.advance(a, d, Scratch(), direction)

    def _root(self, a, ga, b, gb, c, direction) -> SystemState:
        """The state where ``g = 0`` between ``a`` and ``b`` on one branch (Illinois' regula
        falsi in D).  Each trial is solved from the latest state (``b`` first): the moving mesh
        may have been rebuilt since ``a``, so the bracket keeps only D and g."""
        tol_g = ROOT_G * max(1.0, abs(c))
        xa, xb, fa, fb = a.d, b.d, ga, gb
        last = b
        for _ in range(MAX_ROOT_STEPS):
            if abs(self.control(last) - c) <= tol_g or abs(xb - xa) <= ROOT_D:
                return last
            d = (xa * fb - xb * fa) / (fb - fa)
            if not min(xa, xb) < d < max(xa, xb):
                d = 0.5 * (xa + xb)
            last = self._solve_at(last, d, direction)
            gm = self.control(last) - c
            if math.copysign(1.0, gm) == math.copysign(1.0, ga):
                xa, ga, fa = last.d, gm, gm
                fb *= 0.5
            else:
                xb, fb = last.d, gm
                fa *= 0.5
        raise NotConverged(NOT_CONVERGED, f"jump's landing not found near D = {last.d:.4g}")

    def _jump(self, cur: SystemState, c: float, s: float, direction: str) -> SystemState | None:
        """Descend ``E_c`` at fixed control ``c`` from ``cur`` (first move towards ``s`` where
        ``cur`` is an equilibrium at ``c``); record the jump; None: detached under load control
        (no state holds the load: the descent left the surface with g > 0 beyond the start)."""
        n0 = len(self.jumps)
        n_remesh0 = self.remesher.n_remesh if self.remesher is not None else 0
        e0 = self.combined(cur, c)
        a, ga = cur, self.control(cur) - c
        move = s if abs(ga) <= ROOT_G * max(1.0, abs(c)) else -math.copysign(1.0, ga)
        h = self.d_d
        land = None
        for _ in range(MAX_DESCENT_STEPS):
            if self.k == 0.0 and move < 0 and a.d < self.d0:
                # Beyond the start (outside the jump-in distance) only the separated branch
                # exists, and its tension falls to 0 with D: none holds the load
                break
            nj = len(self.jumps)
            b = self._solve_at(a, a.d + move * h, direction)
            gb = self.control(b) - c
            if len(self.jumps) > nj:
                # the displacement-controlled state jumped within the step: a new branch, downhill
                a, ga, h = b, gb, self.d_d
                move = -math.copysign(1.0, gb)
                continue
            if ga == 0.0:
                ga = -move * abs(gb)  # (from an equilibrium: the root is not ``a``)
            if math.copysign(1.0, gb) == -move and gb != 0.0:
                a, ga = b, gb
                h = min(DESCENT_GROWTH * h, MAX_DESCENT_STEP * self.d_d)
                continue
            land = self._root(a, ga, b, gb, c, direction)
            break
        else:
            raise NotConverged(NOT_CONVERGED, f"jump's descent did not end near D = {a.d:.4g}")
        del self.jumps[n0:]  # the descent's displacement-controlled jumps are no jumps of the path
        self._prev, self._history = None, []
        rc0, _ = self.sys.contact_measures(cur.h)
        stage = c / self.k if self.k > 0.0 else math.nan
        if land is None:
            self.stage_jumps.append(
                JumpRecord(direction=direction, d=math.nan, d_before=cur.d,
                           force_before=cur.force, force_after=c / ENERGY_PER_FD,
                           contact_radius_before=rc0, contact_radius_after=0.0,
                           energy_before=e0, energy_after=-math.inf, dissipation=math.inf,
                           size=math.inf, stage=stage)
            )  # fmt: skip
            return None
        if self.slope(land) <= 0.0:
            raise NotConverged(UNSTABLE, f"jump landed on a state unstable with the spring (D = "
                                         f"{land.d:.4g})")  # fmt: skip
        rc1, _ = self.sys.contact_measures(land.h)
        e1 = self.combined(land, c)
        remeshed = self.remesher is not None and self.remesher.n_remesh != n_remesh0
        if e1 > e0 + ENERGY_TOL * max(1.0, abs(e0)) and not remeshed:
            # a descent only goes downhill: a landing above the start is no jump of this system
            # (on a rebuilt mesh the two energies differ by the meshes' discretizations)
            raise NotConverged(NOT_CONVERGED, f"jump at D = {cur.d:.4g} raised the combined "
                                              f"energy by {e1 - e0:.3g}")  # fmt: skip
        self.stage_jumps.append(
            JumpRecord(direction=direction, d=land.d, d_before=cur.d, force_before=cur.force,
                       force_after=land.force, contact_radius_before=rc0,
                       contact_radius_after=rc1, energy_before=e0, energy_after=e1,
                       dissipation=e0 - e1,
                       size=float(np.max(np.abs(land.u - cur.u))) if land.u.shape == cur.u.shape
                       else math.nan, stage=stage)
        )  # fmt: skip
        return land

    def _return(self, cur: SystemState, track: Track, direction: str) -> SystemState:
        """The stage back to its start from a state that landed beyond it, along the separated
        branch (held by the spring all the way: it is farther out than the start, where
        ``-k_D`` is smaller), so that the loop closes on the start's state."""
        gap = self.g0_min - cur.d
        gap0 = self.g0_min - self.d0
        n = max(1, math.ceil(math.log(gap / gap0) / math.log(1.0 + FAR_STEP)))
        for d in (self.g0_min - gap * (gap0 / gap) ** (np.arange(1, n + 1) / n))[:-1]:
            cur = self.advance(cur, float(d), track, direction)
        cur = self.advance(cur, self.d0, track, direction)
        if self.slope(cur) <= 0.0:
            raise NotConverged(UNSTABLE, "the spring does not hold the separated sphere back at "
                                         "the start")  # fmt: skip
        return cur

    def _next_target(self, cur: SystemState, s: float) -> float:
        sch = self.schedule
        if s > 0:
            i = int(np.searchsorted(sch, cur.d + 1e-12, side="right"))
            return float(sch[min(i, sch.size - 1)])
        below = sch[sch < cur.d - 1e-12]
        return float(below[-1]) if below.size else cur.d - self.d_d

    def walk(self, cur: SystemState, s: float, track: Track, direction: str,
             c_end: float | None = None) -> SystemState:  # fmt: skip
        """Walk D towards ``s`` (the schedule's points where they lie ahead), jumping at the
        control's folds: up to the schedule's end (``s > 0``), or down until the sphere is off
        the surface with the control at or below ``c_end`` (pinned there) or detached."""
        d_end = float(self.schedule[-1])

        def arrive(cur: SystemState, new: SystemState) -> SystemState | None:
            if c_end is None or new.d > self.d0:
                return None
            # back on the start's (separated) stretch, where c grows with D: the stage's start
            # is the state at c_end
            if self.control(new) < c_end < self.control(cur):
                new = self._root(cur, self.control(cur) - c_end, new, self.control(new) - c_end,
                                 c_end, direction)  # fmt: skip
            self._record(track, new, direction)
            return new

        while True:
            if s > 0 and cur.d >= d_end - 1e-12:
                return cur
            cur, d, ended = self.bisect(
                cur, [self._next_target(cur, s)], track, direction, self._step, arrive
            )
            if ended:
                return cur
            if d is None:
                continue
            # The control turns within the smallest step: jump at the fold's control, bounded
            # from the last stable state by the quadratic model c(D) ~ c_f - a (D - D_f)^2.
            c_jump = self.control(cur) + s * 0.5 * self.slope(cur) * abs(d - cur.d)
            land = self._jump(cur, c_jump, s, direction)
            if land is None:
                return cur  # detached under load control
            cur = land
            self._record(track, cur, direction)
            if c_end is not None and cur.d <= self.d0:
                return self._return(cur, track, direction)  # landed beyond the start

    # --- the whole cycle -----------------------------------------------------------------------
    def run(self) -> PathOutcome:
        app, ret = Track(), Track()
        tol, it = self.s.tol, self.s.max_descent_iter
        try:
            cur = self.sys.minimize(np.zeros(self.sys.n), self.schedule[0], tol, it)
            cur = self._settle(cur, "approach", "none")
            if self.k > 0.0 and self.slope(cur) <= 0.0:
                # A soft spring does not hold the sphere at the usual start: move it out until it
                # does, so that the cycle closes on the state it started from.
                far_d = start_distances(self.g0_min, float(self.schedule[0]))
                for k in range(far_d.size - 1, -1, -1):
                    far = self.sys.minimize(np.zeros(self.sys.n), far_d[k], tol, it)
                    if self.slope(far) > 0.0:
                        break
                # the walk in from there steps along the far distances, then the schedule
                self.schedule = np.concatenate([far_d[k:], self.schedule])
                cur = far
            self._record(app, cur, "approach")
            c0 = self.control(cur)
            self.d0 = cur.d
            if self.slope(cur) <= 0.0:
                # Load control (or a spring too soft even far out): the start is not held, the
                # sphere is pulled in at the start's control.
                cur = self._jump(cur, c0, 1.0, "approach")
                self._record(app, cur, "approach")
            cur = self.walk(cur, 1.0, app, "approach")
            if self.progress is not None:
                self.progress(1, 2)
            self._record(ret, cur, "retraction")
            self.n_iter -= cur.iterations  # the turning state is counted once
            cur = self.walk(cur, -1.0, ret, "retraction", c_end=c0 if self.k > 0.0 else None)
            if self.progress is not None:
                self.progress(2, 2)
            ok, msg, code = True, "", ""
        except NotConverged as exc:
            ok, code = False, NOT_CONVERGED
            msg = f"not converged near D = {self._last_d(app, ret):.4g}: {exc}"
        return PathOutcome(
            app, ret, self.stage_jumps, self.pressures, self.n_iter, self.max_res,
            self.n_bisect, ok, msg, [], self.n_snaps, code,
        )  # fmt: skip
