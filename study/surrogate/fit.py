"""Fit the surrogate to a sweep store, a store-like Dataset, or clean arrays.

Units contract
--------------
Inputs ``xi1``, ``xi2``, ``mu`` are dimensionless, and ``delta_max`` (c_r^2 / R) the fourth input
where the study's preload varies; ``F_c`` in units of 3 pi R w (> 0), ``W_d`` in
units of 3 pi w c_r^2 (>= 0), ``s = ln(F_c / F_c,smooth(mu))`` dimensionless.

Model
-----
Three independent :class:`~sklearn.gaussian_process.GaussianProcessRegressor` (one per target,
because a multi-output GPR shares one kernel and the targets have different length scales), each
with kernel ``ConstantKernel * Matern(nu=2.5, one length scale per input) + WhiteKernel``,
``normalize_y=True`` and ``n_restarts_optimizer`` restarts from a fixed ``random_state``:

* ``log_pull_off_force``: ``ln F_c``; ``F_c`` is positive and varies by factors, so the log is
  smoother.
* ``asinh_dissipated_energy``: ``asinh(W_d / scale)``, ``scale`` the median of the positive
  ``W_d``; behaves like a log for large ``W_d`` but is finite at the exact zeros of hysteresis-free
  points.
* ``s``: ``ln(F_c / F_c,smooth(mu))`` with ``F_c,smooth`` the solver's smooth-sphere pull-off at the
  same ``mu``.  We fit ``s`` directly rather than deriving it from the ``ln F_c`` GP: it is the
  natural continuous regime variable (the boundary is its zero level set), its mean and std give
  ``P(strengthening) = Phi(mean_s / std_s)`` without propagating the reference's interpolation
  error, and the GP can pick length scales that suit the boundary rather than the overall force
  level (which is dominated by the ``mu`` dependence shared with the smooth sphere).  Its kernel
  carries the smooth-sphere limit ``s(xi1, 0, mu) = 0`` (zero amplitude is the smooth sphere): a
  fixed factor ``(u_xi2 - u_0)(u_xi2' - u_0)`` times the Matern
  (:class:`~study.surrogate.kernels.LinearFactor`), so the GP is ``s = xi2 h(x)`` and the
  strengthening/weakening switch across ``xi2 = 0`` costs no solver runs; its targets are scaled
  but not centred (:class:`~study.surrogate.gpr.ScaleOnlyGPR`), and its length scales are bounded
  below by :data:`~study.surrogate.kernels.S_LENGTH_SCALE_MIN` = 0.1 (``smooth_limit=False`` drops
  the factor, not the bound).

Inputs are mapped to the unit cube of the training bounding box (:mod:`study.surrogate.inputs`).
The target transforms (:mod:`study.surrogate.transforms`) are done by hand because
``TransformedTargetRegressor`` drops ``return_std`` (scikit-learn#24638).  ``F_c,smooth`` between
the smooth table's nodes follows :mod:`study.smooth_reference`, the rule the store and the
evaluator use.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.gaussian_process.kernels import Kernel

from study.surrogate import transforms as tt
from study.surrogate.gpr import fit_gpr, scale_std
from study.surrogate.inputs import choose_input_specs
from study.surrogate.kernels import (
    dissipation_kernel,
    matern_length_scales,
    regime_kernel,
)
from study.surrogate.model import Z95, SmoothTable, Surrogate
from study.surrogate.parallel import PARALLEL_MIN_POINTS, beside
from study.surrogate.quality import assess
from study.surrogate.training import _spec_log_axes, choose_prior, training_arrays
from study.surrogate.transforms import TARGETS, target_transforms
from study.surrogate.validation import (
    CALIBRATION_QUANTILE,
    STD_SCALE_MAX,
    cross_validate,
    design_spacing,
    leave_one_out,
    std_scales,
)
from study.surrogate.wd_noise import choose_wd_noise

__all__ = [
    "DEFAULT_FOLDS",
    "DEFAULT_PRIOR",
    "DEFAULT_RESTARTS",
    "DEFAULT_SEED",
    "choose_prior",
    "fit_arrays",
    "fit_dataset",
    "fit_store",
    "training_arrays",
]

#: the W_d GP's name (its prior is chosen by its own folds)
WD = "asinh_dissipated_energy"
DEFAULT_RESTARTS = 5
DEFAULT_SEED = 0
DEFAULT_FOLDS = 5


def _provenance(store_path: str | None) -> dict:
    """The model file's provenance: the one record of :func:`study.store.provenance.provenance`,
    with the keys docs/surrogate-format.md names (library versions, the store fitted)."""
    from study.store.provenance import provenance, versions

    v = versions()
    return provenance(
        sklearn_version=v["scikit-learn"],
        numpy_version=v["numpy"],
        scipy_version=v["scipy"],
        python_version=v["python"],
        store=None if store_path is None else str(store_path),
    )


def fit_arrays(
    X,
    y_fc,
    y_wd,
    smooth_table,
    *,
    y_smooth=None,
    n_restarts: int = DEFAULT_RESTARTS,
    random_state: int = DEFAULT_SEED,
    cv_folds: int = DEFAULT_FOLDS,
    log_inputs: Mapping[str, bool] | None = None,
    wd_scale: float | None = None,
    smooth_limit: bool = True,
    prior: str | None = None,
    delta_max: float = 1.0,
    prior_nodes: tuple[int, int] | None = None,
    compare_plain: bool = True,
    training: dict | None = None,
    store_path: str | None = None,
) -> Surrogate:
    """Fit the three GPs to clean arrays and cross-validate them.

    Parameters
    ----------
    X : array (n, 3) or (n, 4)
        Columns ``xi1, xi2, mu`` (dimensionless) and, for a study whose preload varies,
        ``delta_max`` (c_r^2 / R, > 0; the model's fourth input, format version 4).
    y_fc, y_wd : array (n,)
        Pull-off force (> 0, units 3 pi R w) and dissipated energy (units 3 pi w c_r^2); ``y_wd``
        NaN at every point for a study without W_d (load control): the model then has no W_d
        GP, and its W_d answers are NaN (null in JSON; format version 4).
    smooth_table : SmoothTable, dict ``{"mu", "pull_off_force"}``, or (m, 2) array
        The solver's smooth-sphere pull-off per ``mu``.
    y_smooth : array (n,), optional
        Smooth-sphere pull-off at each point's ``mu`` (as the store records it); interpolated from
        ``smooth_table`` when omitted.
    n_restarts, random_state
        Optimizer restarts and their seed (fixed, for reproducible fits).
    cv_folds : int
        Folds of the validation; 0 or 1 skips it (for intermediate refits).  A model with a
        prior still runs a ``DEFAULT_FOLDS``-fold CV then: it calibrates the spread.
    log_inputs : dict, optional
        Force ``log10`` on/off per input; default: log for xi1, mu, delta_max where their minimum
        is positive (:data:`~study.surrogate.inputs.SCALE_INPUTS`), xi2 linear.
    wd_scale : float, optional
        Scale of the ``asinh`` transform of ``W_d``; default the median positive ``W_d``.
    smooth_limit : bool
        Build ``s(xi1, 0, mu) = 0`` (zero amplitude is the smooth sphere) into the regime GP with a
        :class:`LinearFactor` in xi2 (which then stays linear).  True for solver data; switch it off
        only for data that do not have this limit (e.g. an analytic toy).
    prior : {None, "guduru"}
        ``"guduru"``: the physics-informed surrogate (format version 3).  Each GP models the
        residual of a prior built from Guduru's zero-range cycle at ``delta_max``, tabulated on
        ``prior_nodes`` (xi1, xi2) nodes of the box (:mod:`study.surrogate.prior`): ``ln F_c``
        about ``ln F_c,smooth(mu) + (c0 + c1 u_mu) s_G``, ``s`` about ``(c0 + c1 u_mu) s_G``
        with ``s_G = ln(F_c,G / F_c,G(smooth))`` read at the attenuated amplitude
        ``g(xi1, mu) xi2`` (the finite range's smoothing, fitted to the data's ``s`` by least
        squares; format version 4, times the flattening factor where the AIC asks for it,
        version 6; ``s_G`` taken at ``delta_max + kappa / mu``, the branch a finite-range
        contact holds, where the AIC asks for a depth shift, version 7), the coefficients by
        generalised least squares; the W_d GP gets Guduru's
        loop area at the attenuated amplitude as its prior where its own k-fold errors say it
        helps (:func:`~study.surrogate.prior_fit.choose_wd_prior`; ``fit_options["wd_prior"]``
        says what was chosen), and the rougher kernel of
        :func:`~study.surrogate.kernels.dissipation_kernel`, its noise level one for the box or
        growing with the ripple's amplitude as its k-fold RMSE decides
        (:func:`~study.surrogate.wd_noise.choose_wd_noise`; ``fit_options["wd_noise"]``, format
        version 8 where it grows); the ``ln F_c`` GP is the ``s``
        GP's kernel and normalisation fitted to the same residual (``ln F_c - ln
        F_c,smooth(mu)`` is ``s``), so ``F_c = F_c,smooth(mu) exp(s)`` with the ``s`` GP's
        spread; their standard deviations grow with xi1 (``xi1_amplitude``,
        :data:`~study.surrogate.kernels.XI1_AMPLITUDE_OFFSET`), they have a noise floor, and
        each GP's spread is scaled by the k-fold CV's factor
        (:func:`~study.surrogate.validation.std_scales`; the mean unchanged).
        None: the plain GPs.
    delta_max : float
        The study's deepest approach (Guduru units), at which the prior's cycle is taken; recorded
        in ``fit_options`` (None there when ``delta_max`` is the fourth input).
    compare_plain : bool
        With a prior, also cross-validate the plain GPs on the same folds
        (``validation["plain"]``, shown beside the prior's by :func:`format_report`).

    Returns
    -------
    Surrogate

    Examples
    --------
    Eight runs of a toy law (F_c = 0.6 + xi2, W_d = 0.01 + xi2^2) at one mu, no restarts and
    no cross-validation (both cost time, not correctness, here):

    >>> X = np.array([[x1, x2, 1.5] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> table = {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}
    >>> model = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, table, n_restarts=0, cv_folds=0)
    >>> sorted(model.gps), model.training["n_points"]
    (['asinh_dissipated_energy', 'log_pull_off_force', 's'], 8)
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] not in (3, 4):
        raise ValueError(
            f"X must have shape (n, 3) with columns xi1, xi2, mu (or (n, 4) with delta_max); "
            f"got {X.shape}"
        )
    has_dm = X.shape[1] == 4
    if has_dm and np.any(~(X[:, 3] > 0)):
        raise ValueError("delta_max (X[:, 3]) must be > 0 (c_r^2 / R)")
    if has_dm and prior is not None:
        raise ValueError(
            f"prior = {prior!r} needs a single delta_max (the prior is Guduru's cycle at one "
            f"preload); this study's delta_max varies over [{X[:, 3].min():g}, "
            f"{X[:, 3].max():g}]: fit without the prior, or one delta_max at a time"
        )
    fc = np.asarray(y_fc, dtype=float).ravel()
    wd = np.asarray(y_wd, dtype=float).ravel()
    if not (len(fc) == len(wd) == len(X)):
        raise ValueError(f"lengths differ: X {len(X)}, y_fc {len(fc)}, y_wd {len(wd)}")
    if len(X) < 4:
        raise ValueError(f"need at least 4 usable points to fit a surrogate, got {len(X)}")
    # A study under load control (stiffness 0) has no W_d at all (null): no W_d GP then
    has_wd = not np.all(np.isnan(wd))
    if not (
        np.all(np.isfinite(X)) and np.all(np.isfinite(fc)) and np.all(np.isfinite(wd) | ~has_wd)
    ):
        raise ValueError(
            "X, y_fc and y_wd must be finite (drop failed points first; y_wd may be NaN at every "
            "point, a study without W_d)"
        )
    if np.any(fc <= 0):
        raise ValueError("pull-off forces must be > 0 (units 3 pi R w, tensile positive)")
    smooth = SmoothTable.from_any(smooth_table)
    fs = smooth(X[:, 2]) if y_smooth is None else np.asarray(y_smooth, dtype=float).ravel()
    if y_smooth is not None:
        bad = ~(np.isfinite(fs) & (fs > 0))
        fs[bad] = smooth(X[bad, 2])

    smooth_limit = bool(smooth_limit)
    if smooth_limit:
        if log_inputs is not None and log_inputs.get("xi2"):
            raise ValueError("smooth_limit needs a linear xi2 (xi2 = 0 must be inside its map)")
        log_inputs = {**(log_inputs or {}), "xi2": False}
    specs = choose_input_specs(X, log_inputs)
    transforms = target_transforms(wd, wd_scale)
    U = np.column_stack([s.to_unit(X[:, j]) for j, s in enumerate(specs)])
    Y = {
        "log_pull_off_force": tt.forward(transforms["log_pull_off_force"], fc),
        "asinh_dissipated_energy": tt.forward(transforms["asinh_dissipated_energy"], wd),
        "s": np.log(fc) - np.log(fs),
    }
    if not has_wd:
        del Y["asinh_dissipated_energy"], transforms["asinh_dissipated_energy"]
    names = [n for n in TARGETS if n in Y]  # the GPs this model has
    # kernel and normalisation per GP (None: default_kernel, normalize_y)
    zero_u = float(specs[1].to_unit(np.array(0.0))) if smooth_limit else None
    # the physics-informed surrogate: the prior's residual rougher at large xi1 (ln F_c and s,
    # kernels.XI1_AMPLITUDE_OFFSET); its W_d GP a rougher kernel (kernels.py) and a prior where
    # its folds keep it.  Its ln F_c GP is the s GP's setup: both fit the same residual (the
    # offset ln F_c,smooth(mu) is what turns s into ln F_c), so they come out the same GP and F_c
    # = F_c,smooth exp(s): on the jkr box's 128 held-out scenes F_c median 0.15 / 0.14% on its
    # grid / Sobol designs (0.22 / 0.22% with a default_kernel GP of its own, fitted apart,
    # which could also contradict the s GP's regime; bench_prior.py, docs/benchmarks.md)
    grow = prior is not None
    gp_setup: dict[str, tuple[Kernel | None, bool | str]] = {
        "log_pull_off_force": (
            regime_kernel(zero_u, X.shape[1], xi1_amplitude=True) if grow else None,
            ("scale" if smooth_limit else True) if grow else True,
        ),
        "asinh_dissipated_energy": (
            None if prior is None else dissipation_kernel(X.shape[1]),
            True,
        ),
        "s": (
            regime_kernel(zero_u, X.shape[1], xi1_amplitude=grow),
            "scale" if smooth_limit else True,
        ),
    }
    prior_block, target_priors, bases, wd_choice, noise_choice = None, {}, None, None, None
    if prior is not None:
        if prior != "guduru":
            raise ValueError(f"prior = {prior!r} unknown; use 'guduru' or None")
        from study.surrogate.prior import basis
        from study.surrogate.prior_fit import (
            DEFAULT_NODES,
            build_prior,
            choose_wd_prior,
            file_block,
            prior_shape,
            target_prior_specs,
        )

        table = build_prior(specs, delta_max, prior_nodes or DEFAULT_NODES)
        # W_d's prior is a candidate until its own k-fold errors decide (choose_wd_prior)
        target_priors = target_prior_specs(wd=has_wd)
        inputs_json = [s.to_json() for s in specs]
        s_data = Y["s"].copy()  # Y["s"] becomes the GP's residual below; the folds need s itself

        def prior_bases(rows: np.ndarray, like: dict | None = None) -> tuple[dict, dict]:
            """The prior block with its table and attenuation chosen on ``rows``
            (:func:`~study.surrogate.prior_fit.prior_shape`; ``like``: the full fit's block,
            whose choice a fold keeps), and the bases at all U."""
            if specs[1].transform == "linear":  # the attenuation scales xi2 itself
                block = prior_shape(table, inputs_json, U[rows], s_data[rows], like=like)
            else:
                block = file_block(table)
            if WD not in target_priors:  # the loop-area table only where W_d's prior uses it
                block = {**block, "tables": {k: v for k, v in block["tables"].items()
                                             if k != "wd_guduru"}}  # fmt: skip
            view = {
                "inputs": inputs_json,
                "smooth_table": smooth.to_json(),
                "prior": block,
                "targets": {
                    n: {"transform": transforms[n], "prior": target_priors.get(n)} for n in names
                },
            }
            return block, {n: basis(view, n, U) for n in target_priors}

        prior_block, bases = prior_bases(np.arange(len(U)))
        if has_wd:
            wd_means: dict = {}  # the one-level folds' means, for the noise's choice below
            wd_choice = choose_wd_prior(
                U, wd, Y[WD], bases[WD], transforms[WD], folds=DEFAULT_FOLDS,
                kernel=gp_setup[WD][0], n_restarts=n_restarts, seed=random_state,
                means_out=wd_means,
            )  # fmt: skip
            if not wd_choice["use"]:
                del target_priors[WD]
                bases.pop(WD)
                prior_block["tables"].pop("wd_guduru")
        if has_wd and zero_u is not None:
            # and then its noise: one level, or one growing with the amplitude (wd_noise.py)
            noise_choice = choose_wd_noise(
                U, Y[WD], bases.get(WD), zero_u, folds=DEFAULT_FOLDS, n_restarts=n_restarts,
                seed=random_state, single=wd_means.get(WD in bases),
            )  # fmt: skip
            if noise_choice["growing"]:
                gp_setup[WD] = (dissipation_kernel(X.shape[1], amplitude_zero=zero_u), True)
    Y_full = dict(Y)  # the targets themselves; Y becomes what each GP fits
    gps, at_bound, coefs = {}, {}, {}
    folds = cv_folds if cv_folds and cv_folds > 1 else (DEFAULT_FOLDS if bases is not None else 0)

    def full_fits() -> None:
        """The kept GPs, on all runs (and the prior's coefficients)."""
        for name in names:
            kernel, norm = gp_setup[name]
            if bases is None or name not in bases:
                gps[name], at_bound[name] = fit_gpr(
                    U, Y[name], n_restarts=n_restarts, seed=random_state, kernel=kernel,
                    normalize=norm,
                )  # fmt: skip
                continue
            from study.surrogate.prior_fit import fit_residual_gp

            o, H = bases[name]
            gps[name], at_bound[name], coef = fit_residual_gp(
                U, Y[name], o, H, n_restarts=n_restarts, seed=random_state, kernel=kernel,
                normalize=norm,
            )  # fmt: skip
            coefs[name] = coef.tolist()  # (into target_priors once the thread is joined)
            Y[name] = Y[name] - o - H @ coef  # the GP's own targets: the residual of the prior

    # the kept GPs need nothing from the CV: while a pooled CV keeps the pool's processes busy
    # (study.surrogate.parallel), this process fits them in a thread instead of first
    full = beside(full_fits, concurrent=folds > 1 and len(U) >= PARALLEL_MIN_POINTS)
    validation: dict[str, Any] = {}
    cv_args = (U, Y_full, fc, np.log(fs), X[:, 1] == 0.0)
    # the physics-informed surrogate's spread is calibrated on its k-fold CV (validation.py
    # std_scales), which then runs also where the report is not asked for (cv_folds 0 or 1)
    if folds > 1:
        cv_kw = {
            "folds": folds,
            "n_restarts": n_restarts,
            "seed": random_state,
            "wd_transform": transforms.get("asinh_dissipated_energy"),
        }
        # with a prior, each fold fits the attenuation to its own training part
        # (each fold refits the full fit's attenuation, its table and form kept: prior_shape)
        like = prior_block if prior_block and "invalid_nodes" in prior_block else None
        fold_priors = None if bases is None else (lambda rows: prior_bases(rows, like)[1])
        cv = cross_validate(*cv_args, gp_setup=gp_setup, priors=fold_priors, **cv_kw)
        full.result()
        if cv_folds and cv_folds > 1:
            validation = cv
        if bases is not None:
            scales = std_scales(cv)
            for name in names:
                gps[name] = scale_std(gps[name], U, Y[name], scales[name])
            validation["std_scale"] = {
                "rule": f"min({STD_SCALE_MAX:g}, max(1, q{CALIBRATION_QUANTILE:g} of the "
                f"{folds}-fold |z| / Z95))",
                "folds": folds,
                **scales,
                "uncapped": {k: float(t["q95_abs_z"]) / Z95 for k, t in cv["targets"].items()},
            }
        if cv_folds and cv_folds > 1 and bases is not None and compare_plain:
            # today's plain GPs: the default kernels, the s GP's without the xi1 amplitude
            plain_setup = {
                **gp_setup,
                "log_pull_off_force": (None, True),
                "asinh_dissipated_energy": (None, True),
                "s": (regime_kernel(zero_u, X.shape[1]), gp_setup["s"][1]),
            }
            plain = cross_validate(*cv_args, gp_setup=plain_setup, **cv_kw)
            validation["plain"] = plain
    full.result()  # (raises what the kept GPs' fit raised)
    for name, c in coefs.items():
        target_priors[name] = {**target_priors[name], "coefficients": c}
    validation["hyperparameters"] = {
        name: {
            "kernel": str(gps[name].kernel_),
            "at_bound": at_bound[name],
            "log_marginal_likelihood": float(gps[name].log_marginal_likelihood_value_),
            # the kept model's own leave-one-out (validation.leave_one_out): a collapse that
            # the folds' refits do not show
            "leave_one_out": leave_one_out(gps[name], Y_full[name]),
            "length_scales": matern_length_scales(gps[name].kernel_, U.shape[1]),
        }
        for name in names
    }
    validation["design_spacing"] = design_spacing(U, [s.name for s in specs])
    training = dict(training or {})
    training.setdefault("n_points", len(X))
    training.setdefault("n_excluded", 0)
    fit_options = {
        "n_restarts": n_restarts,
        "random_state": random_state,
        "cv_folds": cv_folds,
        "log_inputs": {s.name: s.transform == "log10" for s in specs},
        "wd_scale": transforms["asinh_dissipated_energy"]["scale"] if has_wd else None,
        "smooth_limit": smooth_limit,
        "prior": prior,
        "delta_max": None if has_dm else float(delta_max),
    }
    if wd_choice is not None:
        fit_options["wd_prior"] = wd_choice
    if noise_choice is not None:
        fit_options["wd_noise"] = noise_choice
    return Surrogate(
        specs,
        transforms,
        gps,
        U,
        Y,
        smooth,
        validation=validation,
        quality=assess(validation, training) if cv_folds and cv_folds > 1 else None,
        training=training,
        provenance=_provenance(store_path),
        fit_options=fit_options,
        prior=prior_block,
        target_priors=target_priors,
    )


#: ``prior`` of :func:`fit_dataset` / :func:`fit_store` (and ``ripple fit``) by default: the
#: physics-informed surrogate wherever Guduru's cycle applies (:func:`choose_prior`).
DEFAULT_PRIOR = "auto"


def fit_dataset(
    ds, *, store_path: str | None = None, prior: str | None = None, **kwargs
) -> Surrogate:
    """Fit a surrogate to a store-like Dataset (see :func:`training_arrays`); kwargs as
    :func:`fit_arrays`.  ``prior="auto"`` (:func:`fit_store`'s default): :func:`choose_prior`
    decides; the model's ``fit_options["prior_choice"]`` says what was chosen and why.

    Examples
    --------
    Too few usable points are refused before any fit:

    >>> import xarray as xr
    >>> ds = xr.Dataset({k: ("point", [1.0, 2.0]) for k in ("xi1", "xi2", "mu", "pull_off_force", "dissipated_energy", "pull_off_smooth")})
    >>> fit_dataset(ds)
    Traceback (most recent call last):
    ValueError: dataset: only 2 usable points (0 excluded, 0 pending); need at least 4
    """
    arr = training_arrays(ds)
    if "delta_max" not in kwargs and arr["delta_max"] is not None:
        # the study's deepest approach (the prior's cycle is taken there; recorded in the file)
        kwargs["delta_max"] = arr["delta_max"]
    if arr["training"]["n_points"] < 4:
        c = arr["training"]
        raise ValueError(
            f"{store_path or 'dataset'}: only {c['n_points']} usable points "
            f"({c['n_excluded']} excluded, {c['n_pending']} pending); need at least 4"
        )
    if prior == "auto":
        prior, why = choose_prior(ds, arr)
        choice = f"auto: {why}"
    else:
        surf = arr["surface"]
        if prior and (surf["kind"] != "concentric" or any(surf["offset"])):
            raise ValueError(
                f"prior = {prior!r}: Guduru's cycle is that of concentric ripples under a "
                f"centred sphere, and this study is {surf['kind']} with offset "
                f"{tuple(surf['offset'])}; use --prior auto or none"
            )
        choice = "physics-informed (--prior guduru)" if prior else "plain GP (--prior none)"
    model = fit_arrays(
        arr["X"],
        arr["y_fc"],
        arr["y_wd"],
        arr["smooth_table"],
        y_smooth=arr["y_smooth"],
        training=arr["training"],
        store_path=store_path,
        prior=prior,
        **kwargs,
    )
    model.fit_options["prior_choice"] = choice
    model.surface = arr["surface"]
    return model


def fit_store(
    store_path: str | Path,
    *,
    where: Mapping[str, float] | None = None,
    prior: str | None = DEFAULT_PRIOR,
    **kwargs,
) -> Surrogate:
    """Open a sweep store with :func:`study.store.open_store` and fit the surrogate to it.

    ``prior="auto"`` (the default, as ``ripple fit``'s): the physics-informed surrogate wherever
    Guduru's cycle applies (:func:`choose_prior`), else the plain GP; ``"guduru"`` or None force
    one.

    ``where``: only the points with these coordinate values, e.g. ``{"stiffness": 0.5}`` for
    one stiffness of a study with a stiffness axis, ``{"delta_max": 1.0}`` for one preload.
    Keyword arguments are passed to :func:`fit_arrays` (``n_restarts``, ``random_state``,
    ``cv_folds``, ``log_inputs``, ``wd_scale``).  Without ``log_inputs`` an axis the study's spec
    spaces logarithmically (``scale = "log"``) is a log10 input whatever its range (the range
    rule of :func:`study.surrogate.inputs.choose_input_specs` decides the others).

    Examples
    --------
    >>> fit_store("no-such-store.zarr")
    Traceback (most recent call last):
    FileNotFoundError: store no-such-store.zarr does not exist
    """
    from study.store import open_store

    p = Path(store_path)
    if not p.exists():
        raise FileNotFoundError(f"store {p} does not exist")
    ds = open_store(str(p), grid=False)
    from study.surrogate.digest import fit_digest, fit_settings

    # the whole store and the call as given: what a rerun compares (study.surrogate.digest)
    digest = fit_digest(ds, fit_settings(where, prior, kwargs))
    for name, value in (where or {}).items():
        if name not in ds.coords or "point" not in ds[name].dims:
            axes = [c for c in ds.coords if ds[c].dims == ("point",)]
            raise ValueError(f"where: {name!r} is not a point coordinate of {p} ({axes})")
        sel = np.asarray(ds[name].values == float(value))
        if not sel.any():
            have = sorted(set(np.asarray(ds[name].values).tolist()))
            raise ValueError(f"where: no point of {p} has {name} = {value:g} (values: {have})")
        ds = ds.isel(point=np.flatnonzero(sel))
    if kwargs.get("log_inputs") is None:
        kwargs["log_inputs"] = _spec_log_axes(ds.attrs.get("spec")) or None
    model = fit_dataset(ds, store_path=str(p.resolve()), prior=prior, **kwargs)
    model.fit_options["fit_digest"] = digest
    return model
