"""Adaptive sampling of the strengthening/weakening boundary with the surrogate's regime GP.

The acquisition works on the regime GP ``s = ln(F_c / F_c,smooth(mu))`` (dimensionless; inputs
``xi1``, ``xi2``, ``mu`` dimensionless, see :mod:`study.surrogate.model` for the units contract):

* straddle (Bryan et al. 2005): ``a(x) = 1.96 sigma_s(x) - |mu_s(x)|``, large where the boundary
  ``s = 0`` may pass and the GP is unsure of the sign;
* maximum variance ``sigma_s(x)`` for a fraction of the picks, so that the design keeps exploring
  regions where the straddle rule is confidently (but perhaps wrongly) certain.

Both are evaluated on a dense scrambled Sobol candidate set inside the training box (the unit cube
of the model's input transform, over ``delta_max`` too where it is the model's fourth input): in
3-D or 4-D that is cheaper and more robust than optimising the acquisition by gradients.  A batch for the cluster is built by a kriging believer loop (as emukit's
``GreedyBatchPointCalculator``): the chosen point is added with ``y = predicted mean``, the GP is
refit with ``optimizer=None`` (hyperparameters fixed), which shrinks ``sigma`` around it, and the
next point is chosen.  Hyperparameters are refit once per batch, after the real evaluations.

The regime GP knows ``s(xi1, 0, mu) = 0`` (see :class:`study.surrogate.kernels.LinearFactor`):
its std vanishes on the ``xi2 = 0`` plane, so neither rule spends runs there, and an initial design
need not either (``benchmarks/bench_surrogate.py --real`` starts from an 8-point Sobol sample).
Candidates are drawn inside the training box unless ``bounds`` says otherwise, so the initial
design should span the range of interest.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import qmc

from study.surrogate.fit import fit_store
from study.surrogate.gpr import blas_threads, refit_fixed
from study.surrogate.io import load
from study.surrogate.model import Z95, Surrogate

__all__ = [
    "candidate_box",
    "is_variance_pick",
    "refine",
    "select_batch",
    "sobol_candidates",
    "straddle",
    "study_bounds",
]


def straddle(mean: np.ndarray, std: np.ndarray, threshold: float = 0.0, kappa: float = Z95):
    """Straddle acquisition ``kappa sigma - |mean - threshold|`` (Bryan et al. 2005).

    Examples
    --------
    Largest where the mean is near the threshold and the std large:

    >>> straddle(np.array([0.0, 1.0]), np.array([1.0, 1.0]), kappa=2.0).tolist()
    [2.0, 1.0]
    """
    return kappa * np.asarray(std) - np.abs(np.asarray(mean) - threshold)


def sobol_candidates(n: int, seed: int = 0, d: int = 3) -> np.ndarray:
    """``n`` scrambled Sobol points in the unit cube (rounded up to a power of two for balance).

    Examples
    --------
    >>> sobol_candidates(5, d=2).shape  # 5 rounded up to 8
    (8, 2)
    """
    m = max(1, int(np.ceil(np.log2(max(n, 2)))))
    return qmc.Sobol(d=d, scramble=True, seed=seed).random_base2(m)


def is_variance_pick(i: int, fraction: float) -> bool:
    """Whether the ``i``-th pick (0-based, counted over the whole refinement) is a max-variance one.

    Spreads the variance picks evenly: pick ``i`` is one when ``floor((i + 1) f) > floor(i f)``.

    Examples
    --------
    With a fraction of 1/4 every fourth pick is a max-variance one:

    >>> [i for i in range(8) if is_variance_pick(i, 0.25)]
    [3, 7]
    """
    if fraction <= 0:
        return False
    return int(np.floor((i + 1) * fraction)) > int(np.floor(i * fraction))


def candidate_box(
    model: Surrogate, bounds: Mapping[str, tuple[float, float]] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners, in the model's unit cube, of the box candidates are drawn from.

    The training box is ``[0, 1]`` per input, or the single value 0 for a constant input (e.g. a
    study at one mu).  ``bounds`` replaces it per input (original units), e.g. by the study's own
    domain when the data do not reach its edges yet; outside the training box the GP extrapolates,
    and its variance says so.

    Examples
    --------
    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.5] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> model = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> lo, hi = candidate_box(model)
    >>> lo.tolist(), hi.tolist()  # mu is constant: its box is the single value 0
    ([0.0, 0.0, 0.0], [1.0, 1.0, 0.0])
    """
    lo = np.zeros(len(model.inputs))
    hi = np.array([s.u_max for s in model.inputs])
    for j, spec in enumerate(model.inputs):
        if bounds is None or spec.name not in bounds:
            continue
        a, b = (float(v) for v in bounds[spec.name])
        if not (np.isfinite(a) and np.isfinite(b) and a <= b):
            raise ValueError(f"bounds[{spec.name!r}] = ({a:g}, {b:g}) is not a finite interval")
        lo[j], hi[j] = spec.to_unit(np.array(a)), spec.to_unit(np.array(b))
    return lo, hi


def study_bounds(store_path: str | Path) -> dict[str, tuple[float, float]]:
    """The domain a store's spec declares: ``{name: (min, max)}`` per axis (grids: their extent;
    ``delta_max`` and ``stiffness`` too where they are axes).

    Examples
    --------
    >>> study_bounds("no-such-store.zarr")
    Traceback (most recent call last):
    FileNotFoundError: no store at no-such-store.zarr
    """
    from study.spec import SweepSpec
    from study.store import open_group

    spec = SweepSpec.from_dict(json.loads(open_group(Path(store_path), mode="r").attrs["spec"]))
    out = {}
    for name, ax in spec.axes.items():
        vals = np.asarray(ax.grid_values() if not ax.is_sampled else (ax.min, ax.max), float)
        out[name] = (float(vals.min()), float(vals.max()))
    return out


def _check_columns(store_path: str | Path, model: Surrogate) -> None:
    """Refuse a model whose inputs are not the store's point columns (what extend_sweep takes)."""
    from study.store import open_group, point_axes

    if not (Path(store_path) / "zarr.json").exists():
        return  # not a store (yet): the extend callable that writes it answers for its columns
    from study.store import study_surface

    root = open_group(Path(store_path), mode="r")
    axes = point_axes(root)
    if tuple(axes) != model.input_names:
        raise ValueError(
            f"{store_path}: its points are ({', '.join(axes)}) but the model's inputs are "
            f"({', '.join(model.input_names)}); refine needs a model fitted to this store "
            "(a stiffness or offset_x axis: one model per value, which refine cannot extend)"
        )
    kind, offset = study_surface(root)
    have = model.surface
    if have["kind"] != kind or tuple(have["offset"]) != offset:
        raise ValueError(
            f"{store_path}: its study is {kind} with offset {offset} but the model describes "
            f"{have['kind']} with offset {tuple(have['offset'])}; refine needs a model fitted "
            "to this store"
        )


def select_batch(
    model: Surrogate,
    q: int,
    *,
    n_candidates: int = 4096,
    variance_fraction: float = 0.25,
    seed: int = 0,
    start_index: int = 0,
    exclude_tol: float = 1e-6,
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> np.ndarray:
    """Choose ``q`` new points (original units, ``(q, n_inputs)``: xi1, xi2, mu[, delta_max]) by
    straddle/max-variance + believer.

    Parameters
    ----------
    model : Surrogate
        Fitted surrogate; its ``s`` GP drives the choice.
    q : int
        Number of points in the batch.
    n_candidates : int
        Size of the Sobol candidate set inside the training box.
    variance_fraction : float
        Fraction of picks made by maximum variance instead of straddle (0 to 1).
    seed : int
        Seed of the Sobol scrambling.
    start_index : int
        Global index of the first pick, so that variance picks stay evenly spread over batches.
    exclude_tol : float
        Candidates closer than this (unit-cube distance) to a training point are dropped, since a
        re-run of an existing point teaches nothing.
    bounds : dict, optional
        ``{name: (lo, hi)}`` in original units: the box the candidates fill (e.g. the study's
        domain, :func:`study_bounds`); inputs not named, and all by default, use the training box.

    Examples
    --------
    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.5] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> model = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> select_batch(model, 3, n_candidates=64).shape
    (3, 3)
    """
    if q < 1:
        raise ValueError(f"batch size q = {q} must be >= 1")
    if not 0.0 <= variance_fraction <= 1.0:
        raise ValueError(f"variance_fraction = {variance_fraction} must be in [0, 1]")
    # one candidate dimension per input: delta_max too, where it is the model's fourth input
    C = sobol_candidates(max(n_candidates, 2 * q), seed=seed, d=len(model.inputs))
    lo, hi = candidate_box(model, bounds)
    C = lo + C * (hi - lo)
    d_min = np.min(np.linalg.norm(C[:, None, :] - model.X_train[None, :, :], axis=-1), axis=1)
    C = C[d_min > exclude_tol]
    if len(C) < q:
        raise ValueError(f"only {len(C)} candidates left for a batch of {q}; raise n_candidates")
    gp0 = model.gps["s"]
    X_aug = model.X_train.copy()
    y_aug = model.y_train["s"].copy()
    gp = gp0
    # With a physics prior (format 3) the GP models the residual of the prior: the straddle is on
    # the whole mean, the believer's pretend observation on the residual (0 without a prior).
    prior_s = model.prior_mean(C, "s")
    chosen = []
    with blas_threads(len(X_aug) + q):
        for i in range(q):
            m, sd = gp.predict(C, return_std=True)
            var_pick = is_variance_pick(start_index + i, variance_fraction)
            j = int(np.argmax(sd if var_pick else straddle(m + prior_s, sd)))
            chosen.append(C[j])
            # Kriging believer: pretend we observed the mean there, with hyperparameters fixed.
            X_aug = np.vstack([X_aug, C[j]])
            y_aug = np.append(y_aug, m[j])
            C = np.delete(C, j, axis=0)
            prior_s = np.delete(prior_s, j)
            if i + 1 < q:
                # same GP class, kernel tree (the smooth-sphere factor included) and nugget
                gp = refit_fixed(gp0, X_aug, y_aug)
    return model.from_unit(np.asarray(chosen))


def refine(
    store_path: str | Path,
    model: Surrogate | str | Path,
    budget: int,
    *,
    batch: int | None = None,
    n_candidates: int = 4096,
    variance_fraction: float = 0.25,
    seed: int = 0,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    cv_folds: int | None = None,
    extend: Callable[..., Any] | None = None,
    sweep_kwargs: dict | None = None,
    log: Callable[[str], None] | None = None,
    wait: bool | float = False,
) -> tuple[Surrogate, np.ndarray]:
    """Spend ``budget`` solver runs on the regime boundary, in batches, refitting after each.

    Each batch is chosen by :func:`select_batch`, run through ``extend`` (default
    :func:`study.sweep.extend_sweep`, which appends the points to the store and evaluates them on
    the Dask cluster), and the surrogate is refit to the whole store (hyperparameters included,
    cross-validation only after the last batch, since it is the expensive part).  Fit options
    (restarts, seed, log transforms, the physics prior) are the model's own, so the refit stays
    comparable;
    ``cv_folds=None`` also takes the model's.  ``bounds`` is passed to :func:`select_batch`
    (default: the training box; :func:`study_bounds` gives the store's declared domain).

    The whole refinement holds the store's writer lease (:mod:`study.store.lease`; ``wait`` as for
    :func:`study.sweep.run_sweep`): no other sweep writes between a batch and the refit that
    chooses the next one, and each batch's ``extend`` runs under the same lease.

    A store whose ``delta_max`` is an axis (the model's fourth input) is refined over it too: the
    points are ``(xi1, xi2, mu, delta_max)``, the store's columns.  A store with a stiffness axis
    is refused (a model describes one stiffness).

    Returns
    -------
    (Surrogate, ndarray)
        The refit model and the ``(budget, n_inputs)`` points that were added.
    """
    if budget < 1:
        raise ValueError(f"budget = {budget} must be >= 1")
    batch = budget if batch is None else batch
    if batch < 1:
        raise ValueError(f"batch = {batch} must be >= 1")
    if extend is None:
        from study.sweep import extend_sweep as extend
    if not isinstance(model, Surrogate):
        model = load(model)
    opts = dict(model.fit_options)
    fit_kw = {
        "n_restarts": int(opts.get("n_restarts", 5)),
        "random_state": int(opts.get("random_state", 0)),
        "log_inputs": opts.get("log_inputs"),
    }
    # A model written before the option existed (format version 1) is refit with the limit,
    # unless it mapped xi2 through log10 (the limit needs xi2 = 0 inside a linear map).
    old_log_xi2 = bool((fit_kw["log_inputs"] or {}).get("xi2", False))
    fit_kw["smooth_limit"] = bool(opts.get("smooth_limit", not old_log_xi2))
    # the model's own choice: a physics-informed model is refit with its prior (at the store's
    # delta_max, which fit_store reads), a plain one stays plain (fit_store's default is "auto")
    fit_kw["prior"] = opts.get("prior") or None
    folds = int(opts.get("cv_folds", 5)) if cv_folds is None else int(cv_folds)
    from study.store.lease import held
    from study.sweep import new_run_id

    notices = log or (lambda m: None)
    with held(store_path, run_id=new_run_id(), command="refine", wait=wait, log=notices):
        _check_columns(store_path, model)  # (under the lease: a second writer is refused first)
        added = []
        done = 0
        k = 0
        while done < budget:
            q = min(batch, budget - done)
            pts = select_batch(
                model,
                q,
                n_candidates=n_candidates,
                variance_fraction=variance_fraction,
                seed=seed + k,
                start_index=done,
                bounds=bounds,
            )
            if log:
                log(f"batch {k + 1}: {q} points -> {store_path}")
            extend(str(store_path), pts, **(sweep_kwargs or {}))
            added.append(pts)
            done += q
            k += 1
            last = done >= budget
            model = fit_store(store_path, cv_folds=folds if last else 0, **fit_kw)
        return model, np.vstack(added)
