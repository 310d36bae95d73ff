"""The stored kernel tree of a surrogate model file, evaluated in numpy (no scikit-learn, no scipy).

Part of the reference evaluator (:mod:`study.surrogate.eval`, the executable half of
``docs/surrogate-format.md``): a kernel node is the JSON object the model file stores (``class``
and its hyperparameters; classes ``Sum``, ``Product``, ``ConstantKernel``, ``WhiteKernel``,
``Matern`` (nu 0.5, 1.5, 2.5, inf), ``RBF``, ``LinearFactor``); anything else is refused.

Units contract: inputs ``u`` and ``U`` are in the unit cube of the training box (rows are points,
columns the model's inputs); covariances are in the GP's normalised target units.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["kernel_auto", "kernel_cross", "kernel_diag"]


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


def kernel_auto(node: dict, U: np.ndarray) -> np.ndarray:
    """Training covariance ``K(U, U)`` of the stored kernel tree, white noise on its diagonal."""
    cls = node["class"]
    if cls == "Sum":
        return kernel_auto(node["k1"], U) + kernel_auto(node["k2"], U)
    if cls == "Product":
        return kernel_auto(node["k1"], U) * kernel_auto(node["k2"], U)
    if cls == "WhiteKernel":
        # k(X) of a white-noise kernel is noise_level * I: it counts between a training point and
        # itself (the training covariance, the prior variance), never across points.
        return float(node["noise_level"]) * np.eye(len(U))
    return kernel_cross(node, U, U)


def kernel_diag(node: dict, u: np.ndarray) -> np.ndarray:
    """Prior variances ``k(u_i, u_i)`` (white noise included), shape ``(len(u),)``."""
    cls = node["class"]
    if cls == "Sum":
        return kernel_diag(node["k1"], u) + kernel_diag(node["k2"], u)
    if cls == "Product":
        return kernel_diag(node["k1"], u) * kernel_diag(node["k2"], u)
    if cls == "ConstantKernel":
        return np.full(len(u), float(node["constant_value"]))
    if cls == "WhiteKernel":
        return np.full(len(u), float(node["noise_level"]))
    if cls in ("Matern", "RBF"):
        _matern_or_rbf(node, u[:1], u[:1])  # rejects an unsupported nu like kernel_cross
        return np.ones(len(u))
    if cls == "LinearFactor":
        d, z = int(node["dim"]), float(node["zero"])
        return (u[:, d] - z) ** 2
    raise ValueError(f"kernel class {cls!r} is not in the whitelist")
