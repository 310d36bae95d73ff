"""(c) The surrogate at held-out scenes against fresh BEM runs, as z-scores in the GP's own space.

Units contract: as :mod:`study.failure_maps`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from solver.params import Scene
from solver.settings import Settings
from study.failure_maps.common import logger, run
from study.surrogate.eval import Z95

__all__ = ["Holdout", "surrogate_holdout"]


@dataclass
class Holdout:
    """The surrogate against fresh BEM runs at held-out scenes (arrays of length ``n``).

    Examples
    --------
    :func:`surrogate_holdout` makes one; the coverage leaves out extrapolated points:

    >>> h = Holdout(*(np.array([1.0, 1.0]),) * 3, np.array([0.5, 0.5]), np.array([0.55, 0.5]), np.array([0.1, 0.1]), np.array([0.5, 3.0]), np.array([False, True]))
    >>> h.rel_error.round(6).tolist(), h.coverage()
    ([0.1, 0.0], 1.0)
    """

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

    Examples
    --------
    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.0] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> model = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [0.5, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> h = surrogate_holdout(model, [Scene(4.0, 0.05, 1.0)], Settings(refine=0.35))
    >>> h.fc_bem.shape, bool(np.isfinite(h.z[0]))
    ((1,), True)
    """
    say = logger(log)
    settings = settings or Settings()
    t0 = time.perf_counter()
    x1 = np.array([s.xi1 for s in scenes])
    x2 = np.array([s.xi2 for s in scenes])
    mu = np.array([s.mu for s in scenes])
    p = model.predict(x1, x2, mu)
    fc = np.array([run(s, settings).pull_off_force for s in scenes])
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
