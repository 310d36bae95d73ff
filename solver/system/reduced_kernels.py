"""Compiled inner loops of the radial Newton corrector in the coordinates ``z = L^-1 u``.

Units contract: gap-equation units, as :mod:`solver.system.axisym` (``u``, ``H``, ``D`` in eps;
``w = A P'(H)``); ``L`` is the lower Cholesky factor of the force compliance (``Cf = L L^T``) and
``c`` the lower Cholesky factor (row-major) of the active block ``K - shift I`` of the Hessian
``M = I + L^T W L`` (:mod:`solver.system.reduced_hessian`).

One Newton step solves ``M dz = -grad_z`` by conjugate gradients preconditioned with
``diag(K, I)^-1``.  A step costs a few passes over ``L``; in Python each pass came with a dozen
array temporaries and calls, which cost more than the arithmetic at a few hundred annuli, so the
loops live here; the matrix-vector products call BLAS through numba's ``np.dot``.
"""

from __future__ import annotations

import numba
import numpy as np

from solver.interaction.kernel import lj_all

# Status codes of :func:`newton_core` and :func:`pcg` (solver.status: FROM_KERNEL names them).
from solver.status import K_GAP_CLOSED as GAP_CLOSED
from solver.status import K_INDEFINITE as INDEFINITE
from solver.status import K_MAX_ITER as MAX_ITER
from solver.status import K_OK as OK
from solver.status import K_REFACTOR as REFACTOR


@numba.njit(cache=True, nogil=True)
def lower_mv(lo, x, out):
    """``out = L x`` (BLAS gemv over the whole square: at this size it beats a triangular loop).

    Examples
    --------
    With :func:`lower_tmv`, ``L^T x``:

    >>> lo, x, out, out_t = np.array([[1.0, 0.0], [2.0, 3.0]]), np.ones(2), np.empty(2), np.empty(2)
    >>> lower_mv(lo, x, out); lower_tmv(lo, x, out_t); out.tolist(), out_t.tolist()
    ([1.0, 5.0], [3.0, 3.0])
    """
    out[:] = np.dot(lo, x)


@numba.njit(cache=True, nogil=True)
def lower_tmv(lo, x, out):
    """``out = L^T x`` (its example: :func:`lower_mv`'s)."""
    out[:] = np.dot(lo.T, x)


#: Reassociation lets the triangular solves' dot products vectorize (4-8x at these sizes); no
#: assumption about NaN or infinity is made, and the result is that of any BLAS to round-off.
_FM = {"reassoc", "contract", "nsz", "arcp"}


@numba.njit(cache=True, nogil=True, fastmath=_FM)
def _forward(c, v):
    """``v = C^-1 v`` in place for a row-major lower triangular ``C``."""
    for j in range(v.shape[0]):
        row = c[j]
        acc = 0.0
        for k in range(j):
            acc += row[k] * v[k]
        v[j] = (v[j] - acc) / row[j]


@numba.njit(cache=True, nogil=True, fastmath=_FM)
def _backward(c, v):
    """``v = C^-T v`` in place for a row-major lower triangular ``C``."""
    for j in range(v.shape[0] - 1, -1, -1):
        v[j] = v[j] / c[j, j]
        vj = v[j]
        row = c[j]
        for k in range(j):
            v[k] -= row[k] * vj


@numba.njit(cache=True, nogil=True, fastmath=_FM)
def precondition(c, m, r, out):
    """``out = diag(C C^T, I)^-1 r`` for the active block's lower Cholesky factor ``C`` (row-major:
    both triangular solves then run along contiguous rows).

    Examples
    --------
    >>> out = np.empty(3)
    >>> precondition(np.array([[2.0, 0.0], [0.0, 1.0]]), 2, np.array([4.0, 1.0, 5.0]), out); out.tolist()
    [1.0, 1.0, 5.0]
    """
    out[:] = r
    head = out[:m]
    _forward(c, head)  # C y = r
    _backward(c, head)  # C^T x = y


@numba.njit(cache=True, nogil=True)
def hess_mv(lo32, w, t, tmp, out):
    """``out = M t = t + L^T (w * L t)`` with ``L`` in single precision (``tmp`` is workspace).

    Only the conjugate-gradient solves use it: half the memory traffic of the dominant
    matrix-vector products, and its relative error (~1e-7) is far below the inner tolerance; the
    gradient, the displacement and the stability certificate stay in double precision.

    Examples
    --------
    >>> lo = np.eye(2, dtype=np.float32)
    >>> out, tmp = np.empty(2), np.empty(2)
    >>> hess_mv(lo, np.array([1.0, -0.5]), np.array([1.0, 2.0]), tmp, out); out.tolist()
    [2.0, 1.0]
    """
    v = np.dot(lo32, t.astype(np.float32))
    for i in range(t.shape[0]):
        tmp[i] = w[i] * v[i]
    v = np.dot(lo32.T, tmp.astype(np.float32))
    for i in range(t.shape[0]):
        out[i] = t[i] + v[i]


@numba.njit(cache=True, nogil=True)
def precondition_active(g, n_pos, rc, xt, tc, r, out):
    """``out = M_A^-1 r`` for the active-set factor of :mod:`solver.system.reduced_hessian`:

        M_A^-1 = I - G^T Q^-1 G,     G = a E L,     Q = [[R, B], [B^T, -(I - C_N)]],

    ``G`` (single precision) holding the active annuli's rows of ``L`` (the ``n_pos`` repulsive
    ones first) scaled by ``a = sqrt(|w|)``, cut after the last active annulus' column (``L`` is
    lower triangular: the columns beyond are zero), ``R = rc rc^T``, ``xt = (rc^-1 B)^T`` and
    ``T = I - C_N + X^T X = tc tc^T`` (block elimination of ``Q``: ``Q [x; y] = [f; g]`` gives
    ``T y = X^T rc^-1 f - g`` and ``x = rc^-T (rc^-1 f - X y)``).

    Examples
    --------
    One repulsive annulus (``w = 3``) on an identity compliance: ``M = 1 + 3`` there.

    >>> g = np.array([[0.0, 3.0 ** 0.5]], dtype=np.float32); out = np.empty(2)
    >>> rc, xt, tc = np.array([[2.0]]), np.empty((0, 1)), np.empty((0, 0))
    >>> precondition_active(g, 1, rc, xt, tc, np.array([1.0, 8.0]), out)
    >>> np.round(out, 6).tolist()
    [1.0, 2.0]
    """
    k, m_a = g.shape
    f = np.empty(k, dtype=xt.dtype)  # the factor's precision (single where it only preconditions)
    f[:] = np.dot(g, r[:m_a].astype(np.float32))
    fp = f[:n_pos]
    _forward(rc, fp)
    y = -f[n_pos:]
    if n_pos > 0 and k > n_pos:  # (BLAS is not asked for empty products)
        y += np.dot(xt, fp)
    _forward(tc, y)
    _backward(tc, y)
    if n_pos > 0 and k > n_pos:
        fp -= np.dot(xt.T, y)
    _backward(rc, fp)
    f[n_pos:] = y
    v = np.dot(g.T, f.astype(np.float32))
    for i in range(m_a):
        out[i] = r[i] - v[i]
    for i in range(m_a, r.shape[0]):
        out[i] = r[i]


@numba.njit(cache=True, nogil=True)
def apply_precondition(pc, r, out):
    """``out = P^-1 r`` for either kind of factor ``pc`` (:meth:`ActiveFactor.kernel_args`):
    the prefix block (``diag(K, I)^-1``, :func:`precondition`) or the active set
    (:func:`precondition_active`)."""
    c, m, g, n_pos, rc, xt, tc = pc
    if g.shape[0] > 0:
        precondition_active(g, n_pos, rc, xt, tc, r, out)
    else:
        precondition(c, m, r, out)


@numba.njit(cache=True, nogil=True)
def pcg(lo32, pc, w, b, rtol, max_iter, x):
    """Solve ``M x = b`` by preconditioned conjugate gradients from ``x = 0`` (``pc``: the
    factor's :meth:`~solver.system.reduced_hessian.ActiveFactor.kernel_args`).

    Returns ``(status, iterations)``: :data:`OK`; :data:`REFACTOR` when ``max_iter`` iterations
    do not reach the relative residual ``rtol``; :data:`INDEFINITE` on a direction of non-positive
    curvature (proof that ``M`` is not positive definite).

    Examples
    --------
    >>> lo = np.eye(2, dtype=np.float32)
    >>> x = np.empty(2)
    >>> none = (np.empty((0, 0)), 0, np.empty((0, 0), np.float32), 0) + (np.empty((0, 0)),) * 3
    >>> status, its = pcg(lo, none, np.array([1.0, 3.0]), np.array([2.0, 4.0]), 1e-12, 10, x)
    >>> status == OK, np.allclose(x, [1.0, 1.0])
    (True, True)
    >>> pcg(lo, none, np.array([-2.0, 0.0]), np.array([1.0, 0.0]), 1e-12, 10, x)[0] == INDEFINITE
    True
    """
    n = b.shape[0]
    r = b.copy()
    y = np.empty(n)
    q = np.empty(n)
    mq = np.empty(n)
    tmp = np.empty(n)
    x[:] = 0.0
    apply_precondition(pc, r, y)
    q[:] = y
    ry = np.dot(r, y)
    stop = rtol * rtol * np.dot(b, b)
    for k in range(max_iter + 1):
        if np.dot(r, r) <= stop:
            return OK, k
        if k == max_iter:
            break
        hess_mv(lo32, w, q, tmp, mq)
        qmq = np.dot(q, mq)
        if qmq <= 0.0:
            return INDEFINITE, k
        a = ry / qmq
        for i in range(n):
            x[i] += a * q[i]
            r[i] -= a * mq[i]
        apply_precondition(pc, r, y)
        ry_new = np.dot(r, y)
        beta = ry_new / ry
        for i in range(n):
            q[i] = y[i] + beta * q[i]
        ry = ry_new
    return REFACTOR, max_iter


@numba.njit(cache=True, nogil=True)
def _step_limit(h, du):
    """Largest fraction (<= 1) of ``du`` that closes no gap by more than half (as
    :func:`solver.system.axisym.step_limit`)."""
    alpha = 1.0
    for i in range(h.shape[0]):
        if du[i] > 0.0:  # the gap H = g0 - D - u closes where u grows
            a = 0.5 * h[i] / du[i]
            if a < alpha:
                alpha = a
    return alpha


@numba.njit(cache=True, nogil=True)
def newton_core(
    lo, lo32, pc, g0, d, area, z, u, tol, max_iter, rtol_min, rtol_max, inner_max, res
):  # fmt: skip
    """Newton iterations on ``z`` (and ``u = L z``) at approach ``d``, in place.

    ``res`` is a length-1 array holding the last update's max norm (in: that of the previous
    call, ``inf`` at the start; out: the last one).  Returns ``(status, iterations)``:
    :data:`OK` when a full step (no step limitation) updated ``u`` by less than ``tol``;
    :data:`REFACTOR` when the inner solve needs more than ``inner_max`` iterations with this
    factor; :data:`INDEFINITE`, :data:`GAP_CLOSED` or :data:`MAX_ITER` otherwise.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> from solver.system.axisym import AxisymSystem
    >>> sys = AxisymSystem.of(seed_case("A2"))
    >>> pre, d = sys.prefix, -3.0
    >>> u = np.zeros(sys.n); z = pre.to_z(u); res = np.zeros(1)
    >>> fac = pre.factor(sys.area * sys.law(sys.gap(u, d))[1], certify=False)
    >>> status, its = newton_core(pre.lower, pre.lower32, fac.kernel_args(), sys.g0, d, sys.area, z, u, 1e-10, 30, 1e-6, 1e-2, 200, res)
    >>> status == OK, float(res[0]) < 1e-10
    (True, True)
    """
    n = z.shape[0]
    h = np.empty(n)
    p = np.empty(n)
    dp = np.empty(n)
    psi = np.empty(n)
    w = np.empty(n)
    f = np.empty(n)
    r = np.empty(n)
    dz = np.empty(n)
    du = np.empty(n)
    for it in range(1, max_iter + 1):
        hmin = np.inf
        for i in range(n):
            h[i] = g0[i] - d - u[i]
            hmin = min(hmin, h[i])
        if hmin <= 0.0:
            return GAP_CLOSED, it
        lj_all(h, p, dp, psi)
        for i in range(n):
            w[i] = area[i] * dp[i]
            f[i] = area[i] * p[i]
        lower_tmv(lo, f, r)
        for i in range(n):
            r[i] -= z[i]  # -grad_z = L^T A P - z
        # Forcing term: loose far from the solution, tight near it (quadratic convergence).
        rtol = min(rtol_max, max(rtol_min, res[0]))
        status, _k = pcg(lo32, pc, w, r, rtol, inner_max, dz)
        if status != OK:
            return status, it - 1
        lower_mv(lo, dz, du)
        alpha = _step_limit(h, du)
        step = 0.0
        for i in range(n):
            z[i] += alpha * dz[i]
            u[i] += alpha * du[i]
            step = max(step, abs(du[i]))
        res[0] = step
        if alpha == 1.0 and step < tol:
            return OK, it
    return MAX_ITER, max_iter
