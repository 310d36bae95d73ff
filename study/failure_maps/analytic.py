"""(a) Guduru's analytic model against the BEM: its error over ``(xi1, xi2)`` and its validity flag.

Units contract: as :mod:`study.failure_maps`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from solver.params import Scene
from solver.reference import analytic_cycle, guduru_validity
from solver.result import Result
from solver.settings import Settings
from study.failure_maps.common import (
    DEFAULT_MU,
    DEFAULT_XI1,
    DEFAULT_XI2,
    FULL_CONTACT,
    logger,
    run,
)

__all__ = [
    "AnalyticMap",
    "Verdict",
    "analytic_error_map",
    "analytic_verdict",
    "contact_fraction_at_max",
]


def contact_fraction_at_max(result: Result) -> float:
    """The BEM's contact fraction at the deepest approach (last approach state; NaN if failed).

    Examples
    --------
    The smooth sphere at the deepest approach is in full contact over its nominal radius:

    >>> from solver.run import run_point
    >>> r = run_point(Scene(0.0, 0.0, 1.0), Settings(refine=0.35))
    >>> contact_fraction_at_max(r) > 0.9
    True
    """
    if not result.converged or len(result.approach) == 0:
        return math.nan
    return float(result.approach.contact_fraction[-1])


@dataclass(frozen=True)
class Verdict:
    """Guduru's validity flag for a scene next to what the BEM shows.

    ``partial`` is the BEM's verdict (contact fraction at ``delta_max`` below
    :data:`FULL_CONTACT`); ``consistent`` is True when Guduru's flag agrees with it (not valid where
    partial, valid where full).

    Examples
    --------
    :func:`analytic_verdict` makes one; ``guduru_applies`` needs the a-priori conditions and
    the BEM's full contact:

    >>> v = Verdict(4.0, 0.05, 1.0, True, "(12) holds", 1.0, False, True, 0.6, 0.6, 0.0)
    >>> v.guduru_applies
    True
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
    """Run (or take) the BEM for ``scene`` and compare Guduru's validity flag with its contact.

    Examples
    --------
    A gentle ripple (condition (12) holds) stays in full contact: Guduru's result applies.

    >>> v = analytic_verdict(Scene(4.0, 0.05, 1.0), Settings(refine=0.35))
    >>> v.valid, v.partial, v.consistent
    (True, False, True)
    """
    r = result if result is not None else run(scene, settings or Settings())
    frac = contact_fraction_at_max(r)
    v = guduru_validity(scene.xi1, scene.xi2)
    cyc = analytic_cycle(scene.xi1, scene.xi2, scene.delta_max)
    partial = bool(frac < FULL_CONTACT)
    fc = r.pull_off_force
    err = abs(cyc.pull_off_force - fc) / fc if fc and math.isfinite(fc) else math.nan
    # (positional, in the fields' order: the scene, Guduru's flag, the BEM's contact, the forces)
    return Verdict(
        *(scene.xi1, scene.xi2, scene.mu),
        *(v.valid, v.reason),
        *(frac, partial, bool(v.valid != partial)),
        *(fc, cyc.pull_off_force, err),
    )


@dataclass
class AnalyticMap:
    """Guduru against the BEM on a ``(xi2, xi1)`` grid at one ``mu`` (arrays ``(n_xi2, n_xi1)``).

    Examples
    --------
    :func:`analytic_error_map` makes one; its arrays are ``(n_xi2, n_xi1)``:

    >>> m = analytic_error_map(mu=1.0, xi1=(4.0,), xi2=(0.05,), settings=Settings(refine=0.35))
    >>> m.fc_bem.shape, bool(m.rel_error[0, 0] < 0.2)
    ((1, 1), True)
    """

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

    Examples
    --------
    >>> m = analytic_error_map(mu=1.0, xi1=(4.0,), xi2=(0.05,), settings=Settings(refine=0.35))
    >>> bool(m.valid[0, 0]), m.partial.tolist()
    (True, [[False]])
    """
    settings = settings or Settings(refine=0.5)
    say = logger(log)
    x1 = np.asarray(xi1, dtype=float)
    x2 = np.asarray(xi2, dtype=float)
    shape = (x2.size, x1.size)
    # (named as AnalyticMap's fields: the map is built from them as they are)
    out = {
        k: np.full(shape, np.nan)
        for k in ("fc_bem", "fc_guduru", "wd_bem", "wd_guduru", "contact_fraction", "wall_time_s")
    }
    flags = {k: np.zeros(shape, dtype=bool) for k in ("valid", "monotonic", "jump")}
    for i, b in enumerate(x2):
        for j, a in enumerate(x1):
            sc = Scene(a, b, mu, delta_max)
            r = run(sc, settings)
            cyc = analytic_cycle(a, b, delta_max)
            v = cyc.validity
            out["fc_bem"][i, j], out["wd_bem"][i, j] = r.pull_off_force, r.dissipated_energy
            out["fc_guduru"][i, j] = cyc.pull_off_force
            out["wd_guduru"][i, j] = cyc.dissipated_energy
            out["contact_fraction"][i, j] = contact_fraction_at_max(r)
            out["wall_time_s"][i, j] = r.wall_time_s
            flags["valid"][i, j] = v.valid
            flags["monotonic"][i, j] = v.monotonicity.holds
            flags["jump"][i, j] = v.jump_to_contact.holds
            say(
                f"xi1 {a:.3g} xi2 {b:.3g}: F_c BEM {r.pull_off_force:.4f}, Guduru "
                f"{cyc.pull_off_force:.4f}, contact {out['contact_fraction'][i, j]:.2f}, "
                f"{'valid' if v.valid else 'NOT valid'} ({r.wall_time_s:.2f} s)"
            )
    return AnalyticMap(mu=float(mu), xi1=x1, xi2=x2, **out, **flags, settings=settings.to_dict())
