"""What a sweep store gives the surrogate's fit: the usable points, the smooth-sphere table, the
prior that applies, the axes the spec spaces logarithmically.

Units contract: as :mod:`study.surrogate.fit` (``xi1``, ``xi2``, ``mu`` dimensionless,
``delta_max`` in c_r^2 / R, ``F_c`` in 3 pi R w, ``W_d`` in 3 pi w c_r^2).  The Dataset is a
store's (:func:`study.store.open_store`, ``grid=False``) or any with its variable names.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from study.surrogate.inputs import INPUTS
from study.surrogate.model import SmoothTable

__all__ = ["choose_prior", "training_arrays"]


def _var(ds, *names):
    for n in names:
        if n in ds.variables:
            return ds[n]
    return None


def training_arrays(ds) -> dict[str, Any]:
    """Pull the usable points and the smooth-sphere table out of a store Dataset.

    A point is used when its status is ``'done'``, it converged, and its pull-off force is finite
    and positive and its dissipated energy finite.  Points with ``xi1 == 0`` (smooth-sphere rows, if
    the store keeps them among the points) feed the smooth table, not the GP: their ``xi1`` is
    meaningless and would forbid the log transform.

    A store whose points carry ``delta_max`` (an axis of the study) gets it as a fourth column of
    ``X`` where it varies among the used points; one value is the study's ``delta_max``.

    Returns a dict with ``X, y_fc, y_wd, y_smooth, smooth_table, training`` (the counts) and
    ``delta_max`` (the study's single value, or None where it is the fourth column).

    A load-controlled store (stiffness 0) has W_d null at every point: its points are used for
    F_c and s, ``y_wd`` is NaN, and the model gets no W_d GP (:func:`fit_arrays`).

    Raises
    ------
    ValueError
        The points' stage stiffness varies (fit one stiffness at a time: ``fit_store(where=)``).

    Examples
    --------
    A failed point is excluded; its force would not be a fact:

    >>> import xarray as xr
    >>> cols = {k: ("point", [1.0, 2.0, 3.0]) for k in ("xi1", "xi2", "mu", "pull_off_force", "dissipated_energy", "pull_off_smooth")}
    >>> ds = xr.Dataset({**cols, "status": ("point", ["done", "failed", "done"])})
    >>> arr = training_arrays(ds)
    >>> arr["X"].shape, arr["training"]["n_failed"]
    ((2, 3), 1)
    """
    cols = list(INPUTS) + (["delta_max"] if "delta_max" in ds.variables else [])
    X = np.column_stack([np.asarray(ds[n].values, dtype=float).ravel() for n in cols])
    n = len(X)
    fc = np.asarray(ds["pull_off_force"].values, dtype=float).ravel()
    wd = np.asarray(ds["dissipated_energy"].values, dtype=float).ravel()
    status = (
        np.asarray(ds["status"].values).astype(str).ravel()
        if "status" in ds.variables
        else np.full(n, "done")
    )
    conv = (
        np.asarray(ds["converged"].values).astype(bool).ravel()
        if "converged" in ds.variables
        else np.ones(n, bool)
    )
    fsv = _var(ds, "pull_off_smooth")
    fs = np.asarray(fsv.values, dtype=float).ravel() if fsv is not None else np.full(n, np.nan)

    done = status == "done"
    smooth_rows = done & (X[:, 0] == 0.0)
    if "stiffness" in ds.variables:
        k = np.asarray(ds["stiffness"].values, dtype=float).ravel()[done]
        if np.unique(k).size > 1:
            raise ValueError(
                f"the store's stage stiffness varies (K in {sorted(set(k.tolist()))}): a model "
                "describes one stiffness; fit one at a time (fit_store(path, where={'stiffness': "
                "K}), ripple fit --stiffness K)"
            )
    surface = _surface(ds, done)
    finite_fc = np.isfinite(fc) & (fc > 0) & np.all(np.isfinite(X), axis=1)
    # Under load control (stiffness 0) W_d is null at every point: the points still fit F_c and
    # s, and the model has no W_d GP (its W_d answers are null); else a point needs its W_d.
    no_wd = not np.any(done & conv & finite_fc & np.isfinite(wd) & ~smooth_rows)
    finite = finite_fc & (np.isfinite(wd) | no_wd)
    use = done & conv & finite & ~smooth_rows
    counts = {
        "n_total": int(n),
        "n_points": int(use.sum()),
        "n_excluded": int((~use & ~smooth_rows).sum()),
        "n_pending": int((status == "pending").sum()),
        "n_failed": int((status == "failed").sum()),
        "n_unconverged": int((done & ~conv).sum()),
        "n_nonfinite": int((done & conv & ~finite & ~smooth_rows).sum()),
        "n_smooth_rows": int(smooth_rows.sum()),
        **({"dissipated_energy": "null at every point (load control): no W_d GP"} if no_wd else {}),
    }

    # Smooth-sphere table: the store's own table when present, else the per-point references.
    tmu = _var(ds, "smooth_mu")
    tfc = _var(ds, "smooth_pull_off_force")
    tst = _var(ds, "smooth_status")
    mus, fss = [], []
    if tmu is not None and tfc is not None:
        t_ok = np.ones(tmu.size, bool)
        if tst is not None:  # only finished reference runs
            t_ok = np.asarray(tst.values).astype(str).ravel() == "done"
        mus.append(np.asarray(tmu.values, dtype=float).ravel()[t_ok])
        fss.append(np.asarray(tfc.values, dtype=float).ravel()[t_ok])
        counts["smooth_table_source"] = "store table (smooth_mu, smooth_pull_off_force)"
    else:
        sel = done & np.isfinite(fs) & (fs > 0)
        mus.append(X[sel, 2])
        fss.append(fs[sel])
        if smooth_rows.any():
            mus.append(X[smooth_rows & conv & finite, 2])
            fss.append(fc[smooth_rows & conv & finite])
        counts["smooth_table_source"] = "per-point pull_off_smooth"
    mu_t, fs_t = np.concatenate(mus), np.concatenate(fss)
    if not np.any(np.isfinite(fs_t) & (fs_t > 0)):
        raise ValueError("the store has no smooth-sphere pull-off force (smooth table is empty)")
    delta_max = ds.attrs.get("delta_max")
    if X.shape[1] == 4:
        dms = np.unique(X[use, 3])
        if dms.size <= 1:  # one preload among the used points: the study's, no input
            delta_max = float(dms[0]) if dms.size else delta_max
            X = X[:, :3]
        else:
            delta_max = None
    return {
        "surface": surface,
        "delta_max": None if X.shape[1] == 4 else float(1.0 if delta_max is None else delta_max),
        "X": X[use],
        "y_fc": fc[use],
        "y_wd": wd[use],
        "y_smooth": fs[use],
        "smooth_table": SmoothTable.from_any({"mu": mu_t, "pull_off_force": fs_t}),
        "training": counts,
    }


def _surface(ds, done: np.ndarray) -> dict:
    """The study's surface block (:mod:`study.surrogate.surface`): the store's ``surface`` and
    ``offset`` attributes (none: concentric, centred), x the points' where ``offset_x`` is an
    axis, which must then be one value among them (a model describes one offset)."""
    from study.surrogate.surface import surface_block

    off = list(ds.attrs.get("offset") or (0.0, 0.0))
    if "offset_x" in ds.variables:
        ox = np.unique(np.asarray(ds["offset_x"].values, dtype=float).ravel()[done])
        if ox.size > 1:
            raise ValueError(
                f"the store's offset varies (offset_x in {sorted(ox.tolist())}): a model "
                "describes one surface and offset; fit one at a time (fit_store(path, "
                "where={'offset_x': X}), ripple fit --offset-x X)"
            )
        off[0] = float(ox[0]) if ox.size else off[0]
    return surface_block(str(ds.attrs.get("surface") or "concentric"), off)


def choose_prior(ds, arr: dict) -> tuple[str | None, str]:
    """The prior ``"auto"`` stands for, and why: Guduru's displacement-controlled cycle at one
    preload (``"guduru"``) wherever the study is one, else the plain GP (None).

    It does not apply where the preload varies (the prior is the cycle at one delta_max; the
    model then has delta_max as a fourth input) or where the stage is compliant or the load
    controlled (stiffness < inf: another instrument than Guduru's cycle).

    Examples
    --------
    >>> choose_prior(None, {"delta_max": None})[0] is None  # delta_max varies: the plain GP
    True
    """
    surf = arr.get("surface") or {"kind": "concentric", "offset": [0.0, 0.0]}
    if surf["kind"] != "concentric":
        return None, (
            f"plain GP: the surface is {surf['kind']} (straight ripples); Guduru's cycle is that "
            "of concentric ripples under a centred sphere"
        )
    if any(surf["offset"]):
        return None, (
            f"plain GP: the sphere is off the ripples' centre by {tuple(surf['offset'])} "
            "(Guduru's cycle is that of a centred sphere)"
        )
    if arr["delta_max"] is None:
        return None, "plain GP: delta_max varies (Guduru's cycle is the prior at one preload)"
    if "stiffness" in ds.variables:
        k = np.asarray(ds["stiffness"].values, dtype=float).ravel()
        k = k[np.isfinite(k) | np.isinf(k)]
        if k.size and not np.all(np.isinf(k)):
            return None, (
                f"plain GP: stage stiffness K = {float(k[0]):g} (Guduru's cycle is under "
                "displacement control, K = inf)"
            )
    return "guduru", (
        f"physics-informed: Guduru's cycle at delta_max = {arr['delta_max']:g} as the prior of "
        "ln F_c and s (--prior none: the plain GP)"
    )


def _spec_log_axes(spec_json: str | None) -> dict[str, bool]:
    """``{axis: True}`` for the spec's log-spaced bounded axes (a sample or a grid's range)."""
    if not spec_json:
        return {}
    try:
        axes = json.loads(spec_json).get("axes", {})
    except (TypeError, ValueError):
        return {}
    return {k: True for k, v in axes.items() if isinstance(v, dict) and v.get("scale") == "log"}
