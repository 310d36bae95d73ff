"""The surrogate's inputs and their map to the unit cube of the training box (numpy only).

Units contract: ``xi1`` (ripple wavenumber k c_r), ``xi2`` (ripple amplitude 3 pi A R / (4 c_r^2))
and ``mu`` (Tabor parameter) are dimensionless; the unit-cube coordinate ``u`` is dimensionless
too, 0 and 1 at the training box's faces.

Inputs that span more than a decade with a positive minimum (usually ``mu`` and ``xi1``) go
through ``log10`` first; ``xi2`` can be zero or negative and stays linear.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["BOX_TOL", "INPUTS", "InputSpec", "choose_input_specs", "finite_inputs"]

INPUTS = ("xi1", "xi2", "mu")
#: The box test's tolerance in unit-cube coordinates: an input is outside the training box where
#: ``u < -BOX_TOL`` or ``u > u_max + BOX_TOL``, so that training points on the faces stay inside
#: after log10 and back (docs/surrogate-format.md, "The box test").
BOX_TOL = 1e-9


def finite_inputs(xi1, xi2, mu) -> list[np.ndarray]:
    """The three inputs as float arrays broadcast to one shape.

    Raises
    ------
    ValueError
        If an input is not numeric or not finite, or the three do not broadcast (the message names
        the input).
    """
    arrs = []
    for name, v in zip(INPUTS, (xi1, xi2, mu), strict=True):
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be numeric, got {v!r}") from None
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite, got {v!r}")
        arrs.append(a)
    try:
        return list(np.broadcast_arrays(*arrs))
    except ValueError:
        shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(INPUTS, arrs, strict=True))
        raise ValueError(f"inputs do not broadcast: {shapes}") from None


@dataclass(frozen=True)
class InputSpec:
    """One input's transform: ``u = (t(x) - lo) / scale`` with ``t = log10`` or identity.

    ``lo``/``hi`` are the training bounds in the transformed space; ``[lo, hi]`` is the box outside
    of which a prediction is flagged as extrapolated.
    """

    name: str
    transform: str  # "log10" | "linear"
    lo: float
    hi: float

    @property
    def scale(self) -> float:
        # A constant input (e.g. a single mu) still needs a finite map; its length scale will just
        # run to the upper bound.
        return self.hi - self.lo if self.hi > self.lo else 1.0

    def forward(self, x: np.ndarray) -> np.ndarray:
        if self.transform == "log10":
            if np.any(x <= 0):
                raise ValueError(f"{self.name} must be > 0 (the model uses log10 {self.name})")
            return np.log10(x)
        return x

    @property
    def u_max(self) -> float:
        """Upper end of the training box in ``u``: 1, or 0 for a constant input."""
        return (self.hi - self.lo) / self.scale

    def inverse(self, t: np.ndarray) -> np.ndarray:
        return 10.0**t if self.transform == "log10" else t

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        return (self.forward(x) - self.lo) / self.scale

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        return self.inverse(self.lo + u * self.scale)

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "transform": self.transform,
            "lo": self.lo,
            "hi": self.hi,
            "scale": self.scale,
        }


def choose_input_specs(X: np.ndarray, log_inputs: Mapping[str, bool] | None) -> list[InputSpec]:
    """One :class:`InputSpec` per column of ``X`` (``xi1, xi2, mu``), spanning its range.

    ``log_inputs`` forces ``log10`` on or off per input; otherwise log where the range spans more
    than a decade with a positive minimum.
    """
    specs = []
    for j, name in enumerate(INPUTS):
        col = X[:, j]
        lo, hi = float(col.min()), float(col.max())
        if log_inputs is not None and name in log_inputs:
            use_log = bool(log_inputs[name])
            if use_log and lo <= 0:
                raise ValueError(f"log transform of {name} requested but its minimum is {lo:g}")
        else:
            # Log only when the range spans more than a decade and is strictly positive.
            use_log = lo > 0 and hi / lo > 10.0
        if use_log:
            specs.append(InputSpec(name, "log10", math.log10(lo), math.log10(hi)))
        else:
            specs.append(InputSpec(name, "linear", lo, hi))
    return specs
