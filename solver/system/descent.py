"""Line-search pieces shared by the radial and the 2D systems' Newton and energy descents.

Units contract: gap-equation units (``H`` and ``u`` in eps); energies as the caller's.
"""

from __future__ import annotations

import numpy as np

from solver.status import STALLED, NotConverged
from solver.system.reduced_kernels import _step_limit

__all__ = ["backtrack", "first_possible_shift", "provably_indefinite", "step_limit"]


def step_limit(h: np.ndarray, du: np.ndarray) -> float:
    """Largest fraction (<= 1) of the update ``du`` that closes no gap by more than half: the
    H^-9 wall is stiff, and a full Newton step far from the solution can cross H = 0.  (The
    compiled loop of the radial Newton: the continuation's correctors call this ~20,000 times a
    curve, where numpy's half-dozen temporaries cost more than the arithmetic.)

    Examples
    --------
    >>> step_limit(np.array([1.0, 2.0]), np.array([0.1, 3.0]))  # the second gap would close
    0.3333333333333333
    """
    return float(_step_limit(np.ascontiguousarray(h, dtype=float),
                             np.ascontiguousarray(du, dtype=float)))  # fmt: skip


def backtrack(
    energy, x: np.ndarray, direction: np.ndarray, d: float, e: float, slope: float, alpha: float,
    local: bool,
) -> tuple[float, float]:  # fmt: skip
    """Armijo backtracking of ``energy(x + alpha direction, d)``: returns ``(alpha, energy)``.

    ``local`` trusts the full step: near a minimum the energy change of a Newton step is below
    round-off, as in any Newton-type minimizer.

    Examples
    --------
    >>> energy = lambda x, d: float((x[0] - 1.0) ** 2)
    >>> backtrack(energy, np.zeros(1), np.array([4.0]), 0.0, 1.0, -8.0, 1.0, False)  # the step overshoots: halved
    (0.25, 0.0)
    """
    e_new = energy(x + alpha * direction, d)
    if local:
        return alpha, e_new
    while alpha > 1e-12:
        if e_new <= e + 1e-4 * alpha * slope:
            return alpha, e_new
        alpha *= 0.5
        e_new = energy(x + alpha * direction, d)
    raise NotConverged(STALLED, "energy descent stalled")


def provably_indefinite(hess: np.ndarray, v: np.ndarray | None, tau: float = 0.0) -> bool:
    """Whether ``hess + tau I`` has a negative eigenvalue beyond what rounding can hide.

    The Rayleigh quotient ``theta`` of ``v`` bounds the lowest eigenvalue from above, so where
    ``tau + theta < -margin`` the Cholesky factorization fails (Demmel: one that succeeds factors
    ``A + dA`` with ``||dA|| <= (n + 1)^2 u ||A||``; the margin is twice that, with the row-sum
    norm).  ``v``: a vector near the lowest mode; None: nothing is known (False).

    Examples
    --------
    >>> hess = np.diag([1.0, -3.0])
    >>> provably_indefinite(hess, np.array([0.0, 1.0]), 2.0), provably_indefinite(hess, None, 2.0)
    (True, False)
    """
    if v is None or not np.any(v):
        return False
    theta = float(v @ (hess @ v)) / float(v @ v)
    n = hess.shape[0]
    norm = float(np.max(np.sum(np.abs(hess), axis=1)))
    return bool(tau + theta < -2.0 * (n + 1) ** 2 * np.finfo(float).eps * (norm + tau))


def first_possible_shift(hess: np.ndarray, v: np.ndarray | None, tau: float) -> float:
    """The first of ``tau, 4 tau, 16 tau, ...`` (``tau > 0``) for which ``hess + tau I`` is not
    :func:`provably_indefinite`: the shifts before it would fail, so skipping them leaves the
    descent's sequence of shifts, hence its steps, as they were.  ``v``: a vector near the lowest
    mode (the last shifted step, which that mode dominates).

    Examples
    --------
    >>> round(first_possible_shift(np.diag([1.0, -3.0]), np.array([0.0, 1.0]), 0.01), 6)
    10.24
    """
    while provably_indefinite(hess, v, tau):
        tau *= 4.0
    return tau
