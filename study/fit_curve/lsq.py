"""Least squares and its 95% intervals: the numerical core both models' fits share.

Units contract: the scaled unknowns of :class:`study.fit_curve.model.Unknowns` in, SI intervals
out (through :meth:`~study.fit_curve.model.Unknowns.interval`). Residuals are in units of the
record's load scale.

The intervals are Jacobian-based (Wald): ``cov = s^2 (J^T J)^-1`` with ``J`` the misfit's
Jacobian at the optimum and ``s^2 = sum r^2 / (n - p)`` the residual variance, and a half-width of
``t_{0.975, n-p} sqrt(cov_ii)`` in the scaled unknowns (``ln w``, ``ln E*``: intervals
symmetric in the logarithm). This is honest where the misfit is close to quadratic over the
interval, which the piecewise branch assignment makes it (no jump inside the misfit), the noise
is independent between rows and the model holds; ``tests/test_fit_curve.py`` checks that the
intervals cover the truth in most of 20 noisy replicates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

__all__ = [
    "INTERVAL_METHOD",
    "Solution",
    "interval_jacobian",
    "solve",
    "wald_cov",
    "wald_halfwidths",
]

#: What the output says of its intervals.
INTERVAL_METHOD = (
    "Jacobian-based (Wald) 95% intervals: s^2 (J^T J)^-1 at the optimum (J by central "
    "differences over a step of 1e-3 in the scaled unknowns on the closed form) with the "
    "residual variance s^2 and Student's t on n - p degrees of freedom, in ln w and ln E*"
)
#: The least squares' stopping tolerances (relative change of the cost, the step, the gradient).
TOL = 1e-10
#: A start stops early (:func:`solve`'s ``far_rms``) once an iteration after the first
#: STALL_AFTER lowers the cost by less than STALL of itself.
STALL_AFTER = 3
STALL = 0.05
#: How a stopped start's message begins.
STOPPED = "stopped early"
#: Step of the intervals' Jacobian in the scaled unknowns (:func:`interval_jacobian`): a quarter
#: of a 1%-noise record's half-width in ln w.
JAC_STEP = 1e-3


@dataclass
class Solution:
    """The optimum ``x`` (scaled), its residuals and Jacobian, and whether it converged."""

    x: np.ndarray
    residual: np.ndarray
    jac: np.ndarray
    converged: bool
    message: str
    n_eval: int


def solve(fun, x0: np.ndarray, far_rms: float | None = None) -> Solution:
    """Minimise ``sum fun(x)^2`` from ``x0`` (trust-region reflective, 3-point Jacobian).

    With ``far_rms`` the search stops early once its misfit floor is clear: after
    :data:`STALL_AFTER` iterations, an iteration that lowers the cost by less than
    :data:`STALL` of itself while the rms residual still exceeds ``far_rms``. Such a start
    cannot come down to the noise at that pace (it would take tens of iterations more); its
    solution is not converged and its message starts with "stopped" (:data:`STOPPED`).

    Examples
    --------
    >>> s = solve(lambda x: np.array([x[0] - 1.0, 2.0 * (x[1] + 3.0)]), np.zeros(2))
    >>> np.round(s.x, 9).tolist(), s.converged
    ([1.0, -3.0], True)

    A misfit whose floor (rms 1) lies far above ``far_rms`` = 0.1 stops when it stalls:

    >>> f = lambda x: np.array([x[0] - 1.0, 1.0 + 1e-3 * x[0] ** 2, 1.0 + x[1] ** 4])
    >>> s = solve(f, np.array([3.0, 3.0]), far_rms=0.1)
    >>> s.converged, s.message.startswith(STOPPED)
    (False, True)
    """
    costs: list[float] = []

    def stall(intermediate_result):
        costs.append(float(intermediate_result.cost))
        if far_rms is None or len(costs) <= STALL_AFTER:
            return
        rms = math.sqrt(2.0 * costs[-1] / n_res[0])
        if rms > far_rms and costs[-2] - costs[-1] < STALL * costs[-1]:
            raise StopIteration

    x0 = np.asarray(x0, dtype=float)
    n_res = [np.asarray(fun(x0)).size]
    r = optimize.least_squares(
        fun, x0, jac="3-point", method="trf", x_scale="jac",
        ftol=TOL, xtol=TOL, gtol=TOL, max_nfev=400, callback=stall,
    )  # fmt: skip
    if r.status == -2:
        rms = math.sqrt(2.0 * float(r.cost) / n_res[0])
        msg = f"{STOPPED} after {len(costs)} iterations: rms {rms:.3g} settled above {far_rms:.3g}"
        return Solution(r.x, r.fun, r.jac, False, msg, int(r.nfev))
    return Solution(r.x, r.fun, r.jac, bool(r.status > 0), r.message, int(r.nfev))


def interval_jacobian(fun, x: np.ndarray, h: float = JAC_STEP) -> np.ndarray:
    """The misfit's central-difference Jacobian at ``x`` with the step ``h`` in the scaled
    unknowns, for the intervals.

    The least squares' own Jacobian takes steps of ~6e-6 (the 3-point rule's cube root of the
    machine epsilon). On a ripple of tens of folds some rows lie a hair from their branch's fold,
    where the load goes as the square root of the distance to it: over such a step their slope
    is without bound, and on (100, 0.02)'s 27 jumps the intervals came out +-0.0001% (w and
    E*) against errors of 0.25%. A step of :data:`JAC_STEP` (a quarter of a 1%-noise record's
    ~0.4% half-width in ln w) measures the misfit's slope over the interval itself: there the
    half-widths settle (w 1.57% and 1.44%, E* 0.431% and 0.431% at 1e-3 and 3e-3; 0.0012% and
    0.0009% at 1e-4), and on a smooth misfit the step does not matter.

    Examples
    --------
    >>> interval_jacobian(lambda x: np.array([2.0 * x[0], x[0] ** 2]), np.array([1.0])).ravel().tolist()
    [2.0, 2.0]
    """
    x = np.asarray(x, dtype=float)
    cols = []
    for j in range(x.size):
        up, dn = x.copy(), x.copy()
        up[j] += h
        dn[j] -= h
        cols.append((np.asarray(fun(up)) - np.asarray(fun(dn))) / (2.0 * h))
    return np.column_stack(cols)


def wald_halfwidths(sol: Solution) -> np.ndarray:
    """The 95% half-widths of the scaled unknowns (module docstring); inf where the Jacobian
    does not determine one (a flat direction: the data do not fix that unknown).

    Examples
    --------
    A straight line through 4 points: ordinary least squares by hand gives slope 0.8, intercept
    0.3, s^2 = 1.8 / 2, standard errors sqrt(0.9 (1/4 + 2.25/5)) = 0.7937 and sqrt(0.9 / 5) =
    0.4243, times t_{0.975, 2} = 4.303:

    >>> x = np.arange(4.0)
    >>> s = solve(lambda p: p[0] + p[1] * x - np.array([0.0, 2.0, 1.0, 3.0]), np.zeros(2))
    >>> np.round(wald_halfwidths(s), 3).tolist()
    [3.415, 1.825]
    """
    cov, t = wald_cov(sol.jac, sol.residual)
    return t * _sd(np.diag(cov))


def _sd(var: np.ndarray) -> np.ndarray:
    sd = np.sqrt(np.where(var > 0, var, np.nan))
    return np.where(np.isfinite(sd), sd, np.inf)


def wald_cov(jac: np.ndarray, residual: np.ndarray) -> tuple[np.ndarray, float]:
    """``(cov, t)``: the unknowns' covariance ``s^2 (J^T J)^-1`` and Student's 97.5% quantile on
    ``n - p`` degrees of freedom (inf entries where ``J`` has a flat direction).

    Examples
    --------
    >>> cov, t = wald_cov(np.array([[1.0], [1.0], [1.0]]), np.array([1.0, -1.0, 0.0]))
    >>> float(cov[0, 0]), round(t, 3)  # the mean of 3 values: s^2 / n = 1 / 3, t_{0.975, 2}
    (0.3333333333333333, 4.303)
    """
    n, p = jac.shape
    dof = n - p
    if dof <= 0:
        return np.full((p, p), np.inf), math.inf
    s2 = float(np.sum(residual**2)) / dof
    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return np.full((p, p), np.inf), float(stats.t.ppf(0.975, dof))
    return cov, float(stats.t.ppf(0.975, dof))
