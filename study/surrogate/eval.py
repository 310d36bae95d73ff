"""Reference evaluator of the surrogate's mean in pure numpy (no scikit-learn).

This file is the executable half of ``docs/surrogate-format.md``: it reads the JSON model written by
:meth:`study.surrogate.Surrogate.save` and evaluates the posterior mean of each Gaussian process as

    m(x) = y_std * (k(u(x), U) . alpha) + y_mean,     then the inverse target transform,

with ``u`` the input transform to the unit cube, ``U`` the stored training inputs (already in the
unit cube), ``k`` the stored kernel tree and ``alpha`` the stored ``alpha_`` weights.  It is short
on purpose so that it can be rewritten in another language line by line; it does not compute the
predictive standard deviation (that needs the Cholesky factor, i.e. a refit, see the format doc).
It reads format versions 1 and 2 (version 2 adds the ``LinearFactor`` kernel class and stores
``y_mean = 0`` for the regime GP, which the formula above needs no change for).  The inverse
target transforms are the table of :mod:`study.surrogate.transforms` and the smooth-sphere
reference the rule of :mod:`study.smooth_reference`, both numpy only, the same ones the fit uses;
importing this module imports neither scikit-learn nor scipy.

Units contract: inputs ``xi1``, ``xi2``, ``mu`` are dimensionless (Guduru units); the pull-off
force is returned in units of 3 pi R w, the dissipated energy in units of 3 pi w c_r^2, and ``s`` is
the dimensionless ``ln(F_c / F_c,smooth(mu))``.

Usage::

    from study.surrogate.eval import load_json, mean
    model = load_json("model.json")
    out = mean(model, xi1, xi2, mu)   # dict: pull_off_force, dissipated_energy, s, pull_off_smooth
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from study import smooth_reference
from study.surrogate import transforms

__all__ = ["kernel_cross", "latent_mean", "load_json", "mean", "smooth_pull_off", "to_unit_cube"]


def load_json(path: str | Path) -> dict:
    """Read a model file as a plain dict (no validation beyond JSON syntax)."""
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def to_unit_cube(model: dict, xi1, xi2, mu) -> np.ndarray:
    """Map raw inputs to the unit cube of the training box; returns an ``(n, 3)`` array."""
    cols = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (xi1, xi2, mu)))
    u = []
    for spec, col in zip(model["inputs"], cols, strict=True):
        t = np.log10(col.ravel()) if spec["transform"] == "log10" else col.ravel()
        u.append((t - spec["lo"]) / spec["scale"])
    return np.stack(u, axis=1)


def _matern_or_rbf(node: dict, u: np.ndarray, U: np.ndarray) -> np.ndarray:
    ls = np.broadcast_to(np.asarray(node["length_scale"], dtype=float), (u.shape[1],))
    # Scaled Euclidean distance, the same for every stationary kernel in the whitelist; summed one
    # input at a time so that memory stays (queries x training points).
    d2 = np.zeros((len(u), len(U)))
    for j in range(u.shape[1]):
        d2 += ((u[:, j, None] - U[None, :, j]) / ls[j]) ** 2
    d = np.sqrt(d2)
    if node["class"] == "RBF":
        return np.exp(-0.5 * d**2)
    nu = float(node["nu"])
    if nu == 0.5:
        return np.exp(-d)
    if nu == 1.5:
        a = math.sqrt(3.0) * d
        return (1.0 + a) * np.exp(-a)
    if nu == 2.5:
        a = math.sqrt(5.0) * d
        return (1.0 + a + a**2 / 3.0) * np.exp(-a)
    if math.isinf(nu):
        return np.exp(-0.5 * d**2)
    raise ValueError(f"Matern nu = {nu} is not supported by the reference evaluator")


def kernel_cross(node: dict, u: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Cross-covariance ``k(u, U)`` of the stored kernel tree, shape ``(len(u), len(U))``."""
    cls = node["class"]
    if cls == "Sum":
        return kernel_cross(node["k1"], u, U) + kernel_cross(node["k2"], u, U)
    if cls == "Product":
        return kernel_cross(node["k1"], u, U) * kernel_cross(node["k2"], u, U)
    if cls == "ConstantKernel":
        return np.full((len(u), len(U)), float(node["constant_value"]))
    if cls == "WhiteKernel":
        # White noise is uncorrelated between a query and the training points: it adds nothing to
        # the cross-covariance (scikit-learn's convention for k(X, Y) with Y given).
        return np.zeros((len(u), len(U)))
    if cls in ("Matern", "RBF"):
        return _matern_or_rbf(node, u, U)
    if cls == "LinearFactor":
        # (u_d - zero)(U_d - zero): the regime GP's factor that vanishes at xi2 = 0 (version 2)
        d, z = int(node["dim"]), float(node["zero"])
        return np.outer(u[:, d] - z, U[:, d] - z)
    raise ValueError(f"kernel class {cls!r} is not in the whitelist")


def latent_mean(model: dict, target: str, u: np.ndarray) -> np.ndarray:
    """Posterior mean of one target's GP in its transformed space at unit-cube inputs ``u``."""
    gp = model["targets"][target]
    U = np.asarray(model["X_train"], dtype=float)
    k = kernel_cross(gp["kernel"], u, U)
    return gp["y_std"] * (k @ np.asarray(gp["alpha_"], dtype=float)) + gp["y_mean"]


def smooth_pull_off(model: dict, mu) -> np.ndarray:
    """Smooth-sphere pull-off force from ``smooth_table``: linear in (ln mu, ln F), the node's value
    at a node, clamped at the ends (the one rule of :mod:`study.smooth_reference`, numpy only)."""
    tab = model["smooth_table"]
    return smooth_reference.pull_off_force(tab["mu"], tab["pull_off_force"], mu, outside="clamp")


def mean(model: dict, xi1, xi2, mu) -> dict[str, np.ndarray]:
    """Mean predictions in original units, flattened over the broadcast inputs.

    ``pull_off_force`` and ``dissipated_energy`` are the back-transformed latent means (the
    medians of the predictive distributions, since both transforms are monotonic).
    """
    u = to_unit_cube(model, xi1, xi2, mu)
    out = {}
    for name, gp in model["targets"].items():
        out[gp["output"]] = transforms.inverse(gp["transform"], latent_mean(model, name, u))
    mu_flat = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (xi1, xi2, mu)))[2].ravel()
    out["pull_off_smooth"] = smooth_pull_off(model, mu_flat)
    return out
