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
from study.surrogate.transforms import TARGETS

__all__ = ["CALIBRATION_QUANTILE", "S_TIE", "cross_validate", "std_scales"]

#: |s| below this counts as "on the boundary" in the regime score (smooth-sphere points have s = 0).
S_TIE = 1e-9
#: The physics-informed surrogate's standard deviations are scaled so that this quantile of the
#: k-fold |z| (held-out error over predictive std) is the normal's, Z95 (:func:`std_scales`).
CALIBRATION_QUANTILE = 0.95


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
    """
    return {name: max(1.0, float(t["q95_abs_z"]) / Z95) for name, t in cv["targets"].items()}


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
) -> dict:
    """k-fold CV of each GP: RMSE in transformed space, 95% coverage, F_c and regime errors.

    ``priors[name] = (o, H)``: that target's prior offset and basis at the training points
    (:mod:`study.surrogate.prior`); each fold then fits the residual GP and the prior's
    coefficients to its own training part (:func:`~study.surrogate.prior_fit.fit_residual_gp`).
    ``priors`` may also be a callable ``train_rows -> {name: (o, H)}`` (the bases at all points
    of a prior whose own parameters, the attenuation, are fitted to the fold's training rows).
    Also reported: the worst |z| (held-out error over predictive std) per target.
    """
    from sklearn.model_selection import KFold

    from study.surrogate.prior_fit import fit_residual_gp

    n = len(U)
    folds = min(folds, n)
    names = [k for k in TARGETS if k in Y]  # (no W_d GP for a study without W_d)
    pred = {k: np.empty(n) for k in names}
    psd = {k: np.empty(n) for k in names}
    kf = KFold(n_splits=folds, shuffle=True, random_state=seed)
    for train, test in kf.split(U):
        fold_priors = priors(train) if callable(priors) else priors
        for name in names:
            kernel, norm = (gp_setup or {}).get(name, (None, True))
            if fold_priors and name in fold_priors:
                o, H = fold_priors[name]
                gp, _, c = fit_residual_gp(
                    U[train], Y[name][train], o[train], H[train],
                    n_restarts=n_restarts, seed=seed, kernel=kernel, normalize=norm,
                )  # fmt: skip
                m, sd = gp.predict(U[test], return_std=True)
                pred[name][test], psd[name][test] = m + o[test] + H[test] @ c, sd
                continue
            gp, _ = fit_gpr(
                U[train],
                Y[name][train],
                n_restarts=n_restarts,
                seed=seed,
                kernel=kernel,
                normalize=norm,
            )
            pred[name][test], psd[name][test] = gp.predict(U[test], return_std=True)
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
    out["targets"] = tgt
    fc_pred = np.exp(pred["log_pull_off_force"])
    out["pull_off_force_median_rel_error"] = float(np.median(np.abs(fc_pred - fc) / fc))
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
