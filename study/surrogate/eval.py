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
It reads format versions 1 to 5 (version 2 adds the ``LinearFactor`` kernel class and stores
``y_mean = 0`` for the regime GP, which the formulas above need no change for; version 3 adds the
physics prior's mean, :mod:`study.surrogate.prior`; version 4 a fourth input, ``delta_max``, where
the study's preload varies: one more column of ``u`` and of ``X_train``, nothing else changes;
version 5 names the surface the model describes, :mod:`study.surrogate.surface`, which changes
no number but which queries it answers).  The inverse
target transforms are the table of :mod:`study.surrogate.transforms` and the smooth-sphere
reference the rule of :mod:`study.smooth_reference`, both numpy only, the same ones the fit uses;
importing this module imports neither scikit-learn nor scipy.  The kernel tree ``k`` is evaluated
in :mod:`study.surrogate.eval_kernels` (its functions importable from here as well).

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
from study.surrogate.eval_kernels import kernel_auto, kernel_cross, kernel_diag
from study.surrogate.inputs import BOX_TOL, input_names, query_inputs
from study.surrogate.surface import read_surface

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
    "read_model_file",
    "records",
    "smooth_pull_off",
    "study_delta_max",
    "to_unit_cube",
]

#: Two-sided 95% normal quantile (Phi^-1(0.975)); the intervals are m -/+ Z95 sigma.
Z95 = 1.959963984540054
#: The model file's schema name and the format versions this reader (and study.surrogate.io)
#: reads; the writer's version is SCHEMA_VERSION below (re-exported by study.surrogate.io).
SCHEMA_NAME = "ripple-adhesion-surrogate"
#: Version 3 adds the physics prior: ``latent mean = GP mean + prior.prior_mean`` (docs, "Prior").
#: Version 4 allows a fourth input, ``delta_max`` (docs, "Inputs"), and a file without the W_d GP
#: (a study under load control, W_d null).  Version 5 names the surface (docs, "Surface").
READABLE_VERSIONS = (1, 2, 3, 4, 5)
#: Version 2 added the ``LinearFactor`` kernel class and ``normalize_y = "scale"`` (the regime GP's
#: smooth-sphere limit); version 1 files are a subset of version 2 and are still read.  Version 3
#: added the physics prior (``prior`` and ``targets.<name>.prior``, :mod:`study.surrogate.prior`);
#: a version-3 file without them means what a version-2 file meant.  Version 4 allows a fourth
#: input, ``delta_max`` (a study whose preload varies); a version-4 file with three inputs means
#: what a version-3 file meant; a version-4 file may also have no W_d GP (``OPTIONAL_TARGET``).
#: Version 5 adds ``surface`` (concentric or straight ripples and the sphere's offset): a
#: version-4 reader would answer a query about concentric ripples with a model of straight ones;
#: a file without it (versions 1 to 4) describes concentric ripples under a centred sphere.
SCHEMA_VERSION = 5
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
    """Read a model file as a plain dict (no validation beyond JSON syntax)."""
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def to_unit_cube(model: dict, xi1, xi2, mu, *more) -> np.ndarray:
    """Map raw inputs (``xi1, xi2, mu`` and, for a model with a fourth input, ``delta_max``) to
    the unit cube of the training box; returns an ``(n, n_inputs)`` array."""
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
    """Posterior mean of one target's GP in its transformed space at unit-cube inputs ``u``."""
    gp = model["targets"][target]
    U = np.asarray(model["X_train"], dtype=float)
    k = kernel_cross(gp["kernel"], u, U)
    m = gp["y_std"] * (k @ np.asarray(gp["alpha_"], dtype=float)) + gp["y_mean"]
    return m + prior.prior_mean(model, target, u)  # 0 without a prior (versions 1, 2)


def smooth_pull_off(model: dict, mu) -> np.ndarray:
    """Smooth-sphere pull-off force from ``smooth_table``: linear in (ln mu, ln F), the node's value
    at a node, clamped at the ends (the one rule of :mod:`study.smooth_reference`, numpy only)."""
    tab = model["smooth_table"]
    return smooth_reference.pull_off_force(tab["mu"], tab["pull_off_force"], mu, outside="clamp")


def mean(model: dict, xi1, xi2, mu, *more) -> dict[str, np.ndarray]:
    """Mean predictions in original units, flattened over the broadcast inputs (``more``: the
    fourth input, ``delta_max``, of a version-4 model that has it).

    ``pull_off_force`` and ``dissipated_energy`` are the back-transformed latent means (the
    medians of the predictive distributions, since both transforms are monotonic).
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


def _cholesky(model: dict, target: str) -> np.ndarray:
    gp = model["targets"][target]
    U = np.asarray(model["X_train"], dtype=float)
    K = kernel_auto(gp["kernel"], U)
    K[np.diag_indices_from(K)] += float(gp.get("nugget", 1e-10))
    try:
        return np.linalg.cholesky(K)
    except np.linalg.LinAlgError:
        raise ValueError(
            f"targets.{target}: training covariance is not positive definite"
        ) from None


def _factor(model: dict, target: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(U, alpha, L, L^-1)`` of one target as arrays, made once per model dict (cached under
    ``_L``): a query then costs products only, no O(n^3) solve and no list conversion."""
    cache = model.setdefault("_L", {})
    if target not in cache:
        L = _cholesky(model, target)
        cache[target] = (
            np.asarray(model["X_train"], dtype=float),
            np.asarray(model["targets"][target]["alpha_"], dtype=float),
            L,
            np.linalg.solve(L, np.eye(len(L))),
        )
    return cache[target]


def latent(model: dict, target: str, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and standard deviation of one target's GP in its transformed space."""
    gp = model["targets"][target]
    U, alpha, _, L_inv = _factor(model, target)
    k = kernel_cross(gp["kernel"], u, U)
    m = gp["y_std"] * (k @ alpha) + gp["y_mean"] + prior.prior_mean(model, target, u)
    v = L_inv @ k.T  # L v = k(U, u), L lower triangular
    var = kernel_diag(gp["kernel"], u) - np.einsum("ij,ij->j", v, v)
    # Round-off can leave a tiny negative variance at a training point: it is 0.
    return m, gp["y_std"] * np.sqrt(np.maximum(var, 0.0))


def outside_box(model: dict, u: np.ndarray) -> dict[str, np.ndarray]:
    """Per input, True where ``u < -BOX_TOL`` or ``u > (hi - lo) / scale + BOX_TOL``."""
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
    prior's), None where it is an input or the file does not record it."""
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
    NaN for a model without a W_d GP: :func:`json_ready` makes them null)."""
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
    without a W_d GP answers W_d null.  Any other NaN stays (and a strict JSON writer refuses it)."""
    return {
        k: None
        if k.startswith("dissipated_energy") and isinstance(v, float) and math.isnan(v)
        else v
        for k, v in rec.items()
    }


# --- a checked model: what a loader must refuse ---------------------------------------------------


def _where(cond: bool, msg: str) -> None:
    if not cond:
        raise ValueError(msg)


def check(model: dict) -> dict:
    """Refuse a model dict a reader of versions 1 to 5 must not evaluate; return it factored.

    Checks the schema name and version, the three inputs (four from version 4), the shapes, the transform kinds, the
    kernel classes, and (as :func:`study.surrogate.load` does) that the stored ``alpha_``,
    ``y_mean`` and ``y_std`` are those the stored kernel and training data give.

    Raises
    ------
    ValueError
        One line naming what is wrong.
    """
    _where(isinstance(model, dict), "not a surrogate model (top level is not an object)")
    schema = model.get("schema")
    _where(isinstance(schema, dict), "missing 'schema' in the top level")
    name, version = schema.get("name"), schema.get("version")
    _where(name == SCHEMA_NAME, f"schema name is {name!r}, expected {SCHEMA_NAME!r}")
    _where(
        not isinstance(version, bool) and version in READABLE_VERSIONS,
        f"schema version {version!r} is not supported (this code reads versions "
        f"{', '.join(map(str, READABLE_VERSIONS))}); refit the model or use a matching "
        "ripple-adhesion",
    )
    for key in ("inputs", "X_train", "targets", "smooth_table"):
        _where(key in model, f"missing '{key}' in the top level")
    inputs = model["inputs"]
    n_in = len(inputs) if isinstance(inputs, list) else 0
    _where(
        n_in == 3 or (n_in == 4 and version >= 4),
        "expected 3 inputs (4, with delta_max, from version 4)",
    )
    for i, (spec, want) in enumerate(zip(inputs, input_names(n_in), strict=True)):
        _where(isinstance(spec, dict), f"inputs[{i}] is not an object")
        for key in ("name", "transform", "lo", "hi", "scale"):
            _where(key in spec, f"missing '{key}' in inputs[{i}]")
        _where(
            spec["name"] == want and spec["transform"] in ("log10", "linear"),
            f"inputs[{i}] = {spec['name']!r}/{spec['transform']!r}; expected {want!r} log10|linear",
        )
        lo, hi, sc = (float(spec[k]) for k in ("lo", "hi", "scale"))
        _where(
            math.isfinite(lo) and math.isfinite(hi) and hi >= lo and sc > 0,
            f"inputs[{i}] bounds lo={lo}, hi={hi}, scale={sc} are not a finite interval",
        )
    try:
        U = np.asarray(model["X_train"], dtype=float)
    except (TypeError, ValueError):
        raise ValueError("X_train is not a numeric array") from None
    _where(
        U.ndim == 2 and U.shape[1] == n_in and np.all(np.isfinite(U)),
        f"X_train must be (n, {n_in})",
    )
    for tname in ("log_pull_off_force", "asinh_dissipated_energy", "s"):
        if tname == "asinh_dissipated_energy" and version >= 4 and tname not in model["targets"]:
            continue  # version 4: a study without W_d (load control) has no W_d GP
        _where(tname in model["targets"], f"missing '{tname}' in targets")
        gp = model["targets"][tname]
        for key in ("output", "transform", "kernel", "y_mean", "y_std", "y_train", "alpha_"):
            _where(key in gp, f"missing '{key}' in targets.{tname}")
        y = np.asarray(gp["y_train"], dtype=float)
        a = np.asarray(gp["alpha_"], dtype=float)
        _where(
            y.shape == a.shape == (len(U),) and np.all(np.isfinite(y)) and np.all(np.isfinite(a)),
            f"targets.{tname}: y_train ({y.size}) / alpha_ ({a.size}) do not match "
            f"X_train ({len(U)} rows)",
        )
        transforms.inverse(gp["transform"], np.zeros(1))  # unknown kind: ValueError
        norm = gp.get("normalize_y", True)
        _where(
            norm is True or norm == "scale",
            f"targets.{tname}.normalize_y = {norm!r} must be true or 'scale'",
        )
        # The normalisation and the weights the data give (scikit-learn's normalize_y: the mean
        # and the population std, a std of exactly 0 taken as 1, as scikit-learn does for one
        # target; "scale": no mean, the RMS, one below 10 eps taken as 1).
        eps10 = 10.0 * np.finfo(float).eps
        if norm is True:
            ref_mean, ref_std = float(np.mean(y)), float(np.std(y))
            ref_std = ref_std if ref_std > 0.0 else 1.0
        else:
            ref_mean, ref_std = 0.0, float(np.sqrt(np.mean(y**2)))
            ref_std = ref_std if ref_std > eps10 else 1.0
        y_mean, y_std = float(gp["y_mean"]), float(gp["y_std"])
        L_inv = _factor(model, tname)[3]
        refit = L_inv.T @ (L_inv @ ((y - ref_mean) / ref_std))
        K = kernel_auto(gp["kernel"], U)
        m_stored, m_refit = K @ a, K @ refit
        _where(
            np.max(np.abs(m_stored - m_refit)) <= 1e-6 * max(1.0, np.max(np.abs(m_refit)))
            and abs(y_mean - ref_mean) <= 1e-9 * max(1.0, abs(y_mean))
            and abs(y_std - ref_std) <= 1e-9 * max(1.0, y_std),
            f"targets.{tname}: stored alpha_/y normalisation are inconsistent with X_train, "
            "y_train and the kernel (file edited or corrupted)",
        )
    prior.check(model)  # version 3: the prior's tables and coefficients
    _where("surface" not in model or version >= 5, "a 'surface' block needs version 5 or later")
    read_surface(model)  # version 5: a surface kind and an offset [x, y]
    st = model["smooth_table"]
    _where(
        isinstance(st, dict) and "mu" in st and "pull_off_force" in st,
        "missing 'mu' or 'pull_off_force' in smooth_table",
    )
    return model


def read_model_file(path: str | Path) -> dict:
    """The JSON object of a model file, unchecked; errors name the file (one line).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is not JSON or its top level is not an object.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"model file {path} does not exist")
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a valid JSON model file ({exc})") from None
    if not isinstance(obj, dict):
        raise ValueError(f"{path}: not a surrogate model (top level is not an object)")
    return obj


def load(path: str | Path) -> dict:
    """Read, :func:`check` and factor a model file; errors name the file (one line).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is not a JSON object or :func:`check` refuses it.
    """
    obj = read_model_file(path)
    try:
        return check(obj)
    except (ValueError, TypeError, KeyError, AttributeError, IndexError) as exc:
        raise ValueError(f"{path}: {exc}") from None


def bounds(model: dict) -> dict[str, tuple[float, float]]:
    """The training box in original units, ``{name: (lo, hi)}``."""
    out = {}
    for spec in model["inputs"]:
        lo, hi = float(spec["lo"]), float(spec["hi"])
        if spec["transform"] == "log10":
            lo, hi = 10.0**lo, 10.0**hi
        out[spec["name"]] = (lo, hi)
    return out
