"""Phase diagrams of the surrogate, the numbers: strengthening vs weakening over (xi1, xi2) at
fixed mu, and the condition curves drawn over them.

Units contract: ``xi1``, ``xi2`` and ``mu`` are dimensionless (Guduru units), ``delta_max`` in
c_r^2 / R; the strengthening ratio ``F_c / F_c,smooth(mu)`` is dimensionless (> 1: the ripple
strengthens).

What a panel at one ``mu`` holds (:func:`phase_panels`), drawn by
:func:`study.plots.phase.phase_figure`:

* the surrogate's ``F_c / F_c,smooth = exp(mean_s)`` on a grid uniform in the model's input
  transforms, and its ``P(strengthening)`` (boundary at 0.5, 95% band 0.025 / 0.975);
* the training points whose ``mu`` lies near the panel's (within 10% of the transformed mu range,
  and of the delta_max range where ``delta_max`` is the model's fourth input);
* for a model with a ``delta_max`` input, every panel at one ``delta_max``
  (:func:`panel_delta_max`: the one asked for, inside the model's range, or its middle).

The curves over every panel:

* the monotonicity limits of Guduru's solution, condition (12): ``beta = 4 xi1^2 xi2 / (3 pi)``
  equal to -1 and to ``beta* = 4.60334``, i.e. ``xi2 = 3 pi beta / (4 xi1^2)``
  (:func:`monotonicity_curve`);
* Johnson's jump-to-contact limit, condition (13): ``xi1 xi2^2 = 16 / 3^(3/2)``, i.e.
  ``|xi2| = sqrt(3.0792 / xi1)`` (:func:`jump_curve`);
* optionally Guduru's zero-range boundary, his displacement-controlled ``F_c = 1/2`` (the smooth
  JKR value) with the region where his full-contact solution is invalid: the field from
  :func:`guduru_field_for` (:mod:`study.guduru_regime`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from solver.params import ALPHA_J_CRIT

if TYPE_CHECKING:  # the type only: importing the surrogate costs scikit-learn
    from study.surrogate import Surrogate

__all__ = [
    "PhasePanel",
    "default_mu_values",
    "guduru_field_for",
    "jump_curve",
    "monotonicity_curve",
    "panel_delta_max",
    "phase_panels",
]

#: xi1 xi2^2 at Johnson's threshold: 1 / alpha_J,crit^2 = 16 / 3^(3/2).
JUMP_G = 1.0 / ALPHA_J_CRIT**2


def monotonicity_curve(xi1: np.ndarray, beta: float) -> np.ndarray:
    """``xi2`` on the line ``beta = 4 xi1^2 xi2 / (3 pi)`` (condition (12)).

    Examples
    --------
    beta = 4 / (3 pi) is the line through xi1 = 1, xi2 = 1 (and xi2 ~ xi1^-2 along it):

    >>> monotonicity_curve(np.array([1.0, 2.0]), 4 / (3 * math.pi)).round(12).tolist()
    [1.0, 0.25]
    """
    return 3.0 * math.pi * beta / (4.0 * np.asarray(xi1, dtype=float) ** 2)


def jump_curve(xi1: np.ndarray) -> np.ndarray:
    """``|xi2|`` on Johnson's jump-to-contact limit ``xi1 xi2^2 = 16 / 3^(3/2)`` (condition 13).

    Examples
    --------
    >>> bool(np.isclose(4.0 * jump_curve(4.0) ** 2, JUMP_G))  # xi1 xi2^2 on the limit
    True
    """
    return np.sqrt(JUMP_G / np.asarray(xi1, dtype=float))


def default_mu_values(model: Surrogate, n: int = 3) -> list[float]:
    """``n`` values of mu spread over the training range (in the model's mu transform).

    Examples
    --------
    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, mu] for x1 in (2.0, 8.0) for x2 in (-0.2, 0.2) for mu in (1.0, 2.0)])
    >>> model = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> [round(m, 6) for m in default_mu_values(model, 1)]  # the middle of log mu: sqrt(2)
    [1.414214]
    """
    spec = model.inputs[2]
    if spec.hi == spec.lo:
        return [float(spec.inverse(spec.lo))]
    u = np.linspace(0.0, 1.0, n + 2)[1:-1] if n > 1 else np.array([0.5])
    return [float(v) for v in spec.from_unit(u)]


def guduru_field_for(model: Surrogate, n_xi1: int = 40, n_xi2: int = 30, delta_max: float = 1.0):
    """Guduru's regime field on a grid spanning the model's (xi1, xi2) training box.

    The grid is uniform in the model's input transforms (log in xi1 where the model is), so the
    field lines up with the surrogate's map.

    Parameters
    ----------
    model : Surrogate
    n_xi1, n_xi2 : int
        Grid points per axis (each >= 4); the cost is one analytic cycle per point.
    delta_max : float
        The sweep's deepest approach (``c_r^2 / R``).

    Returns
    -------
    study.guduru_regime.GuduruRegime

    Examples
    --------
    The field costs one analytic cycle a point (~0.1 s; :class:`study.guduru_regime.GuduruRegime`
    shows one); a grid too coarse for a contour is refused first:

    >>> guduru_field_for(None, n_xi1=3)
    Traceback (most recent call last):
    ValueError: n_xi1 = 3 must be an integer >= 4
    """
    from study.guduru_regime import guduru_regime

    for name, n in (("n_xi1", n_xi1), ("n_xi2", n_xi2)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 4:
            raise ValueError(f"{name} = {n!r} must be an integer >= 4")
    s1, s2 = model.inputs[:2]
    x1 = s1.from_unit(np.linspace(0.0, 1.0, n_xi1))
    x2 = s2.from_unit(np.linspace(0.0, 1.0, n_xi2))
    return guduru_regime(x1, x2, delta_max)


@dataclass(frozen=True)
class PhasePanel:
    """The surrogate's phase map at one ``mu`` on an ``(n_grid, n_grid)`` grid (rows follow xi2).

    Attributes
    ----------
    mu : float
    xi1, xi2 : ndarray, shape (n_grid,)
        The grid's axes, uniform in the model's input transforms.
    ratio : ndarray, shape (n_grid, n_grid)
        ``F_c / F_c,smooth(mu)``, the surrogate's median.
    p_strengthening : ndarray, shape (n_grid, n_grid)
        The surrogate's probability that the ratio exceeds 1.
    extrapolated : bool
        Some of the panel lies outside the training box (e.g. ``mu`` beyond the training range).
    train_xi1, train_xi2 : ndarray
        The training points whose transformed ``mu`` lies within ``near`` of the panel's.
    log_xi1 : bool
        The model's xi1 input is log10-transformed (the map is drawn on a log axis).
    delta_max : float or None
        The panel's deepest approach (c_r^2 / R) for a model with a delta_max input, else None.

    Examples
    --------
    :func:`phase_panels` makes them, one per mu:

    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, mu] for x1 in (2.0, 8.0) for x2 in (-0.2, 0.2) for mu in (1.0, 2.0)])
    >>> sg = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> panel = phase_panels(sg, [1.5], n_grid=8)[0]
    >>> panel.mu, panel.ratio.shape, bool(np.all((0 <= panel.p_strengthening) & (panel.p_strengthening <= 1)))
    (1.5, (8, 8), True)
    """

    mu: float
    xi1: np.ndarray
    xi2: np.ndarray
    ratio: np.ndarray
    p_strengthening: np.ndarray
    extrapolated: bool
    train_xi1: np.ndarray
    train_xi2: np.ndarray
    log_xi1: bool
    delta_max: float | None = None


def panel_delta_max(model: Surrogate, delta_max: float | None = None) -> float | None:
    """The ``delta_max`` of a model's panels: None for a model without that input (it answers at
    its study's); else ``delta_max`` (inside the model's range) or the range's middle.

    Raises
    ------
    ValueError
        ``delta_max`` not finite and > 0, or outside the model's range (the message names it);
        or, for a model without the input, unlike the single delta_max it was fitted at.

    Examples
    --------
    A model without a delta_max input answers at its study's:

    >>> panel_delta_max(type("Model", (), {"input_names": ("xi1", "xi2", "mu"), "study_delta_max": 1.0})()) is None
    True
    """
    names = model.input_names
    if delta_max is not None and not (math.isfinite(delta_max) and delta_max > 0):
        raise ValueError(f"delta_max = {delta_max!r} must be finite and > 0 (c_r^2/R)")
    if "delta_max" not in names:
        fitted = model.study_delta_max
        if (
            delta_max is not None
            and fitted is not None
            and not math.isclose(delta_max, fitted, rel_tol=1e-12)
        ):
            raise ValueError(
                f"delta_max = {delta_max:g}: this model was fitted at the single delta_max = "
                f"{fitted:g} (not an input); fit a study with a delta_max axis to vary it"
            )
        return None
    spec = model.inputs[names.index("delta_max")]
    lo, hi = model.bounds["delta_max"]
    if delta_max is None:
        return float(spec.from_unit(np.array(0.5 * spec.u_max)))
    if not lo * (1 - 1e-12) <= delta_max <= hi * (1 + 1e-12):
        raise ValueError(
            f"delta_max = {delta_max:g} is outside the model's range [{lo:g}, {hi:g}] (c_r^2/R)"
        )
    return float(delta_max)


def phase_panels(
    model: Surrogate,
    mu_values: Sequence[float] | None = None,
    *,
    n_grid: int = 160,
    near: float = 0.1,
    delta_max: float | None = None,
) -> list[PhasePanel]:
    """The surrogate's phase map at each ``mu`` (see :class:`PhasePanel`).

    Parameters
    ----------
    model : Surrogate
    mu_values : sequence of float, optional
        The panels' mu (default: :func:`default_mu_values`, three inside the training range).
    n_grid : int
        Grid points per axis of the xi1-xi2 map.
    near : float
        Training points with ``|u_mu - u_mu(panel)| <= near`` (unit-cube mu; and delta_max, for
        a model with that input) belong to a panel.
    delta_max : float, optional
        The panels' deepest approach for a model with a delta_max input (:func:`panel_delta_max`).

    Returns
    -------
    list of PhasePanel

    Raises
    ------
    ValueError
        A ``mu`` that is not finite and positive; a bad ``delta_max`` (:func:`panel_delta_max`).

    Examples
    --------
    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, mu] for x1 in (2.0, 8.0) for x2 in (-0.2, 0.2) for mu in (1.0, 2.0)])
    >>> model = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> len(phase_panels(model, [1.0, 2.0], n_grid=6))
    2
    """
    dm = panel_delta_max(model, delta_max)
    mus = list(mu_values) if mu_values else default_mu_values(model)
    for m in mus:
        if not (math.isfinite(m) and m > 0):
            raise ValueError(f"mu = {m!r} must be finite and > 0")
    s1, s2, s3 = model.inputs[:3]
    u = np.linspace(0.0, 1.0, n_grid)
    x1, x2 = s1.from_unit(u), s2.from_unit(u)
    G1, G2 = np.meshgrid(x1, x2)
    Xraw, U = model.X_raw, model.X_train
    near_dm = np.ones(len(U), dtype=bool)
    if dm is not None:
        s4 = model.inputs[3]
        near_dm = np.abs(U[:, 3] - s4.to_unit(np.array([dm]))[0]) <= near
    panels = []
    for m in mus:
        p = model.predict(G1, G2, m, delta_max=dm)
        sel = near_dm & (np.abs(U[:, 2] - s3.to_unit(np.array([m]))[0]) <= near)
        panels.append(
            PhasePanel(
                mu=float(m),
                xi1=x1,
                xi2=x2,
                ratio=np.asarray(p.strengthening_ratio),
                p_strengthening=np.asarray(p.p_strengthening),
                extrapolated=bool(np.any(p.extrapolated)),
                train_xi1=Xraw[sel, 0],
                train_xi2=Xraw[sel, 1],
                log_xi1=s1.transform == "log10",
                delta_max=dm,
            )
        )
    return panels
