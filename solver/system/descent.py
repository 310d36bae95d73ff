"""Line-search pieces shared by the radial and the 2D systems' Newton and energy descents.

Units contract: gap-equation units (``H`` and ``u`` in eps); energies as the caller's.
"""

from __future__ import annotations

import numpy as np

from solver.status import STALLED, NotConverged
from solver.system.reduced_kernels import _step_limit

__all__ = ["backtrack", "step_limit"]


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
