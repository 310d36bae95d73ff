"""k-fold cross-validation of the surrogate's GPs.

Units contract: inputs in the unit cube (dimensionless); each GP's errors in its transformed space
(``ln F_c``, ``asinh(W_d / scale)``, ``s``: dimensionless); the pull-off force's relative error
and the regime accuracy (the fraction of held-out points whose sign of ``s`` is right) are
dimensionless fractions.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from sklearn.gaussian_process.kernels import Kernel

from study.surrogate.gpr import fit_gpr
from study.surrogate.model import Z95
from study.surrogate.parallel import PARALLEL_MIN_POINTS, run_pieces
from study.surrogate.transforms import TARGETS

__all__ = [
    "CALIBRATION_QUANTILE",
    "STD_SCALE_MAX",
    "S_TIE",
    "WD_FLOOR",
    "cross_validate",
    "design_spacing",
    "kfold_means",
    "leave_one_out",
    "std_scales",
]

#: |s| below this counts as "on the boundary" in the regime score (smooth-sphere points have s = 0).
S_TIE = 1e-9
#: The physics-informed surrogate's standard deviations are scaled so that this quantile of the
#: k-fold |z| (held-out error over predictive std) is the normal's, Z95 (:func:`std_scales`).
CALIBRATION_QUANTILE = 0.95
#: The calibration factor is capped here: a spread that would have to grow more than this to
#: cover the held-out runs says the GP's own spread means nothing (4 runs of the ``tiny`` preset
#: asked 3.3e17, and the file's covariance then lost every digit); :mod:`study.surrogate.quality`
#: calls such a fit poor.
STD_SCALE_MAX = 10.0
#: W_d's relative errors are taken against ``max(W_d, WD_FLOOR)`` (3 pi w c_r^2): a cycle with
#: almost no hysteresis (W_d ~ 1e-4 on the DMT side) would otherwise weigh a 1e-4 miss as 100%.
WD_FLOOR = 0.005


def std_scales(cv: Mapping) -> dict[str, float]:
    """Per target, ``max(1, q / Z95)`` with ``q`` the :data:`CALIBRATION_QUANTILE` of the
    k-fold |z| of :func:`cross_validate` (``cv["targets"][name]["q95_abs_z"]``).

    The GPs' own standard deviations, with hyperparameters from the likelihood of 75 runs of a
    function with kinks, were too small where the residual is rough: on 5-fold CV of the
    issue-17 designs, 95% coverage 0.81-0.95 and worst |z| 4.4-9.5 (ln F_c, s).  The factor
    makes the k-fold 95% interval cover 95% of the training runs and never narrows a GP's
    interval.  Checked nested (the factor from an inner 5-fold CV of each outer fold's training
    part, scored on the outer fold; with the xi1 amplitude, before the s noise floor and the ln
    F_c length-scale bound): coverage 0.93-0.97 and worst |z| 2.5-4.1 on ln F_c and s of the
    grid, Sobol and refine designs, except 6.2 for s on refine (factors 1.05-4.6).

    Examples
    --------
    A k-fold |z| quantile of 3.92 is twice 1.96: the std is doubled; below 1.96 it is kept.

    >>> std_scales({"targets": {"s": {"q95_abs_z": 2 * Z95}, "log_pull_off_force": {"q95_abs_z": 1.0}}})
    {'s': 2.0, 'log_pull_off_force': 1.0}
    """
    return {
        name: min(STD_SCALE_MAX, max(1.0, float(t["q95_abs_z"]) / Z95))
        for name, t in cv["targets"].items()
    }


def design_spacing(U: np.ndarray, names: list[str]) -> dict[str, float]:
    """Per input, the median gap between the distinct training values (unit cube): 0.25 for a
    5-level grid axis, about 1/n for a Sobol design's.  A GP whose length scale in that input is
    far below it knows nothing between the values it was trained at (the ``jkr`` preset's plain
    fit: 0.012 in xi1 against 0.25, F_c median error 24% on scenes between the grid's columns,
    while its k-fold CV, whose folds keep the columns, read 2.6%).

    Examples
    --------
    >>> design_spacing(np.array([[0.0, 0.0], [0.25, 0.0], [0.5, 0.0]]), ["xi1", "mu"])
    {'xi1': 0.25, 'mu': 0.0}
    """
    out = {}
    for j, name in enumerate(names):
        v = np.unique(np.round(U[:, j], 12))
        out[name] = float(np.median(np.diff(v))) if v.size > 1 else 0.0
    return out


def leave_one_out(gp, y_full: np.ndarray) -> dict:
    """Leave-one-out of a fitted GP at its own hyperparameters (closed form, no refit).

    With ``K`` the GP's training covariance (noise and nugget on the diagonal) and ``alpha =
    K^-1 y`` (normalised targets), the held-out residual of run ``i`` is ``alpha_i /
    [K^-1]_ii`` and its variance ``1 / [K^-1]_ii`` (Rasmussen & Williams, eq. 5.12), scaled back
    by the GP's ``y_std``.  It scores the model that was kept, not refits of its folds: a fit whose
    optimum put a length scale below the design's spacing (each run on its own, the GP back to
    its mean between them) has a good k-fold CV, whose folds each find their own optimum, but a
    leave-one-out no better than a constant.  ``y_full`` is the target itself (the residual's
    error is the target's: the prior is the same with or without the run), for
    ``rmse_over_std``.

    Examples
    --------
    >>> X, y = np.array([[0.0], [0.5], [1.0], [1.5]]), np.array([0.0, 1.0, 0.0, -1.0])
    >>> gp, _ = fit_gpr(X, y, n_restarts=0, seed=0)
    >>> sorted(leave_one_out(gp, y))
    ['coverage95', 'rmse', 'rmse_over_std']
    """
    from scipy.linalg import cho_solve

    from study.surrogate.gpr import ScaleOnlyGPR

    L = gp.L_
    Kinv = cho_solve((L, True), np.eye(len(L)))
    d = np.diag(Kinv)
    scale = float(gp.y_scale_) if isinstance(gp, ScaleOnlyGPR) else float(gp._y_train_std)
    r = (np.ravel(gp.alpha_) / d) * scale
    sd = np.sqrt(1.0 / d) * scale
    std = max(float(np.std(y_full)), 1e-300)
    return {
        "rmse": float(np.sqrt(np.mean(r**2))),
        "rmse_over_std": float(np.sqrt(np.mean(r**2)) / std),
        "coverage95": float(np.mean(np.abs(r) <= Z95 * sd)),
    }


def _fold_piece(U_train, y_train, U_test, o_h, kernel, normalize, n_restarts, seed):
    """One fold's GP for one target: its held-out mean, std and (with a prior) the prior alone.

    ``o_h = (o_train, H_train, o_test, H_test)``: the prior's offset and basis (the residual GP
    and the prior's coefficients are fitted to the training part), or None.
    """
    if o_h is None:
        gp, _ = fit_gpr(
            U_train, y_train, n_restarts=n_restarts, seed=seed, kernel=kernel,
            normalize=normalize,
        )  # fmt: skip
        m, sd = gp.predict(U_test, return_std=True)
        return m, sd, None
    from study.surrogate.prior_fit import fit_residual_gp

    o_tr, H_tr, o_te, H_te = o_h
    gp, _, c = fit_residual_gp(
        U_train, y_train, o_tr, H_tr, n_restarts=n_restarts, seed=seed, kernel=kernel,
        normalize=normalize,
    )  # fmt: skip
    m, sd = gp.predict(U_test, return_std=True)
    prior_alone = o_te + H_te @ c
    return m + prior_alone, sd, prior_alone


def kfold_means(
    U: np.ndarray,
    y: np.ndarray,
    setups: list[tuple[Kernel | None, tuple[np.ndarray, np.ndarray] | None]],
    *,
    folds: int,
    n_restarts: int,
    seed: int,
) -> list[np.ndarray]:
    """Each setup's k-fold held-out mean of one target (``normalize_y``): ``setups`` is a list of
    ``(kernel, basis)``, ``basis = (o, H)`` a prior's offset and basis at every run (the residual
    GP and the prior's coefficients fitted to each fold's training part) or None.  The same folds
    (``seed``) for every setup; the fits on the machine's cores, as :func:`cross_validate`'s.

    Examples
    --------
    >>> U = np.linspace(0.0, 1.0, 10)[:, None]
    >>> (m,) = kfold_means(U, np.sin(3 * U[:, 0]), [(None, None)], folds=5, n_restarts=0, seed=0)
    >>> m.shape
    (10,)
    """
    from sklearn.model_selection import KFold

    means = [np.empty(len(U)) for _ in setups]
    pieces, where = [], []
    for train, test in KFold(n_splits=min(folds, len(U)), shuffle=True, random_state=seed).split(U):
        for i, (kernel, basis) in enumerate(setups):
            o_h = None if basis is None else tuple(a[r] for r in (train, test) for a in basis)
            pieces.append((U[train], y[train], U[test], o_h, kernel, True, n_restarts, seed))
            where.append((i, test))
    done = run_pieces(_fold_piece, pieces, pooled=len(U) >= PARALLEL_MIN_POINTS)
    for (i, test), (m, _, _) in zip(where, done, strict=True):
        means[i][test] = m
    return means


def cross_validate(
    U: np.ndarray,
    Y: dict[str, np.ndarray],
    fc: np.ndarray,
    log_fs: np.ndarray,
    smooth_input: np.ndarray,
    *,
    folds: int,
    n_restarts: int,
    seed: int,
    gp_setup: Mapping[str, tuple[Kernel | None, bool | str]] | None = None,
    priors: Mapping[str, tuple[np.ndarray, np.ndarray]]
    | Callable[[np.ndarray], Mapping[str, tuple[np.ndarray, np.ndarray]]]
    | None = None,
    wd_transform: Mapping | None = None,
) -> dict:
    """k-fold CV of each GP: RMSE in transformed space, 95% coverage, F_c and regime errors.

    ``priors[name] = (o, H)``: that target's prior offset and basis at the training points
    (:mod:`study.surrogate.prior`); each fold then fits the residual GP and the prior's
    coefficients to its own training part (:func:`~study.surrogate.prior_fit.fit_residual_gp`).
    ``priors`` may also be a callable ``train_rows -> {name: (o, H)}`` (the bases at all points
    of a prior whose own parameters, the attenuation, are fitted to the fold's training rows).
    Also reported: the worst |z| (held-out error over predictive std) per target, with a prior
    the RMSE of the prior alone on the same folds (its coefficients fitted to each fold's training
    part: ``rmse_prior_alone``), the worst F_c error, and with ``wd_transform`` (the W_d GP's
    transform) W_d's median error relative to ``max(W_d, WD_FLOOR)``.

    Examples
    --------
    Two folds of eight runs of a smooth law: every held-out regime is right.

    >>> U = np.linspace(0.0, 1.0, 8)[:, None] * np.ones((1, 3))
    >>> fc = 0.6 + 0.1 * np.sin(3 * U[:, 0])
    >>> cv = cross_validate(U, {"log_pull_off_force": np.log(fc), "s": np.log(fc / 0.6)}, fc, np.full(8, np.log(0.6)), np.zeros(8, bool), folds=2, n_restarts=0, seed=0)
    >>> cv["folds"], sorted(cv["targets"]), cv["regime_accuracy"]
    (2, ['log_pull_off_force', 's'], 1.0)
    """
    from sklearn.model_selection import KFold

    n = len(U)
    folds = min(folds, n)
    names = [k for k in TARGETS if k in Y]  # (no W_d GP for a study without W_d)
    pred = {k: np.empty(n) for k in names}
    psd = {k: np.empty(n) for k in names}
    pprior = {}  # the prior alone, per target with one
    kf = KFold(n_splits=folds, shuffle=True, random_state=seed)
    # one piece per (fold, target), each a GP fit of its own (the pool's unit of work,
    # study.surrogate.parallel); the folds' priors are made here, where the callable lives
    pieces, where = [], []
    for train, test in kf.split(U):
        fold_priors = priors(train) if callable(priors) else priors
        for name in names:
            kernel, norm = (gp_setup or {}).get(name, (None, True))
            o_h = None
            if fold_priors and name in fold_priors:
                o, H = fold_priors[name]
                o_h = (o[train], H[train], o[test], H[test])
            pieces.append((U[train], Y[name][train], U[test], o_h, kernel, norm, n_restarts, seed))
            where.append((name, test))
    done = run_pieces(_fold_piece, pieces, pooled=n >= PARALLEL_MIN_POINTS)
    for (name, test), (m, sd, p0) in zip(where, done, strict=True):
        pred[name][test], psd[name][test] = m, sd
        if p0 is not None:
            pprior.setdefault(name, np.empty(n))[test] = p0
    out: dict[str, Any] = {"method": "k-fold", "folds": folds, "n_points": n, "seed": seed}
    tgt = {}
    for name in names:
        r = pred[name] - Y[name]
        az = np.abs(r) / np.maximum(psd[name], 1e-300)
        tgt[name] = {
            "rmse": float(np.sqrt(np.mean(r**2))),
            # RMSE relative to the spread of the target: 0 is perfect, 1 is no better than a
            # constant, so it compares across targets with different units.
            "rmse_over_std": float(np.sqrt(np.mean(r**2)) / max(np.std(Y[name]), 1e-300)),
            "coverage95": float(np.mean(np.abs(r) <= Z95 * psd[name])),
            "max_abs_z": float(np.max(az)),
            "q95_abs_z": float(np.quantile(az, CALIBRATION_QUANTILE)),
        }
        tgt[name]["median_abs_error"] = float(np.median(np.abs(r)))
        if name in pprior:
            e0 = pprior[name] - Y[name]
            tgt[name]["rmse_prior_alone"] = float(np.sqrt(np.mean(e0**2)))
            tgt[name]["median_abs_error_prior_alone"] = float(np.median(np.abs(e0)))
    out["targets"] = tgt
    fc_pred = np.exp(pred["log_pull_off_force"])
    fc_err = np.abs(fc_pred - fc) / fc
    out["pull_off_force_median_rel_error"] = float(np.median(fc_err))
    out["pull_off_force_max_rel_error"] = float(np.max(fc_err))
    # The worst of a few dozen held-out runs is often one ring event (benchmarks/bench_events.py):
    # the error all but 5% of them stay within says how the rest fare.
    out["pull_off_force_q95_rel_error"] = float(np.quantile(fc_err, 0.95))
    if wd_transform is not None and "asinh_dissipated_energy" in pred:
        from study.surrogate import transforms as tt

        wd_true = tt.inverse(wd_transform, Y["asinh_dissipated_energy"])
        wd_pred = np.maximum(tt.inverse(wd_transform, pred["asinh_dissipated_energy"]), 0.0)
        out["dissipated_energy_median_rel_error"] = float(
            np.median(np.abs(wd_pred - wd_true) / np.maximum(wd_true, WD_FLOOR))
        )
    s_true = Y["s"]
    # xi2 = 0 is the smooth sphere itself (s = 0 up to solver noise): no regime to classify.
    scored = (np.abs(s_true) > S_TIE) & ~smooth_input
    out["n_regime_scored"] = int(scored.sum())
    out["n_regime_ties"] = int((~scored).sum())
    if scored.any():
        st = s_true[scored] > 0
        out["regime_accuracy"] = float(np.mean((pred["s"][scored] > 0) == st))
        # The same classification from the ln F_c GP minus the reference, to back the choice of
        # a dedicated s GP with a number.
        s_alt = pred["log_pull_off_force"][scored] - log_fs[scored]
        out["regime_accuracy_via_pull_off"] = float(np.mean((s_alt > 0) == st))
        out["fraction_strengthening"] = float(np.mean(st))
    else:
        out["regime_accuracy"] = None
        out["regime_accuracy_via_pull_off"] = None
        out["fraction_strengthening"] = None
    return out
