"""Newton, the tangent, the descents' steps and the stability certificate of large radial meshes,
in the displacement ``u`` with the compressed (HODLR) stiffness (:mod:`solver.system.hodlr`).

Units contract: gap-equation units, as :mod:`solver.system.axisym` (``u``, ``H``, ``D`` in eps;
``w = A P'(H)`` in the stiffness' units).

Why: with many ring contacts on the JKR side nearly every annulus of a few thousand is in a contact
or a cohesive zone, and the active-set factor of the Hessian (:mod:`solver.system.reduced_hessian`)
costs ``k^3 / 3`` with ``k`` close to the mesh; the descents' shifted factorizations are dense
too.  Here the Hessian ``S + W`` is factorized in HODLR form (the stiffness compressed once per
mesh, the weights on the leaves), which costs ``O(n r^2 log^2 n)``:

- Newton solves with a fresh factor at the iterate, then with the same one while a step shrinks
  the update fourfold or more (chord steps: a solve costs a twentieth of a factorization), and
  takes exact Newton steps (conjugate gradients on the dense ``S + W``, preconditioned with the
  factor) where a fresh factor's steps contract slowly (within the compression's error of a fold);
- the gradient and the energy are exact (dense), so the equilibria are those of the dense
  operator: only the iteration's path differs;
- a state is accepted once the factorization of ``S~ + W - (err + margin) I`` succeeds (the
  compression's error counted, :meth:`solver.system.hodlr.Hodlr.factor`); where it fails (a state
  within that of a fold) the exact test, the dense active-set certificate, decides.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
from scipy.linalg.blas import dsymv, ssymv

from solver.status import (
    GAP_CLOSED,
    INDEFINITE,
    MAX_ITER,
    OK,
    SLOW,
    STALLED,
    TANGENT_FAILED,
    UNSTABLE,
    NotConverged,
)
from solver.system.descent import step_limit
from solver.system.hodlr import Hodlr, HodlrFactor

#: From this many annuli on, a radial system works in ``u`` with the HODLR factorization: below
#: it the dense factors are cheaper (measured: docs/solver.md, the ring contacts' table).
N_HODLR = 500
#: Each off-diagonal block of the compressed stiffness is within this fraction of the lower bound
#: ``1 / max_i sum_j Cf_ij`` of ``lambda_min(S)`` (Frobenius norm): over the bisection's levels the
#: error is then ~5e-4 of it, no more than the active-set certificate's tail (``CERT_TAIL`` of
#: ``M``'s spectrum, :mod:`solver.system.reduced_hessian`) costs.
HODLR_TOL = 1e-4
#: Conjugate-gradient iterations after which a preconditioning factor is rebuilt, and the most a
#: fresh one may take (its preconditioned spectrum is within ~1e-3 of one: two or three do).
INNER_MAX = 6
FRESH_MAX = 50
#: Newton's direct steps give way to exact ones (conjugate gradients) once a full step shrinks by
#: less than this factor: linear convergence, the compression's error no longer small against
#: the Hessian's lowest eigenvalue.
SLOW_CONTRACTION = 0.25


class CompressedSteps:
    """The large mesh's Newton, tangent and descent steps (mixed into
    :class:`solver.system.axisym.AxisymSystem`, which decides by :data:`N_HODLR`)."""

    @cached_property
    def hodlr(self) -> Hodlr:
        """The compressed stiffness of this mesh (formed on first use)."""
        lam_low = 1.0 / float(np.max(np.sum(self.compliance, axis=1)))  # Perron-Frobenius
        return Hodlr.compress(self.stiff, HODLR_TOL * lam_low)

    @cached_property
    def stiff32(self) -> np.ndarray:
        """``S`` in single precision, column-major: the conjugate gradients' products only (the
        gradient and the energy stay in double precision)."""
        return self.stiff.T.astype(np.float32, order="F")

    def stiff_mv(self, u: np.ndarray) -> np.ndarray:
        """``S u`` in double precision from ``S``'s upper triangle (a symmetric product reads
        half the matrix: 2.5 against 4.0 ms for a general one at 3566 annuli, measured; the
        operator's ``S`` is the transpose of a column-major array, so no copy is made).

        The last product is kept: the descent's line search takes the energy at the iterate
        whose gradient the next iteration forms, and Newton's gradient at the converged state
        is the certified state's energy's product (the same ``u`` to the bit: the same numbers
        returned, one product instead of two)."""
        last = self.__dict__.get("_su_last")
        if last is not None and np.array_equal(last[0], u):
            return last[1].copy()
        su = dsymv(1.0, self.stiff.T, u, lower=0)
        self._su_last = (np.array(u, dtype=float), su)
        return su.copy()

    def _hess_mv(self, w: np.ndarray, v: np.ndarray) -> np.ndarray:
        return ssymv(1.0, self.stiff32, v.astype(np.float32), lower=0).astype(float) + w * v

    def _pcg_u(
        self, w: np.ndarray, b: np.ndarray, fac: HodlrFactor, rtol: float, max_iter: int
    ) -> tuple[np.ndarray | None, str]:
        """``(S + W)^-1 b`` by conjugate gradients preconditioned with ``fac``: ``(x, OK)``;
        ``(None, SLOW)`` when ``max_iter`` iterations do not reach ``rtol``; ``(None,
        INDEFINITE)`` on a direction of non-positive curvature (``S + W`` is then not positive
        definite)."""
        # (scipy's cg would not report a direction of non-positive curvature, the proof of
        # indefiniteness that Newton and the descents act on: reduced_kernels.pcg's loop, in u)
        x = np.zeros_like(b)
        r = b.copy()
        y = fac.solve(r)
        q = y.copy()
        ry = float(r @ y)
        stop = rtol * rtol * float(b @ b)
        for _ in range(max_iter + 1):
            if float(r @ r) <= stop:
                return x, OK
            mq = self._hess_mv(w, q)
            qmq = float(q @ mq)
            if qmq <= 0.0:
                return None, INDEFINITE
            a = ry / qmq
            x += a * q
            r -= a * mq
            y = fac.solve(r)
            ry_new = float(r @ y)
            q = y + (ry_new / ry) * q
            ry = ry_new
        return None, SLOW

    def _newton_u(self, u0: np.ndarray, d: float, tol: float, max_iter: int, chol) -> object:
        """:meth:`AxisymSystem.newton` on a large mesh (module docstring).

        The steps solve with a factor directly: a fresh one at the start (``chol``, the previous
        state's factor, is not used: as a chord's first factor, at another D, it moved W_d by 1e-4
        at (50, 0.4, mu = 10), a different path near the jumps), then the same one while a step
        shrinks the update by :data:`SLOW_CONTRACTION` or more (a chord iteration: a solve costs a
        twentieth of a factorization), else a fresh one at the iterate.  A fresh factor's error (the compression's, ~5e-5 of the step at a stable state, ``err /
        lambda_min(S + W)``) slows Newton's quadratic convergence by as little, and the gradient
        is exact, so the fixed point is the dense operator's.  Where a fresh factor's steps
        contract slowly all the same (a state near a fold, where ``lambda_min`` approaches
        ``err``), the steps become exact Newton steps: conjugate gradients on the dense ``S + W``
        preconditioned with the factor.
        """
        from solver.system.axisym import H_START_MIN, INNER_RTOL, INNER_RTOL_MAX

        u = np.array(u0, dtype=float)
        h = self.gap(u, d)
        low = h < H_START_MIN
        if np.any(low):
            u[low] -= H_START_MIN - h[low]
        fac = None  # (a fresh factor at the start: the last state's is at another D)
        fresh = False
        exact = False  # whether the steps are exact Newton steps (conjugate gradients)
        res = np.inf
        for it in range(1, max_iter + 1):
            h = self.gap(u, d)
            if h.min() <= 0.0:
                raise NotConverged(GAP_CLOSED, "gap closed")
            p, dp, _psi = self.law(h)
            w = self.area * dp
            if fac is None:
                fac = self.hodlr.factor(w)
                if fac is None:
                    raise NotConverged(INDEFINITE, "Hessian indefinite")
                fresh = True
            grad = self.stiff_mv(u) - self.area * p
            if exact:
                rtol = min(INNER_RTOL_MAX, max(INNER_RTOL, res))
                du, status = self._pcg_u(w, -grad, fac, rtol, FRESH_MAX)
                if status == INDEFINITE:
                    raise NotConverged(INDEFINITE, "Hessian indefinite")
                if status != OK:
                    raise NotConverged(STALLED, "inner solve stalled")
            else:
                du = -fac.solve(grad)
            alpha = step_limit(h, du)
            u += alpha * du
            res, last = float(np.max(np.abs(du))), res
            if alpha == 1.0 and res < tol:
                return self._certified(u, None, d, fac, it + 1, res)
            if res > SLOW_CONTRACTION * last:
                if fresh and alpha == 1.0 and it >= 3:
                    exact = True
                fac = None  # refactor at the next iterate
            fresh = False
        raise NotConverged(
            MAX_ITER, f"no convergence in {max_iter} Newton iterations (last update {res:.2e})"
        )

    def _certify_u(self, w: np.ndarray) -> HodlrFactor:
        """The certified factor at weights ``w``, else :class:`NotConverged` (unstable)."""
        fac = self.hodlr.factor(w, certify=True)
        if fac is not None:
            return fac
        # Within the compression's error of a fold: the exact (dense active-set) test decides.
        if self.prefix.factor(w, certify=True) is None:
            raise NotConverged(UNSTABLE, "converged to an unstable state")
        return self._preconditioner(w)

    def _preconditioner(self, w: np.ndarray) -> HodlrFactor | None:
        """The factor of ``S~ + W``, or of ``S~ + W + 2 err I`` where that fails: a state the dense
        certificate proved stable may lie within the compression's error of a fold, and a factor
        shifted by that error still preconditions."""
        return self.hodlr.factor(w) or self.hodlr.factor(w + 2.0 * self.hodlr.err)

    def _tangent_u(self, s) -> np.ndarray:
        """:meth:`AxisymSystem.tangent` on a large mesh: ``(S + W) t = -w``."""
        from solver.system.axisym import TANGENT_RTOL

        w = self.area * s.dp
        fac = s.chol if isinstance(s.chol, HodlrFactor) else None
        t, status = (
            (None, SLOW) if fac is None else self._pcg_u(w, -w, fac, TANGENT_RTOL, INNER_MAX)
        )
        if status != OK:
            s.chol = self._preconditioner(w)
            if s.chol is None:
                raise NotConverged(TANGENT_FAILED, "tangent solve failed (indefinite)")
            t, status = self._pcg_u(w, -w, s.chol, TANGENT_RTOL, FRESH_MAX)
            if status != OK:
                raise NotConverged(TANGENT_FAILED, f"tangent solve failed ({status})")
        return t

    def _convex_step_u(
        self, dp: np.ndarray, grad: np.ndarray, fac: HodlrFactor | None
    ) -> tuple[np.ndarray | None, HodlrFactor | None]:
        """The descent's Newton step where ``S + W`` is positive definite (else None), and the
        factor to keep.

        The factor is fresh at every iterate (``fac``, the last one's, is not tried, unlike on
        the dense path): at (30, 0.4, mu = 20) it preconditioned the step within
        :data:`INNER_MAX` iterations 124 times of 737, and its 613 failures cost 4291 products
        with ``S`` (1.3 s of a 17.7 s cycle) against the 124 fresh factors it saved."""
        w = self.area * dp
        fresh = self.hodlr.factor(w)
        if fresh is None:
            return None, None
        step, status = self._pcg_u(w, -grad, fresh, 1e-10, FRESH_MAX)
        if status != OK:
            return None, fresh
        return (step if float(grad @ step) < 0.0 else None), fresh

    def _shifted_step_u(
        self, dp: np.ndarray, grad: np.ndarray, tau: float
    ) -> tuple[np.ndarray, float, bool]:
        """The descent's shifted step (:meth:`AxisymSystem._shifted_step`) from the compressed
        factorization of ``S~ + W + tau I``: the first of ``tau, 4 tau, ...`` that factorizes
        and gives a descent direction.  The unshifted step is not tried: the convex step has
        failed, so the exact Hessian is not (or barely) positive definite, which a shift below
        the compression's error cannot tell (measured: a descent at (50, 0.4, mu = 10) took
        500 unshifted steps of 30-80 eps along the soft mode and did not converge)."""
        w = self.area * dp
        tau = max(tau, 2.0 * self.hodlr.err)
        while True:
            shifted = self.hodlr.factor(w + tau)
            if shifted is not None:
                step = -shifted.solve(grad)
                # (a shift beyond the stiffness' own scale makes the step a gradient step)
                if float(grad @ step) < 0.0 or tau > 1e6 * self.scale:
                    return step, tau, True
            tau *= 4.0
