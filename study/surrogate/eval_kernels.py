"""The stored kernel tree of a surrogate model file, evaluated in numpy (no scikit-learn, no scipy).

Part of the reference evaluator (:mod:`study.surrogate.eval`, the executable half of
``docs/surrogate-format.md``): a kernel node is the JSON object the model file stores (``class``
and its hyperparameters; classes ``Sum``, ``Product``, ``ConstantKernel``, ``WhiteKernel``,
``AmplitudeWhite``, ``Matern`` (nu 0.5, 1.5, 2.5, inf), ``RBF``, ``LinearFactor``); anything
else is refused.

:func:`cholesky` and :func:`factor`: a GP's training covariance ``K(U, U) + nugget I`` and its
Cholesky factor, made once per model dict.

Units contract: inputs ``u`` and ``U`` are in the unit cube of the training box (rows are points,
columns the model's inputs); covariances are in the GP's normalised target units.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["cholesky", "factor", "kernel_auto", "kernel_cross", "kernel_diag"]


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


def _operator(node: dict, fn, *args) -> np.ndarray | None:
    """``fn`` of a ``Sum`` or ``Product`` node: its two children's, added or multiplied (the
    same rule for every evaluation of the tree); None for any other node."""
    if node["class"] == "Sum":
        return fn(node["k1"], *args) + fn(node["k2"], *args)
    if node["class"] == "Product":
        return fn(node["k1"], *args) * fn(node["k2"], *args)
    return None


def kernel_cross(node: dict, u: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Cross-covariance ``k(u, U)`` of the stored kernel tree, shape ``(len(u), len(U))``.

    >>> node = {"class": "Product", "k1": {"class": "ConstantKernel", "constant_value": 2.0},
    ...         "k2": {"class": "RBF", "length_scale": 1.0}}
    >>> kernel_cross(node, np.zeros((1, 1)), np.array([[0.0], [1.0]])).round(4).tolist()
    [[2.0, 1.2131]]
    """
    if (both := _operator(node, kernel_cross, u, U)) is not None:
        return both
    cls = node["class"]
    if cls == "ConstantKernel":
        return np.full((len(u), len(U)), float(node["constant_value"]))
    if cls in ("WhiteKernel", "AmplitudeWhite"):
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
    """Training covariance ``K(U, U)`` of the stored kernel tree, white noise on its diagonal.

    >>> node = {"class": "Sum", "k1": {"class": "RBF", "length_scale": 1.0},
    ...         "k2": {"class": "WhiteKernel", "noise_level": 0.5}}
    >>> kernel_auto(node, np.array([[0.0], [1.0]])).round(4).tolist()
    [[1.5, 0.6065], [0.6065, 1.5]]
    """
    if (both := _operator(node, kernel_auto, U)) is not None:
        return both
    if node["class"] == "WhiteKernel":
        # k(X) of a white-noise kernel is noise_level * I: it counts between a training point and
        # itself (the training covariance, the prior variance), never across points.
        return float(node["noise_level"]) * np.eye(len(U))
    if node["class"] == "AmplitudeWhite":
        return np.diag(_amplitude_level(node, U))
    return kernel_cross(node, U, U)


def _amplitude_level(node: dict, u: np.ndarray) -> np.ndarray:
    """``AmplitudeWhite``'s noise level at the points ``u`` (version 8):
    ``noise_level * gain ** |u_dim - zero|``.

    >>> _amplitude_level({"noise_level": 0.01, "gain": 100.0, "dim": 1, "zero": 0.2}, np.array([[0.9, 0.7]])).round(6).tolist()
    [0.1]
    """
    gain, d = float(node["gain"]), int(node["dim"])
    if not gain > 0 or not 0 <= d < u.shape[1]:
        raise ValueError(f"AmplitudeWhite: gain {gain!r} must be > 0 and dim {d!r} an input index")
    return float(node["noise_level"]) * np.exp(np.abs(u[:, d] - float(node["zero"])) * np.log(gain))


def kernel_diag(node: dict, u: np.ndarray) -> np.ndarray:
    """Prior variances ``k(u_i, u_i)`` (white noise included), shape ``(len(u),)``.

    >>> node = {"class": "LinearFactor", "dim": 0, "zero": 0.5}
    >>> kernel_diag(node, np.array([[0.0], [1.5]])).tolist()
    [0.25, 1.0]
    """
    if (both := _operator(node, kernel_diag, u)) is not None:
        return both
    cls = node["class"]
    if cls == "ConstantKernel":
        return np.full(len(u), float(node["constant_value"]))
    if cls == "WhiteKernel":
        return np.full(len(u), float(node["noise_level"]))
    if cls == "AmplitudeWhite":
        return _amplitude_level(node, u)
    if cls in ("Matern", "RBF"):
        _matern_or_rbf(node, u[:1], u[:1])  # rejects an unsupported nu like kernel_cross
        return np.ones(len(u))
    if cls == "LinearFactor":
        d, z = int(node["dim"]), float(node["zero"])
        return (u[:, d] - z) ** 2
    raise ValueError(f"kernel class {cls!r} is not in the whitelist")


# --- the training covariance of one GP, factored once per model ---------------------------------


def cholesky(model: dict, target: str) -> np.ndarray:
    """The lower Cholesky factor ``L`` of one target's ``K(U, U) + nugget I``; a ValueError naming
    the target where that is not positive definite.

    Examples
    --------
    White noise 3 and nugget 1: ``sqrt(4)`` on the diagonal.

    >>> gp = {"kernel": {"class": "WhiteKernel", "noise_level": 3.0}, "nugget": 1.0}
    >>> cholesky({"X_train": [[0.0], [1.0]], "targets": {"s": gp}}, "s").tolist()
    [[2.0, 0.0], [0.0, 2.0]]
    """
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


def factor(model: dict, target: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(U, alpha, L, L^-1)`` of one target as arrays, made once per model dict (cached under
    ``_L``): a query then costs products only, no O(n^3) solve and no list conversion.

    Examples
    --------
    >>> gp = {"kernel": {"class": "WhiteKernel", "noise_level": 3.0}, "nugget": 1.0, "alpha_": [1.0, 2.0]}
    >>> model = {"X_train": [[0.0], [1.0]], "targets": {"s": gp}}
    >>> L_inv = factor(model, "s")[3]
    >>> L_inv.tolist(), factor(model, "s")[3] is L_inv  # made once, then cached
    ([[0.5, 0.0], [0.0, 0.5]], True)
    """
    cache = model.setdefault("_L", {})
    if target not in cache:
        L = cholesky(model, target)
        cache[target] = (
            np.asarray(model["X_train"], dtype=float),
            np.asarray(model["targets"][target]["alpha_"], dtype=float),
            L,
            np.linalg.solve(L, np.eye(len(L))),
        )
    return cache[target]
