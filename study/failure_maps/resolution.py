"""(b) The BEM's resolution needs: the change of ``F_c`` and ``W_d`` against ``refine = 2`` over ``(mu, xi1)``, and the cost of a run.

Units contract: as :mod:`study.failure_maps`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from solver.params import Scene
from solver.path.track import schedule
from solver.settings import Settings
from study.failure_maps.common import REFINE_TOL, UNDER_RESOLVED, logger, run

__all__ = [
    "CostMap",
    "CostModel",
    "RefinementMap",
    "cost_map",
    "fit_cost_model",
    "predicted_cost",
    "predicted_size",
    "refinement_map",
]


def predicted_size(scene: Scene, settings: Settings | None = None) -> tuple[int, int]:
    """Annuli and displacement steps a run would use, without running it.

    Examples
    --------
    Finer settings, more annuli and steps:

    >>> n1, m1 = predicted_size(Scene(5.0, 0.05, 1.0))
    >>> n2, m2 = predicted_size(Scene(5.0, 0.05, 1.0), Settings(refine=2.0))
    >>> n2 > n1 and m2 > m1
    True
    """
    settings = settings or Settings()
    res = settings.resolve(scene)
    n = res.uniform_edges().size - 1
    return int(n), int(schedule(res, settings.pressure_at).size)


@dataclass(frozen=True)
class CostModel:
    """``t = a n^p m mu^q`` seconds for ``n`` annuli, ``m`` displacement steps and Tabor ``mu``
    (least squares in log space).  Dense Newton steps cost O(n^2)-O(n^3), hence a free exponent
    ``p``; Newton iterations per step grow with mu (a stiffer, more abrupt edge), hence ``q``.

    Examples
    --------
    >>> float(CostModel(a=1e-6, p=2.0, q=1.0, n_fit=3, rms_log_error=0.0)(100, 10, 2.0))  # 1e-6 100^2 10 2
    0.2
    """

    a: float
    p: float
    q: float
    n_fit: int
    rms_log_error: float

    def __call__(self, n, m, mu) -> np.ndarray:
        n, m, mu = (np.asarray(v, float) for v in (n, m, mu))
        return self.a * n**self.p * m * mu**self.q

    def __str__(self) -> str:
        return (
            f"t = {self.a:.3g} s n_nodes^{self.p:.2f} n_steps mu^{self.q:.2f} (fit to "
            f"{self.n_fit} runs, rms error x{math.exp(self.rms_log_error):.2f})"
        )


def fit_cost_model(n_nodes, n_steps, mu, seconds) -> CostModel:
    """Fit :class:`CostModel` to measured runs (at least 3, with distinct ``n`` and ``mu``).

    Examples
    --------
    Times made by a known law are fitted back to it:

    >>> n, mu = np.array([50.0, 100.0, 200.0]), np.array([1.0, 2.0, 1.0])
    >>> fit = fit_cost_model(n, [10, 10, 10], mu, 1e-6 * n**2 * 10 * mu**1.5)
    >>> round(fit.p, 6), round(fit.q, 6)
    (2.0, 1.5)
    """
    n, m, u, t = (np.asarray(v, float).ravel() for v in (n_nodes, n_steps, mu, seconds))
    ok = np.isfinite(t) & (t > 0) & (n > 0) & (m > 0)
    n, m, u, t = n[ok], m[ok], u[ok], t[ok]
    if n.size < 3 or np.ptp(n) == 0:
        raise ValueError(f"need at least 3 runs with different mesh sizes, got {n.size}")
    A = np.column_stack([np.ones_like(n), np.log(n), np.log(u)])
    if np.ptp(u) == 0:  # one mu only: its exponent is not identifiable
        A = A[:, :2]
    y = np.log(t / m)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    rms = float(np.sqrt(np.mean((A @ coef - y) ** 2)))
    q = float(coef[2]) if coef.size > 2 else 0.0
    return CostModel(
        a=float(math.exp(coef[0])), p=float(coef[1]), q=q, n_fit=int(n.size), rms_log_error=rms
    )


def predicted_cost(scene: Scene, settings: Settings | None, model: CostModel) -> float:
    """Predicted seconds of a run (``inf`` where the mesh exceeds ``max_nodes``: refused).

    Examples
    --------
    A mesh over ``max_nodes`` is refused by the solver: its cost is infinite.

    >>> model = CostModel(a=1e-6, p=2.0, q=1.0, n_fit=3, rms_log_error=0.0)
    >>> predicted_cost(Scene(5.0, 0.05, 1.0), Settings(max_nodes=10), model)
    inf
    """
    settings = settings or Settings()
    n, m = predicted_size(scene, settings)
    return math.inf if n > settings.max_nodes else float(model(n, m, scene.mu))


@dataclass
class RefinementMap:
    """BEM results on a ``(mu, xi1)`` grid (arrays ``(n_mu, n_xi1)``) at several ``refine``.

    Examples
    --------
    :func:`refinement_map` makes one; ``change`` is against its finest ``refine``:

    >>> fc = {0.5: np.array([[0.61]]), 1.0: np.array([[0.6]])}
    >>> m = RefinementMap(np.array([1.0]), np.array([4.0]), 0.05, (0.5, 1.0), fc, fc, {}, {}, {}, {})
    >>> m.reference, m.change(0.5).round(6).tolist(), m.needs_refinement(0.5, tol=0.01).tolist()
    (1.0, [[0.016667]], [[True]])
    """

    mu: np.ndarray
    xi1: np.ndarray
    xi2: float
    refines: tuple[float, ...]
    fc: dict[float, np.ndarray]
    wd: dict[float, np.ndarray]
    wall_time_s: dict[float, np.ndarray]
    n_nodes: dict[float, np.ndarray]
    n_steps: dict[float, np.ndarray]
    under_resolved: dict[float, np.ndarray]
    cost: CostModel | None = None

    @property
    def reference(self) -> float:
        return max(self.refines)

    def change(self, refine: float, quantity: str = "fc") -> np.ndarray:
        """Relative change of ``fc`` or ``wd`` between ``refine`` and the finest level."""
        d = getattr(self, quantity)
        ref = d[self.reference]
        return np.abs(d[refine] - ref) / np.abs(ref)

    def needs_refinement(self, refine: float = 1.0, tol: float = REFINE_TOL) -> np.ndarray:
        """Where ``refine`` changes F_c by more than ``tol`` against the finest level."""
        return self.change(refine) > tol

    def table(self) -> str:
        lines = [
            f"{'mu':>5} {'xi1':>6} "
            + " ".join(f"{'dF_c(' + format(r, 'g') + ')':>10}" for r in self.refines[:-1])
            + " "
            + " ".join(f"{'dW_d(' + format(r, 'g') + ')':>10}" for r in self.refines[:-1])
            + " "
            + " ".join(f"{'t(' + format(r, 'g') + ') s':>9}" for r in self.refines)
            + "  under-resolved at refine"
        ]
        for i, mu in enumerate(self.mu):
            for j, x1 in enumerate(self.xi1):
                dfc = " ".join(f"{self.change(r)[i, j]:10.2e}" for r in self.refines[:-1])
                dwd = " ".join(f"{self.change(r, 'wd')[i, j]:10.2e}" for r in self.refines[:-1])
                tt = " ".join(f"{self.wall_time_s[r][i, j]:9.2f}" for r in self.refines)
                ur = ", ".join(f"{r:g}" for r in self.refines if self.under_resolved[r][i, j])
                lines.append(f"{mu:5.2g} {x1:6.3g} {dfc} {dwd} {tt}  {ur or '-'}")
        if self.cost is not None:
            lines.append(f"cost model: {self.cost}")
        return "\n".join(lines)


def refinement_map(
    mu: Sequence[float] = (1.0, 2.0),
    xi1: Sequence[float] = (5.0, 20.0),
    xi2: float = 0.1,
    refines: Sequence[float] = (0.5, 1.0, 2.0),
    delta_max: float = 1.0,
    log: Callable[[str], None] | None = None,
) -> RefinementMap:
    """Run the BEM at each ``refine`` on the ``mu x xi1`` grid (fixed ``xi2``).

    Cost grows fast with mu (cohesive zone ~ mu^-1.5) and xi1 (ripple wavelength ~ 1/xi1):
    measured, refine 2 at mu = 2, xi1 = 20 takes ~3 s, at mu = 3, xi1 = 5 ~46 s; keep the grid tiny.

    Examples
    --------
    Three runs (the fewest a cost model is fitted to), coarse enough for an example:

    >>> m = refinement_map(mu=(1.0,), xi1=(4.0,), xi2=0.05, refines=(0.3, 0.35, 0.5))
    >>> m.fc[0.3].shape, m.cost.n_fit
    ((1, 1), 3)
    """
    say = logger(log)
    refines = tuple(sorted(float(r) for r in refines))
    m_arr, x_arr = np.asarray(mu, float), np.asarray(xi1, float)
    shape = (m_arr.size, x_arr.size)

    def blank(dtype=float):
        return {
            r: np.full(shape, np.nan) if dtype is float else np.zeros(shape, dtype) for r in refines
        }

    fc, wd, tt, nn, ns = blank(), blank(), blank(), blank(), blank()
    ur = blank(bool)
    for r in refines:
        for i, m in enumerate(m_arr):
            for j, a in enumerate(x_arr):
                res = run(Scene(a, xi2, m, delta_max), Settings(refine=r))
                fc[r][i, j], wd[r][i, j] = res.pull_off_force, res.dissipated_energy
                tt[r][i, j] = res.wall_time_s
                nn[r][i, j] = res.resolution.get("n_nodes", np.nan)
                ns[r][i, j] = res.resolution.get("n_schedule", np.nan)
                ur[r][i, j] = bool(UNDER_RESOLVED & set(res.warning_codes))
                say(
                    f"refine {r:g} mu {m:g} xi1 {a:g}: F_c {res.pull_off_force:.5f}, "
                    f"{res.wall_time_s:.2f} s, {int(nn[r][i, j])} annuli"
                )
    mu_grid = np.broadcast_to(m_arr[:, None], shape)
    cost = fit_cost_model(
        np.concatenate([nn[r].ravel() for r in refines]),
        np.concatenate([ns[r].ravel() for r in refines]),
        np.concatenate([mu_grid.ravel() for _ in refines]),
        np.concatenate([tt[r].ravel() for r in refines]),
    )
    return RefinementMap(m_arr, x_arr, float(xi2), refines, fc, wd, tt, nn, ns, ur, cost)


@dataclass
class CostMap:
    """Predicted seconds of the automatic settings over a ``(mu, xi1)`` grid at one ``xi2``, and
    where ``refine = 2`` would be refused by ``max_nodes`` (arrays ``(n_mu, n_xi1)``).

    Examples
    --------
    :func:`cost_map` makes one from a refinement map's cost model:

    >>> CostMap(np.array([1.0]), np.array([5.0]), 0.1, np.array([[2.0]]), np.array([[False]])).seconds.shape
    (1, 1)
    """

    mu: np.ndarray
    xi1: np.ndarray
    xi2: float
    seconds: np.ndarray
    refine2_refused: np.ndarray


def cost_map(
    m: RefinementMap, mu: Sequence[float] | None = None, xi1: Sequence[float] | None = None
) -> CostMap:
    """The refinement map's cost model extrapolated over a wider ``(mu, xi1)`` range.

    Parameters
    ----------
    m : RefinementMap
        With its fitted :attr:`RefinementMap.cost` (not None).
    mu, xi1 : sequence of float, optional
        The grid (default: 40 log-spaced values each over mu 0.7-3 and xi1 2-60).

    Returns
    -------
    CostMap

    Examples
    --------
    >>> m = RefinementMap(np.array([1.0]), np.array([5.0]), 0.1, (1.0,), {}, {}, {}, {}, {}, {})
    >>> cost_map(m)
    Traceback (most recent call last):
    ValueError: the refinement map has no fitted cost model
    """
    if m.cost is None:
        raise ValueError("the refinement map has no fitted cost model")
    mus = np.geomspace(0.7, 3.0, 40) if mu is None else np.asarray(mu, float)
    xs = np.geomspace(2.0, 60.0, 40) if xi1 is None else np.asarray(xi1, float)
    auto, fine = Settings(), Settings(refine=2.0)
    seconds = np.array(
        [[predicted_cost(Scene(a, m.xi2, u), auto, m.cost) for a in xs] for u in mus]
    )
    refused = np.array(
        [[predicted_size(Scene(a, m.xi2, u), fine)[0] > auto.max_nodes for a in xs] for u in mus]
    )
    return CostMap(mus, xs, m.xi2, seconds, refused)
