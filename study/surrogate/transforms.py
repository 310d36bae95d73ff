"""The target transforms: one table of forward, inverse and derivative (numpy only).

Units contract: ``F_c`` in 3 pi R w (> 0), ``W_d`` in 3 pi w c_r^2 (>= 0) and
``s = ln(F_c / F_c,smooth(mu))`` (dimensionless) in original units; each GP models the
transformed value ``y = forward(v)``, which is dimensionless.

* ``log`` (``ln F_c``): F_c is positive and varies by factors, so the log is smoother.
* ``asinh`` (``asinh(W_d / scale)``, ``scale`` the median positive W_d): behaves like a log for
  large W_d but is finite at the exact zeros of hysteresis-free points.
* ``identity`` (``s``): already a log ratio.

The fit (forward), the model's prediction (inverse, and the derivative for the delta-method std)
and the pure-numpy evaluator (inverse) all read this one table; a model file names each
target's transform by its ``kind`` (and ``scale`` for ``asinh``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

__all__ = [
    "KINDS",
    "TARGETS",
    "TRANSFORMS",
    "TargetTransform",
    "forward",
    "inverse",
    "inverse_derivative",
    "target_transforms",
]

#: GP name -> name of the quantity in original units.
TARGETS = {
    "log_pull_off_force": "pull_off_force",
    "asinh_dissipated_energy": "dissipated_energy",
    "s": "s",
}

Fn = Callable[[np.ndarray, float], np.ndarray]


@dataclass(frozen=True)
class TargetTransform:
    """``y = forward(v, scale)``, ``v = inverse(y, scale)`` and ``dv/dy = derivative(y, scale)``.

    Examples
    --------
    >>> float(TRANSFORMS["log"].inverse(TRANSFORMS["log"].forward(2.0, 1.0), 1.0))
    2.0
    """

    forward: Fn
    inverse: Fn
    derivative: Fn


TRANSFORMS: dict[str, TargetTransform] = {
    "log": TargetTransform(
        forward=lambda v, c: np.log(v),
        inverse=lambda y, c: np.exp(y),
        derivative=lambda y, c: np.exp(y),
    ),
    "asinh": TargetTransform(
        forward=lambda v, c: np.arcsinh(v / c),
        inverse=lambda y, c: c * np.sinh(y),
        derivative=lambda y, c: c * np.cosh(y),
    ),
    "identity": TargetTransform(
        forward=lambda v, c: np.asarray(v, dtype=float),
        inverse=lambda y, c: y,
        derivative=lambda y, c: np.ones_like(y),
    ),
}
KINDS = tuple(TRANSFORMS)


def _row(spec: Mapping) -> tuple[TargetTransform, float]:
    kind = spec.get("kind")
    if kind not in TRANSFORMS:
        raise ValueError(f"target transform {kind!r} unknown")
    return TRANSFORMS[kind], float(spec.get("scale", 1.0))


def forward(spec: Mapping, v) -> np.ndarray:
    """Original units -> the GP's space, for the transform ``spec`` (``{"kind", ["scale"]}``).

    Examples
    --------
    >>> float(forward({"kind": "asinh", "scale": 2.0}, 0.0)), float(forward({"kind": "log"}, np.e))
    (0.0, 1.0)
    """
    t, c = _row(spec)
    return t.forward(v, c)


def inverse(spec: Mapping, y) -> np.ndarray:
    """The GP's space -> original units.

    Examples
    --------
    >>> asinh = {"kind": "asinh", "scale": 2.0}
    >>> round(float(inverse(asinh, forward(asinh, 3.0))), 12)
    3.0
    """
    t, c = _row(spec)
    return t.inverse(y, c)


def inverse_derivative(spec: Mapping, y) -> np.ndarray:
    """d(original)/d(transformed) at ``y``, for the delta-method std in original units.

    Examples
    --------
    The log's inverse is exp, its own derivative:

    >>> float(inverse_derivative({"kind": "log"}, 0.0)), float(inverse_derivative({"kind": "identity"}, 5.0))
    (1.0, 1.0)
    """
    t, c = _row(spec)
    return t.derivative(y, c)


def target_transforms(wd: np.ndarray, wd_scale: float | None) -> dict[str, dict]:
    """The transform spec of each GP; ``wd_scale`` defaults to the median positive ``W_d``.

    Examples
    --------
    The W_d scale is the median of the positive W_d (0.02 of 0, 0.01, 0.02, 0.04):

    >>> target_transforms(np.array([0.0, 0.01, 0.02, 0.04]), None)["asinh_dissipated_energy"]
    {'kind': 'asinh', 'scale': 0.02}
    """
    if wd_scale is None:
        pos = wd[wd > 0]
        wd_scale = float(np.median(pos)) if pos.size else 1.0
    if not (wd_scale > 0 and math.isfinite(wd_scale)):
        raise ValueError(f"wd_scale = {wd_scale!r} must be finite and > 0")
    return {
        "log_pull_off_force": {"kind": "log"},
        "asinh_dissipated_energy": {"kind": "asinh", "scale": wd_scale},
        "s": {"kind": "identity"},
    }
