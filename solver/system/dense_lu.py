"""The benchmark's baseline: plain dense Newton with a numpy LU at every iteration, no predictor.

Units contract: as :mod:`solver.system.axisym` (gap-equation units).

Only ``benchmarks/bench_solver.py`` uses it (through :func:`solver.run.run_baseline`): the same
physics as the production corrector, solved the way a first implementation would, so that the
benchmark's speed-up is measured against something real.  It wraps an
:class:`~solver.system.axisym.AxisymSystem` and replaces its corrector; everything else (energy
descent at jumps, contact measures) is the wrapped system's.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl

from solver.status import MAX_ITER, UNSTABLE, NotConverged
from solver.system.axisym import AxisymSystem, State
from solver.system.descent import step_limit

_potrf = sl.lapack.dpotrf


class DenseLUSystem:
    """An :class:`AxisymSystem` whose Newton is dense LU Newton on the gap equation."""

    #: plain Newton from the previous state; the path follower's branch test asks for a small move
    predicts = False

    def __init__(self, base: AxisymSystem):
        self.base = base
        self.n = base.n

    def __getattr__(self, name):  # the wrapped system's energy, descent, measures, mesh
        return getattr(self.base, name)

    def newton(self, u0: np.ndarray, d: float, tol: float, max_iter: int, chol=None) -> State:
        """Dense Newton on ``H = g0 - D - C P(H)`` with numpy LU at every iteration; stability is
        then checked by one Cholesky of the Hessian.  ``chol`` is ignored (nothing is reused)."""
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
