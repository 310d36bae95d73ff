"""Where methods fail: maps of the analytic model's error, of the BEM's resolution needs, and of the
surrogate's held-out error against its own uncertainty.

Units contract
--------------
Pull-off forces ``F_c`` in units of ``3 pi R w`` (positive; JKR smooth sphere 1/2), dissipated
energies ``W_d`` in units of ``3 pi w c_r^2``; scenes ``(xi1, xi2, mu)`` dimensionless
(:mod:`solver.params`), ``delta_max`` in ``c_r^2 / R``.  Errors and changes are relative,
``|a - b| / |b|``.  Contact fractions are the share of the disc inside the contact radius where
the surfaces are within the repulsive range (``solver.path.contact_measures``); 1 is full contact.
Predicted costs are seconds on one thread.

Three maps
----------
(a) :func:`analytic_error_map`: ``|F_c,Guduru - F_c,BEM| / F_c,BEM`` over ``(xi1, xi2)`` at one
    ``mu``, with the flags of the monotonicity (12) and jump-to-contact (13) conditions, and the
    BEM's contact fraction at ``delta_max`` marking where the contact is partial.
    :func:`analytic_verdict` checks one scene: Guduru's validity flag against the BEM's contact.
(b) :func:`refinement_map`: the relative change of ``F_c`` and ``W_d`` between ``refine = 1`` (the
    automatic settings) or ``refine = 0.5`` (the sweep presets' cheap setting) and ``refine = 2``
    over ``(mu, xi1)``, and the predicted cost of the automatic settings (:func:`predicted_cost`,
    a power law fitted to the map's own runs; over a wider range :func:`cost_map`).
(c) :func:`surrogate_holdout`: the surrogate at held-out scenes against fresh BEM runs, as
    z-scores in the GP's own (log) space, with its extrapolation flag.

The numbers only: :mod:`study.plots.failure_maps` draws the three maps.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from solver.params import Scene
from solver.path.track import schedule
from solver.reference import analytic_cycle, guduru_validity
from solver.result import Result
from solver.run import run_point
from solver.settings import Settings
from solver.status import UNDER_RESOLVED_RIPPLE, UNDER_RESOLVED_ZONE
from solver.threads import single_thread
from study.surrogate.eval import Z95

__all__ = [
    "FULL_CONTACT",
    "AnalyticMap",
    "CostMap",
    "CostModel",
    "Holdout",
    "RefinementMap",
    "Verdict",
    "analytic_error_map",
    "analytic_verdict",
    "contact_fraction_at_max",
    "cost_map",
    "fit_cost_model",
    "predicted_cost",
    "predicted_size",
    "refinement_map",
    "surrogate_holdout",
]

#: Contact fraction at delta_max above which the contact counts as full.  A full disc on the radial
#: mesh reads 0.97-1.0 (the edge annulus is partly open); ring contact in the troughs of A4 reads
#: ~0.3-0.6, so 0.9 separates the two with margin on both sides.
FULL_CONTACT = 0.9
#: A relative change of F_c above this between a setting and refine 2 means "needs refinement".
REFINE_TOL = 0.01
#: The warnings that mark a run under-resolved (:mod:`solver.status` codes).
UNDER_RESOLVED = frozenset({UNDER_RESOLVED_ZONE, UNDER_RESOLVED_RIPPLE})

DEFAULT_XI1 = tuple(float(x) for x in np.geomspace(3.0, 50.0, 5))
DEFAULT_XI2 = (-0.15, 0.05, 0.25, 0.45)
DEFAULT_MU = 1.6  # the seed's A4 (mu = 1.6) lies inside the default map


def _say(log):
    return log or (lambda _msg: None)


def _run(scene: Scene, settings: Settings) -> Result:
    with single_thread():
        return run_point(scene, settings)


# --- (a) the analytic model -----------------------------------------------------------------------


def contact_fraction_at_max(result: Result) -> float:
    """The BEM's contact fraction at the deepest approach (last approach state; NaN if failed)."""
    if not result.converged or len(result.approach) == 0:
        return math.nan
    return float(result.approach.contact_fraction[-1])


@dataclass(frozen=True)
class Verdict:
    """Guduru's validity flag for a scene next to what the BEM shows.

    ``partial`` is the BEM's verdict (contact fraction at ``delta_max`` below
    :data:`FULL_CONTACT`); ``consistent`` is True when Guduru's flag agrees with it (not valid where
    partial, valid where full).
    """

    xi1: float
    xi2: float
    mu: float
    valid: bool
    reason: str
    contact_fraction: float
    partial: bool
    consistent: bool
    fc_bem: float
    fc_guduru: float
    rel_error: float

    @property
    def guduru_applies(self) -> bool:
        """The tool's verdict on Guduru's result for this scene: the a-priori conditions (12)/(13)
        must hold *and* the BEM must show full contact.  Conditions (12)/(13) alone are too
        permissive near Johnson's limit with a finite-range law (see the strict xfail in
        tests/test_failure_maps.py), so the BEM's contact has the last word."""
        return bool(self.valid and not self.partial)

    @property
    def message(self) -> str:
        g = "valid" if self.valid else "NOT valid"
        c = "partial" if self.partial else "full"
        verdict = "applies" if self.guduru_applies else "OUTSIDE its validity"
        return (
            f"Guduru {g} ({self.reason}); BEM contact {c} (fraction {self.contact_fraction:.2f} at "
            f"delta_max); F_c Guduru {self.fc_guduru:.3f} vs BEM {self.fc_bem:.3f} "
            f"({100 * self.rel_error:.0f}% off): Guduru's result {verdict}"
        )


def analytic_verdict(
    scene: Scene, settings: Settings | None = None, result: Result | None = None
) -> Verdict:
    """Run (or take) the BEM for ``scene`` and compare Guduru's validity flag with its contact."""
    r = result if result is not None else _run(scene, settings or Settings())
    frac = contact_fraction_at_max(r)
    v = guduru_validity(scene.xi1, scene.xi2)
    cyc = analytic_cycle(scene.xi1, scene.xi2, scene.delta_max)
    partial = bool(frac < FULL_CONTACT)
    fc = r.pull_off_force
    return Verdict(
        xi1=scene.xi1,
        xi2=scene.xi2,
        mu=scene.mu,
        valid=v.valid,
        reason=v.reason,
        contact_fraction=frac,
        partial=partial,
        consistent=bool(v.valid != partial),
        fc_bem=fc,
        fc_guduru=cyc.pull_off_force,
        rel_error=abs(cyc.pull_off_force - fc) / fc if fc and math.isfinite(fc) else math.nan,
    )


@dataclass
class AnalyticMap:
    """Guduru against the BEM on a ``(xi2, xi1)`` grid at one ``mu`` (arrays ``(n_xi2, n_xi1)``)."""

    mu: float
    xi1: np.ndarray
    xi2: np.ndarray
    fc_bem: np.ndarray
    fc_guduru: np.ndarray
    wd_bem: np.ndarray
    wd_guduru: np.ndarray
    contact_fraction: np.ndarray
    valid: np.ndarray
    monotonic: np.ndarray
    jump: np.ndarray
    wall_time_s: np.ndarray
    settings: dict = field(default_factory=dict)

    @property
    def rel_error(self) -> np.ndarray:
        """``|F_c,Guduru - F_c,BEM| / F_c,BEM``."""
        return np.abs(self.fc_guduru - self.fc_bem) / self.fc_bem

    @property
    def partial(self) -> np.ndarray:
        return self.contact_fraction < FULL_CONTACT

    def table(self) -> str:
        lines = [
            f"{'xi1':>7} {'xi2':>6} {'F_c BEM':>8} {'Guduru':>8} {'rel err':>8} {'contact':>8} "
            f"{'(12)':>5} {'(13)':>5} {'valid':>6}"
        ]
        for i, x2 in enumerate(self.xi2):
            for j, x1 in enumerate(self.xi1):
                lines.append(
                    f"{x1:7.3g} {x2:6.3g} {self.fc_bem[i, j]:8.4f} {self.fc_guduru[i, j]:8.4f} "
                    f"{self.rel_error[i, j]:8.3f} {self.contact_fraction[i, j]:8.2f} "
                    f"{'yes' if self.monotonic[i, j] else 'no':>5} "
                    f"{'yes' if self.jump[i, j] else 'no':>5} "
                    f"{'yes' if self.valid[i, j] else 'NO':>6}"
                )
        return "\n".join(lines)


def analytic_error_map(
    mu: float = DEFAULT_MU,
    xi1: Sequence[float] = DEFAULT_XI1,
    xi2: Sequence[float] = DEFAULT_XI2,
    settings: Settings | None = None,
    delta_max: float = 1.0,
    log: Callable[[str], None] | None = None,
) -> AnalyticMap:
    """Guduru's pull-off against the BEM's over ``xi1 x xi2`` at ``mu``.

    The BEM runs at ``settings`` (default ``Settings(refine=0.5)``: coarse, ~1-3% in F_c, far below
    the analytic model's errors where it fails; 20 points take about a minute).
    """
    settings = settings or Settings(refine=0.5)
    say = _say(log)
    x1 = np.asarray(xi1, dtype=float)
    x2 = np.asarray(xi2, dtype=float)
    shape = (x2.size, x1.size)
    out = {k: np.full(shape, np.nan) for k in ("fcb", "fcg", "wdb", "wdg", "frac", "t")}
    flags = {k: np.zeros(shape, dtype=bool) for k in ("valid", "mono", "jump")}
    for i, b in enumerate(x2):
        for j, a in enumerate(x1):
            sc = Scene(a, b, mu, delta_max)
            r = _run(sc, settings)
            cyc = analytic_cycle(a, b, delta_max)
            v = cyc.validity
            out["fcb"][i, j], out["wdb"][i, j] = r.pull_off_force, r.dissipated_energy
            out["fcg"][i, j], out["wdg"][i, j] = cyc.pull_off_force, cyc.dissipated_energy
            out["frac"][i, j] = contact_fraction_at_max(r)
            out["t"][i, j] = r.wall_time_s
            flags["valid"][i, j] = v.valid
            flags["mono"][i, j] = v.monotonicity.holds
            flags["jump"][i, j] = v.jump_to_contact.holds
            say(
                f"xi1 {a:.3g} xi2 {b:.3g}: F_c BEM {r.pull_off_force:.4f}, Guduru "
                f"{cyc.pull_off_force:.4f}, contact {out['frac'][i, j]:.2f}, "
                f"{'valid' if v.valid else 'NOT valid'} ({r.wall_time_s:.2f} s)"
            )
    return AnalyticMap(
        mu=float(mu),
        xi1=x1,
        xi2=x2,
        fc_bem=out["fcb"],
        fc_guduru=out["fcg"],
        wd_bem=out["wdb"],
        wd_guduru=out["wdg"],
        contact_fraction=out["frac"],
        valid=flags["valid"],
        monotonic=flags["mono"],
        jump=flags["jump"],
        wall_time_s=out["t"],
        settings=settings.to_dict(),
    )


# --- (b) the BEM's resolution ---------------------------------------------------------------------


def predicted_size(scene: Scene, settings: Settings | None = None) -> tuple[int, int]:
    """Annuli and displacement steps a run would use, without running it."""
    settings = settings or Settings()
    res = settings.resolve(scene)
    n = res.uniform_edges().size - 1
    return int(n), int(schedule(res, settings.pressure_at).size)


@dataclass(frozen=True)
class CostModel:
    """``t = a n^p m mu^q`` seconds for ``n`` annuli, ``m`` displacement steps and Tabor ``mu``
    (least squares in log space).  Dense Newton steps cost O(n^2)-O(n^3), hence a free exponent
    ``p``; Newton iterations per step grow with mu (a stiffer, more abrupt edge), hence ``q``."""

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
    """Fit :class:`CostModel` to measured runs (at least 3, with distinct ``n`` and ``mu``)."""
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
    """Predicted seconds of a run (``inf`` where the mesh exceeds ``max_nodes``: refused)."""
    settings = settings or Settings()
    n, m = predicted_size(scene, settings)
    return math.inf if n > settings.max_nodes else float(model(n, m, scene.mu))


@dataclass
class RefinementMap:
    """BEM results on a ``(mu, xi1)`` grid (arrays ``(n_mu, n_xi1)``) at several ``refine``."""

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
    """
    say = _say(log)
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
                res = _run(Scene(a, xi2, m, delta_max), Settings(refine=r))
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
    where ``refine = 2`` would be refused by ``max_nodes`` (arrays ``(n_mu, n_xi1)``)."""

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


# --- (c) the surrogate ----------------------------------------------------------------------------


@dataclass
class Holdout:
    """The surrogate against fresh BEM runs at held-out scenes (arrays of length ``n``)."""

    xi1: np.ndarray
    xi2: np.ndarray
    mu: np.ndarray
    fc_bem: np.ndarray
    fc_mean: np.ndarray
    fc_std: np.ndarray
    z: np.ndarray
    extrapolated: np.ndarray
    wall_time_s: float = math.nan

    @property
    def rel_error(self) -> np.ndarray:
        return np.abs(self.fc_mean - self.fc_bem) / self.fc_bem

    def coverage(self, k: float = Z95) -> float:
        """Share of held-out points inside the training box with ``|z| <= k`` (0.95 expected for
        k = 1.96 if calibrated; extrapolated points are left out, the GP promises nothing there)."""
        z = self.z[np.isfinite(self.z) & ~self.extrapolated]
        return float(np.mean(np.abs(z) <= k)) if z.size else math.nan


def surrogate_holdout(
    model, scenes: Sequence[Scene], settings: Settings | None = None, log=None
) -> Holdout:
    """Query ``model`` (a :class:`study.surrogate.Surrogate`) at ``scenes`` and run the BEM there.

    ``settings`` should be the training store's solver settings (the surrogate learns the BEM at
    that resolution).  ``z = ln(F_BEM / median) / (std / median)``: the GP is fitted to ``ln F_c``,
    so the z-score is taken in that space, where the predictive distribution is Gaussian; the
    Prediction's median and delta-method std give it back exactly (``std = median * sd_ln``).
    """
    say = _say(log)
    settings = settings or Settings()
    t0 = time.perf_counter()
    x1 = np.array([s.xi1 for s in scenes])
    x2 = np.array([s.xi2 for s in scenes])
    mu = np.array([s.mu for s in scenes])
    p = model.predict(x1, x2, mu)
    fc = np.array([_run(s, settings).pull_off_force for s in scenes])
    med = np.asarray(p.pull_off_force, float)
    sd_ln = np.asarray(p.pull_off_force_std, float) / med
    z = np.log(fc / med) / sd_ln
    for k, s in enumerate(scenes):
        say(
            f"xi1 {s.xi1:.3g} xi2 {s.xi2:.3g} mu {s.mu:.3g}: BEM {fc[k]:.4f}, GP {med[k]:.4f} "
            f"+- {p.pull_off_force_std[k]:.4f}, z {z[k]:+.2f}"
            + (" (extrapolated)" if p.extrapolated[k] else "")
        )
    return Holdout(
        x1,
        x2,
        mu,
        fc,
        med,
        np.asarray(p.pull_off_force_std, float),
        z,
        np.asarray(p.extrapolated, bool),
        time.perf_counter() - t0,
    )
