"""Reference evaluator of the surrogate in pure numpy (no scikit-learn, no scipy).

This file is the executable half of ``docs/surrogate-format.md``: it reads the JSON model written by
:meth:`study.surrogate.Surrogate.save` and evaluates, for each Gaussian process, the posterior mean

    m(x) = y_std * (k(u(x), U) . alpha) + y_mean,     then the inverse target transform,

with ``u`` the input transform to the unit cube, ``U`` the stored training inputs (already in the
unit cube), ``k`` the stored kernel tree and ``alpha`` the stored ``alpha_`` weights, and the
predictive standard deviation

    sigma(x) = y_std * sqrt(max(0, k(u, u) - v . v)),   L v = k(U, u),   L L^T = K(U, U) + nugget I,

from the Cholesky factor ``L`` of the training covariance (the WhiteKernel's noise level on its
diagonal, and in ``k(u, u)``), recomputed here from the stored kernel and training inputs.
:func:`predict` returns every quantity ``ripple query`` prints, with the key names it prints.
It is short on purpose so that it can be rewritten in another language line by line.
It reads format versions 1 to 8 (version 2 adds the ``LinearFactor`` kernel class and stores
``y_mean = 0`` for the regime GP, which the formulas above need no change for; version 3 adds the
physics prior's mean, :mod:`study.surrogate.prior`; version 4 a fourth input, ``delta_max``, where
the study's preload varies: one more column of ``u`` and of ``X_train``, nothing else changes;
version 5 names the surface the model describes, :mod:`study.surrogate.surface`, which changes
no number but which queries it answers; version 6 the prior's flattening factor, a second
factor of the amplitude in :mod:`study.surrogate.prior`; version 7 a mu axis of the prior's s
table, read trilinearly there; version 8 the kernel class ``AmplitudeWhite``, a noise level
``noise_level * gain ** |u_dim - zero|`` in place of the WhiteKernel's one).  The inverse
target transforms are the table of :mod:`study.surrogate.transforms` and the smooth-sphere
reference the rule of :mod:`study.smooth_reference`, both numpy only, the same ones the fit uses;
importing this module imports neither scikit-learn nor scipy.  The kernel tree ``k`` is evaluated
in :mod:`study.surrogate.eval_kernels`, a file read and checked in :mod:`study.surrogate.eval_check`
(their functions importable from here as well).

Units contract: inputs ``xi1``, ``xi2``, ``mu`` are dimensionless (Guduru units), ``delta_max``
(the optional fourth) in c_r^2 / R; the pull-off
force is returned in units of 3 pi R w, the dissipated energy in units of 3 pi w c_r^2, and ``s`` is
the dimensionless ``ln(F_c / F_c,smooth(mu))``.

Usage::

    from study.surrogate.eval import load, load_json, mean, predict, records
    model = load_json("model.json")
    out = mean(model, xi1, xi2, mu)   # dict: pull_off_force, dissipated_energy, s, pull_off_smooth
    model = load("model.json")        # checked (schema, shapes, weights) and factored once
    recs = records(predict(model, xi1, xi2, mu))   # one dict per point, as ripple query prints
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from study import smooth_reference
from study.surrogate import prior, transforms
from study.surrogate.eval_check import (
    READABLE_VERSIONS,
    SCHEMA_NAME,
    SCHEMA_VERSION,
    check,
    load,
    read_checked,
    read_model_file,
)
from study.surrogate.eval_kernels import factor, kernel_auto, kernel_cross, kernel_diag
from study.surrogate.inputs import BOX_TOL, query_inputs

__all__ = [
    "BOX_TOL",
    "OUTPUT_KEYS",
    "READABLE_VERSIONS",
    "SCHEMA_NAME",
    "SCHEMA_VERSION",
    "Z95",
    "bounds",
    "check",
    "json_ready",
    "kernel_auto",
    "kernel_cross",
    "kernel_diag",
    "latent",
    "latent_mean",
    "load",
    "load_json",
    "mean",
    "outside_box",
    "predict",
    "read_checked",
    "read_model_file",
    "records",
    "smooth_pull_off",
    "study_delta_max",
    "to_unit_cube",
]

#: Two-sided 95% normal quantile (Phi^-1(0.975)); the intervals are m -/+ Z95 sigma.
Z95 = 1.959963984540054
#: The keys of one prediction (one answer line of ``ripple query``), in their order; ``outside``
#: (the names of the inputs outside the training box) comes last.
OUTPUT_KEYS = (
    "xi1",
    "xi2",
    "mu",
    "pull_off_force",
    "pull_off_force_std",
    "pull_off_force_lo95",
    "pull_off_force_hi95",
    "dissipated_energy",
    "dissipated_energy_std",
    "dissipated_energy_lo95",
    "dissipated_energy_hi95",
    "s",
    "s_std",
    "p_strengthening",
    "pull_off_smooth",
    "strengthening_ratio",
    "extrapolated",
    "outside",
)


def load_json(path: str | Path) -> dict:
    """Read a model file as a plain dict (no validation beyond JSON syntax).

    Examples
    --------
    >>> load_json("no-such-model.json")
    Traceback (most recent call last):
    FileNotFoundError: [Errno 2] No such file or directory: 'no-such-model.json'
    """
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def to_unit_cube(model: dict, xi1, xi2, mu, *more) -> np.ndarray:
    """Map raw inputs (``xi1, xi2, mu`` and, for a model with a fourth input, ``delta_max``) to
    the unit cube of the training box; returns an ``(n, n_inputs)`` array.

    Examples
    --------
    >>> box = [{"name": n, "transform": "linear", "lo": 0.0, "hi": 2.0, "scale": 2.0} for n in ("xi1", "xi2", "mu")]
    >>> to_unit_cube({"inputs": box}, 1.0, [0.0, 2.0], 2.0).tolist()
    [[0.5, 0.0, 1.0], [0.5, 1.0, 1.0]]
    """
    vals = (xi1, xi2, mu, *more)
    if len(vals) != len(model["inputs"]):
        names = ", ".join(s["name"] for s in model["inputs"])
        raise ValueError(f"this model has {len(model['inputs'])} inputs ({names}), got {len(vals)}")
    cols = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in vals))
    u = []
    for spec, col in zip(model["inputs"], cols, strict=True):
        t = np.log10(col.ravel()) if spec["transform"] == "log10" else col.ravel()
        u.append((t - spec["lo"]) / spec["scale"])
    return np.stack(u, axis=1)


def latent_mean(model: dict, target: str, u: np.ndarray) -> np.ndarray:
    """Posterior mean of one target's GP in its transformed space at unit-cube inputs ``u``.

    Examples
    --------
    One RBF GP on two training points: at the first, ``k(u, U) = (1, e^-1.5)``, so the mean
    is ``y_std * alpha_0 + y_mean`` for ``alpha = (1, 0)``:

    >>> gp = {"kernel": {"class": "RBF", "length_scale": 1.0}, "alpha_": [1.0, 0.0], "y_mean": 0.5, "y_std": 2.0}
    >>> latent_mean({"X_train": [[0, 0, 0], [1, 1, 1]], "targets": {"s": gp}}, "s", np.zeros((1, 3)))
    array([2.5])
    """
    gp = model["targets"][target]
    U = np.asarray(model["X_train"], dtype=float)
    k = kernel_cross(gp["kernel"], u, U)
    m = gp["y_std"] * (k @ np.asarray(gp["alpha_"], dtype=float)) + gp["y_mean"]
    return m + prior.prior_mean(model, target, u)  # 0 without a prior (versions 1, 2)


def smooth_pull_off(model: dict, mu) -> np.ndarray:
    """Smooth-sphere pull-off force from ``smooth_table``: linear in (ln mu, ln F), the node's value
    at a node, clamped at the ends (the one rule of :mod:`study.smooth_reference`, numpy only).

    Examples
    --------
    >>> smooth_pull_off({"smooth_table": {"mu": [1.0, 4.0], "pull_off_force": [0.5, 0.8]}}, 4.0)
    array(0.8)
    """
    tab = model["smooth_table"]
    return smooth_reference.pull_off_force(tab["mu"], tab["pull_off_force"], mu, outside="clamp")


def mean(model: dict, xi1, xi2, mu, *more) -> dict[str, np.ndarray]:
    """Mean predictions in original units, flattened over the broadcast inputs (``more``: the
    fourth input, ``delta_max``, of a version-4 model that has it).

    ``pull_off_force`` and ``dissipated_energy`` are the back-transformed latent means (the
    medians of the predictive distributions, since both transforms are monotonic).

    Examples
    --------
    A model fitted on 8 points (see :func:`study.surrogate.fit_arrays`) reproduces its
    training force to the GP's noise (the fit's white-noise floor):

    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.5] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> fit = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> bool(abs(mean(fit.to_json(), 2.0, 0.1, 1.5)["pull_off_force"][0] - 0.7) < 0.01)
    True
    """
    u = to_unit_cube(model, xi1, xi2, mu, *more)
    out = {}
    for name, gp in model["targets"].items():
        out[gp["output"]] = transforms.inverse(gp["transform"], latent_mean(model, name, u))
    mu_flat = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (xi1, xi2, mu)))[2].ravel()
    out.setdefault("dissipated_energy", np.full(len(u), np.nan))  # no W_d GP (version 4)
    out["pull_off_smooth"] = smooth_pull_off(model, mu_flat)
    return out


# --- the full prediction: standard deviations, intervals, probabilities, the box ------------------


def latent(model: dict, target: str, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and standard deviation of one target's GP in its transformed space.

    Examples
    --------
    At a training point of a noise-free GP the posterior std is zero (round-off aside):

    >>> gp = {"kernel": {"class": "RBF", "length_scale": 1.0}, "alpha_": [1.0, 0.0], "y_mean": 0.0, "y_std": 1.0}
    >>> m, sd = latent({"X_train": [[0, 0, 0], [1, 1, 1]], "targets": {"s": gp}}, "s", np.zeros((1, 3)))
    >>> float(m[0]), bool(sd[0] < 1e-4)
    (1.0, True)
    """
    gp = model["targets"][target]
    U, alpha, _, L_inv = factor(model, target)
    k = kernel_cross(gp["kernel"], u, U)
    m = gp["y_std"] * (k @ alpha) + gp["y_mean"] + prior.prior_mean(model, target, u)
    v = L_inv @ k.T  # L v = k(U, u), L lower triangular
    var = kernel_diag(gp["kernel"], u) - np.einsum("ij,ij->j", v, v)
    # Round-off can leave a tiny negative variance at a training point: it is 0.
    return m, gp["y_std"] * np.sqrt(np.maximum(var, 0.0))


def outside_box(model: dict, u: np.ndarray) -> dict[str, np.ndarray]:
    """Per input, True where ``u < -BOX_TOL`` or ``u > (hi - lo) / scale + BOX_TOL``.

    Examples
    --------
    >>> box = [{"name": n, "transform": "linear", "lo": 0.0, "hi": 2.0, "scale": 2.0} for n in ("xi1", "xi2", "mu")]
    >>> outside_box({"inputs": box}, np.array([[0.5, 1.2, 0.0]]))["xi2"].tolist()
    [True]
    """
    out = {}
    for j, spec in enumerate(model["inputs"]):
        u_max = (float(spec["hi"]) - float(spec["lo"])) / float(spec["scale"])
        out[spec["name"]] = (u[:, j] < -BOX_TOL) | (u[:, j] > u_max + BOX_TOL)
    return out


def _phi(x: np.ndarray) -> np.ndarray:
    """Standard normal CDF, Phi(x) = erfc(-x / sqrt 2) / 2."""
    return np.array([0.5 * math.erfc(-float(t) / math.sqrt(2.0)) for t in np.ravel(x)])


def study_delta_max(model: dict) -> float | None:
    """The single ``delta_max`` a model without that input was fitted at (``fit_options``, or the
    prior's), None where it is an input or the file does not record it.

    Examples
    --------
    >>> model = {"inputs": [{"name": "xi1"}], "fit_options": {"delta_max": 1.5}}
    >>> study_delta_max(model)
    1.5
    """
    if any(s["name"] == "delta_max" for s in model["inputs"]):
        return None
    v = (model.get("fit_options") or {}).get("delta_max")
    if v is None:
        v = (model.get("prior") or {}).get("delta_max")
    return None if v is None else float(v)


def _inputs(model: dict, xi1, xi2, mu, delta_max=None):
    names = tuple(s["name"] for s in model["inputs"])
    cols, dm = query_inputs(names, study_delta_max(model), xi1, xi2, mu, delta_max)
    for spec, a in zip(model["inputs"], cols, strict=True):
        if spec["transform"] == "log10" and np.any(a <= 0):
            raise ValueError(f"{spec['name']} must be > 0 (the model uses log10 {spec['name']})")
    flat = [c.ravel() for c in cols]
    return flat, (None if dm is None else np.broadcast_to(dm, cols[0].shape).ravel())


def predict(model: dict, xi1, xi2, mu, delta_max=None) -> dict[str, np.ndarray]:
    """Everything ``ripple query`` prints, flattened over the broadcast inputs.

    ``delta_max`` (c_r^2 / R): the fourth input of a version-4 model that has it (required
    there); a model without it answers at its study's single delta_max, which ``delta_max`` may
    repeat (anything else is refused).  Where given, ``delta_max`` is a key of the answer, after
    ``mu``.

    Keys: :data:`OUTPUT_KEYS` (``outside`` as ``outside_<input>`` boolean arrays).  For each GP
    the median ``v = inverse(m)``, ``v_lo95, v_hi95 = inverse(m -/+ Z95 sigma)``,
    ``v_std = |d inverse/dy (m)| sigma`` (delta method, original units); ``dissipated_energy`` and
    its interval clipped at 0; ``s``, ``s_std`` the regime GP's ``m``, ``sigma`` themselves;
    ``p_strengthening = Phi(m_s / max(sigma_s, 1e-300))``; ``strengthening_ratio = exp(m_s)``;
    ``pull_off_smooth`` the smooth table's rule (clamped).

    Raises
    ------
    ValueError
        If an input is not finite, or <= 0 where the model maps it by log10.

    Examples
    --------
    The whole answer of one query (keys :data:`OUTPUT_KEYS`), here from a model fitted on 8 points:

    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.5] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> model = check(fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0).to_json())
    >>> out = predict(model, 5.0, 0.15, 1.5)
    >>> bool(out["pull_off_force_lo95"][0] < out["pull_off_force"][0] < out["pull_off_force_hi95"][0])
    True
    >>> out["extrapolated"].tolist(), predict(model, 50.0, 0.15, 1.5)["outside_xi1"].tolist()
    ([False], [True])
    """
    cols, dm = _inputs(model, xi1, xi2, mu, delta_max)
    x1, x2, m3 = cols[:3]
    u = to_unit_cube(model, *cols)
    out: dict[str, np.ndarray] = {"xi1": x1.copy(), "xi2": x2.copy(), "mu": m3.copy()}
    if dm is not None:
        out["delta_max"] = dm.copy()
    lat = {}
    for name, gp in model["targets"].items():
        m, sd = latent(model, name, u)
        lat[gp["output"]] = (m, sd)
        tr, key = gp["transform"], gp["output"]
        out[key] = transforms.inverse(tr, m)
        out[key + "_std"] = np.abs(transforms.inverse_derivative(tr, m)) * sd
        out[key + "_lo95"] = transforms.inverse(tr, m - Z95 * sd)
        out[key + "_hi95"] = transforms.inverse(tr, m + Z95 * sd)
    if "dissipated_energy" not in out:  # no W_d GP (version 4, load control): W_d is NaN
        for k in ("", "_std", "_lo95", "_hi95"):
            out["dissipated_energy" + k] = np.full(len(x1), np.nan)
    # W_d >= 0 physically; asinh admits negatives, so the median and the interval are clipped.
    for k in ("dissipated_energy", "dissipated_energy_lo95", "dissipated_energy_hi95"):
        out[k] = np.maximum(out[k], 0.0)
    s_m, s_sd = lat["s"]
    out["s"], out["s_std"] = s_m, s_sd
    out.pop("s_lo95", None), out.pop("s_hi95", None)
    out["p_strengthening"] = _phi(s_m / np.maximum(s_sd, 1e-300))
    out["pull_off_smooth"] = smooth_pull_off(model, m3)
    out["strengthening_ratio"] = np.exp(s_m)
    box = outside_box(model, u)
    out["extrapolated"] = np.logical_or.reduce(list(box.values()))
    out.update({f"outside_{k}": v for k, v in box.items()})
    return out


def records(pred: dict[str, np.ndarray]) -> list[dict]:
    """One dict per point of :func:`predict`, keys in :data:`OUTPUT_KEYS` order (the W_d keys
    NaN for a model without a W_d GP: :func:`json_ready` makes them null).

    Examples
    --------
    >>> pred = {k: np.array([0.0]) for k in OUTPUT_KEYS[:-2]}
    >>> pred |= {"extrapolated": np.array([True]), "outside_xi1": np.array([True])}
    >>> records(pred)[0]["outside"]
    ['xi1']
    """
    names = [k[len("outside_") :] for k in pred if k.startswith("outside_")]
    keys = list(OUTPUT_KEYS[:-2])
    if "delta_max" in pred:
        keys.insert(3, "delta_max")
    recs = []
    for i in range(len(pred["xi1"])):
        r = {k: float(pred[k][i]) for k in keys}
        r["extrapolated"] = bool(pred["extrapolated"][i])
        r["outside"] = [n for n in names if pred[f"outside_{n}"][i]]
        recs.append(r)
    return recs


def json_ready(rec: dict) -> dict:
    """``rec`` with its W_d numbers (``dissipated_energy*``) None (JSON null) where NaN: a model
    without a W_d GP answers W_d null.  Any other NaN stays (and a strict JSON writer refuses it).

    Examples
    --------
    >>> json_ready({"dissipated_energy": float("nan"), "s": 0.1})
    {'dissipated_energy': None, 's': 0.1}
    """
    return {
        k: None
        if k.startswith("dissipated_energy") and isinstance(v, float) and math.isnan(v)
        else v
        for k, v in rec.items()
    }


def bounds(model: dict) -> dict[str, tuple[float, float]]:
    """The training box in original units, ``{name: (lo, hi)}``.

    Examples
    --------
    >>> bounds({"inputs": [{"name": "xi1", "transform": "log10", "lo": 0.0, "hi": 1.0}]})
    {'xi1': (1.0, 10.0)}
    """
    out = {}
    for spec in model["inputs"]:
        lo, hi = float(spec["lo"]), float(spec["hi"])
        if spec["transform"] == "log10":
            lo, hi = 10.0**lo, 10.0**hi
        out[spec["name"]] = (lo, hi)
    return out
