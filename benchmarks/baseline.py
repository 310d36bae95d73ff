"""The benchmark's baseline: plain dense Newton with a numpy LU at every iteration, no predictor.

Units contract: as :mod:`solver.system.axisym` (gap-equation units); :func:`run_baseline`'s
inputs and record as :func:`solver.run.run_point`'s.

``benchmarks/bench_solver.py`` measures the production solver against it: the same physics,
solved the way a first implementation would, so that the speed-up is measured against something
real.  :class:`DenseLUSystem` wraps an :class:`~solver.system.axisym.AxisymSystem` and replaces
its corrector (everything else, energy descent at jumps, contact measures, is the wrapped
system's); :class:`BaselineFollower` is the path follower with Newton started from the previous
state and the branch test of that start (a step may move u by less than ``BASELINE_MOVE``).
Nothing of the production path knows of either.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sl

from solver.params import Scene
from solver.path.follower import PathFollower
from solver.path.track import schedule
from solver.record import assemble
from solver.result import Result
from solver.run import MODEL_AXISYM, as_scene, choose_model, radial_set_up, too_large
from solver.settings import Settings
from solver.status import MAX_ITER, UNSTABLE, NotConverged
from solver.system.axisym import AxisymSystem, State
from solver.system.descent import step_limit

_potrf = sl.lapack.dpotrf


class DenseLUSystem:
    """An :class:`AxisymSystem` whose Newton is dense LU Newton on the gap equation."""

    def __init__(self, base: AxisymSystem):
        self.base = base
        self.n = base.n

    def __getattr__(self, name):  # the wrapped system's energy, descent, measures, mesh
        return getattr(self.base, name)

    def newton(
        self, u0: np.ndarray, d: float, tol: float, max_iter: int, chol=None, bounds=None
    ) -> State:
        """Dense Newton on ``H = g0 - D - C P(H)`` with numpy LU at every iteration; stability is
        then checked by one Cholesky of the Hessian.  ``chol`` and ``bounds`` are ignored
        (nothing is reused; the follower tests the converged state)."""
        b = self.base
        c = b.op.compliance * b.area[None, :]
        h = b.gap(u0, d)
        eye = np.eye(b.n)
        for it in range(1, max_iter + 1):
            p, dp, _ = b.law(h)
            r = h - (b.g0 - d) + c @ p
            dh = np.linalg.solve(eye + c * dp[None, :], -r)
            alpha = step_limit(h, -dh)
            h = h + alpha * dh
            res = float(np.max(np.abs(dh)))
            if alpha == 1.0 and res < tol:
                u = b.g0 - d - h
                p, dp, psi = b.law(h)
                _chol, info = _potrf(b.hessian(dp), lower=0, clean=0, overwrite_a=1)
                if info != 0:
                    raise NotConverged(UNSTABLE, "converged to an unstable state")
                e = 0.5 * float(u @ (b.stiff @ u)) + float(b.area @ psi)
                return State(d, u, h, p, b.force(p), e, None, dp, it, res)
        raise NotConverged(MAX_ITER, f"no convergence in {max_iter} LU-Newton iterations")

    def tangent(self, s: State) -> np.ndarray:
        """No predictor: the step starts from the previous state."""
        return np.zeros(self.n)

    def predict(self, s: State, t: np.ndarray, step: float, history: list) -> np.ndarray:
        """Plain Newton from the previous state."""
        return s.x


#: Without a prediction a step is on the branch when it moves u by less than this (eps).
BASELINE_MOVE = 0.1


class BaselineFollower(PathFollower):
    """:class:`~solver.path.follower.PathFollower` with plain Newton from the previous state."""

    def _predict(self, cur, d):
        return cur.x, cur.u, 0.0, None

    def _off_branch(self, cur, new, u_pred, move) -> bool:
        return float(np.max(np.abs(new.u - cur.u))) >= BASELINE_MOVE


def run_baseline(params: Scene | dict, settings: Settings | dict | None = None) -> Result:
    """:func:`solver.run.run_point` on the radial mesh with the plain dense-Newton corrector
    (numpy LU every iteration, no predictor).  Same physics, slower.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> round(run_baseline(seed_case("A2")).pull_off_force, 4)
    0.6849
    """
    t0 = time.perf_counter()
    scene, scene2d = as_scene(params)
    if not isinstance(settings, Settings):
        settings = Settings.from_dict(settings)
    model, reason = choose_model(scene2d, settings)
    res, warnings, edges, _zone, resolution = radial_set_up(scene, settings)
    if model != MODEL_AXISYM or res.mesh_plan() is not None:
        raise ValueError("baseline: the dense-LU baseline exists for model = 'axisym' on the "
                         "uniform mesh only")  # fmt: skip
    refusal = too_large(scene, settings, reason, warnings, resolution, t0)
    if refusal is not None:
        return refusal
    system = DenseLUSystem(AxisymSystem.build(scene, edges))
    sched = schedule(res, settings.pressure_at)
    out = BaselineFollower(system, sched, settings, res.d_min_step, mu=scene.mu).run()
    return assemble(scene, MODEL_AXISYM, reason, out, sched, warnings, resolution, t0)
