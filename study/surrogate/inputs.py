"""The surrogate's inputs and their map to the unit cube of the training box (numpy only).

Units contract: ``xi1`` (ripple wavenumber k c_r), ``xi2`` (ripple amplitude 3 pi A R / (4 c_r^2))
and ``mu`` (Tabor parameter) are dimensionless; ``delta_max`` (the fourth input of a model fitted
to a study whose preload varies, format version 4) is the deepest approach in c_r^2 / R; the
unit-cube coordinate ``u`` is dimensionless too, 0 and 1 at the training box's faces.

The scale parameters ``xi1``, ``mu`` and ``delta_max`` go through ``log10`` first wherever their
training minimum is positive (:data:`SCALE_INPUTS`); ``xi2`` can be zero or negative and stays
linear.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = [
    "BOX_TOL",
    "INPUTS",
    "OPTIONAL_INPUTS",
    "SCALE_INPUTS",
    "InputSpec",
    "choose_input_specs",
    "finite_inputs",
    "input_names",
    "query_inputs",
]

INPUTS = ("xi1", "xi2", "mu")
#: Inputs a model has only where its study varies them, after INPUTS in this order (version 4).
OPTIONAL_INPUTS = ("delta_max",)


def input_names(n: int) -> tuple[str, ...]:
    """The names of a model's ``n`` inputs: ``xi1, xi2, mu`` and then the optional ones.

    Raises
    ------
    ValueError
        ``n`` is not 3 or 4.

    Examples
    --------
    >>> input_names(4)
    ('xi1', 'xi2', 'mu', 'delta_max')
    """
    names = INPUTS + OPTIONAL_INPUTS
    if not len(INPUTS) <= n <= len(names):
        raise ValueError(f"a model has {len(INPUTS)} or {len(names)} inputs ({', '.join(names)}), "
                         f"not {n}")  # fmt: skip
    return names[:n]


#: The box test's tolerance in unit-cube coordinates: an input is outside the training box where
#: ``u < -BOX_TOL`` or ``u > u_max + BOX_TOL``, so that training points on the faces stay inside
#: after log10 and back (docs/surrogate-format.md, "The box test").
BOX_TOL = 1e-9


def finite_inputs(*values, names: tuple[str, ...] = INPUTS) -> list[np.ndarray]:
    """The inputs (``xi1, xi2, mu``, or those of ``names``) as float arrays broadcast to one shape.

    Raises
    ------
    ValueError
        If an input is not numeric or not finite, or they do not broadcast (the message names
        the input).

    Examples
    --------
    >>> [a.shape for a in finite_inputs(1.0, [0.1, 0.2], 2.0)]
    [(2,), (2,), (2,)]
    >>> finite_inputs(1.0, np.nan, 2.0)
    Traceback (most recent call last):
    ValueError: xi2 must be finite, got nan
    """
    arrs = []
    for name, v in zip(names, values, strict=True):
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
        shapes = ", ".join(f"{n}{a.shape}" for n, a in zip(names, arrs, strict=True))
        raise ValueError(f"inputs do not broadcast: {shapes}") from None


@dataclass(frozen=True)
class InputSpec:
    """One input's transform: ``u = (t(x) - lo) / scale`` with ``t = log10`` or identity.

    ``lo``/``hi`` are the training bounds in the transformed space; ``[lo, hi]`` is the box outside
    of which a prediction is flagged as extrapolated.

    Examples
    --------
    >>> spec = InputSpec("xi1", "log10", 0.0, 2.0)  # xi1 from 1 to 100
    >>> float(spec.to_unit(10.0)), float(spec.from_unit(1.0))
    (0.5, 100.0)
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


#: The inputs mapped by ``log10`` by default (where their minimum is positive): a wavenumber, the
#: Tabor parameter and a preload are scale parameters, whose effects go by ratios.  Until issue 25
#: the rule was "log where the range spans more than a decade", which left the ``jkr`` preset's mu
#: (2 to 20, a decade exactly) and xi1 of a Sobol design over [3, 28.5] linear: on 128 held-out
#: scenes of that box the physics-informed fit's F_c median error was 0.67% (Sobol) with mu
#: linear against 0.38% with both logarithmic (benchmarks/bench_prior.py --box jkr).
SCALE_INPUTS = ("xi1", "mu", "delta_max")


def choose_input_specs(X: np.ndarray, log_inputs: Mapping[str, bool] | None) -> list[InputSpec]:
    """One :class:`InputSpec` per column of ``X`` (``xi1, xi2, mu[, delta_max]``), spanning its
    range.

    ``log_inputs`` forces ``log10`` on or off per input; otherwise log for the inputs of
    :data:`SCALE_INPUTS` whose minimum is positive and whose range is not a single value.

    Examples
    --------
    xi1 (a scale parameter with a positive minimum) by log10, xi2 linear:

    >>> X = np.array([[1.0, -0.1, 2.0], [100.0, 0.1, 2.0]])
    >>> [(s.name, s.transform) for s in choose_input_specs(X, None)]
    [('xi1', 'log10'), ('xi2', 'linear'), ('mu', 'linear')]
    """
    specs = []
    for j, name in enumerate(input_names(X.shape[1])):
        col = X[:, j]
        lo, hi = float(col.min()), float(col.max())
        if log_inputs is not None and name in log_inputs:
            use_log = bool(log_inputs[name])
            if use_log and lo <= 0:
                raise ValueError(f"log transform of {name} requested but its minimum is {lo:g}")
        else:
            use_log = name in SCALE_INPUTS and lo > 0 and hi > lo
        if use_log:
            specs.append(InputSpec(name, "log10", math.log10(lo), math.log10(hi)))
        else:
            specs.append(InputSpec(name, "linear", lo, hi))
    return specs


def query_inputs(
    names: tuple[str, ...], study_delta_max: float | None, xi1, xi2, mu, delta_max=None
) -> tuple[list[np.ndarray], np.ndarray | None]:
    """A query's inputs for a model with inputs ``names``, broadcast: the model's columns and the
    query's ``delta_max`` (None where it was not given).

    A model with a ``delta_max`` input needs it (> 0, c_r^2 / R).  A model without one was fitted
    at its study's single ``delta_max`` (``study_delta_max``, the file's
    ``fit_options.delta_max``): a ``delta_max`` given there must be that value.

    Raises
    ------
    ValueError
        ``delta_max`` missing, not > 0, or unlike the study's; any input not finite (the message
        names the parameter and what is allowed).

    Examples
    --------
    >>> cols, dm = query_inputs(("xi1", "xi2", "mu"), 1.0, 4.0, 0.1, 2.0, delta_max=1.0)
    >>> [float(c) for c in cols], float(dm)
    ([4.0, 0.1, 2.0], 1.0)
    >>> query_inputs(("xi1", "xi2", "mu"), 1.0, -1.0, 0.1, 2.0)
    Traceback (most recent call last):
    ValueError: xi1 = -1 must be >= 0 (ripple wavenumber k c_r; 0 is the smooth sphere)
    """
    base = finite_inputs(xi1, xi2, mu)
    _physical(base)
    if "delta_max" in names:
        if delta_max is None:
            raise ValueError(
                "delta_max is an input of this model (its study's preload varies): give "
                "delta_max (c_r^2 / R)"
            )
        cols = finite_inputs(xi1, xi2, mu, delta_max, names=(*INPUTS, "delta_max"))
        _positive_delta_max(cols[3])
        return cols, cols[3]
    if delta_max is None:
        return base, None
    cols = finite_inputs(xi1, xi2, mu, delta_max, names=(*INPUTS, "delta_max"))
    dm = _positive_delta_max(cols[3])
    if study_delta_max is None:
        raise ValueError(
            "delta_max: this model records no delta_max (written before format version 3) and "
            "answers at its study's preload only; drop delta_max"
        )
    if not np.allclose(dm, study_delta_max, rtol=1e-12, atol=0.0):
        bad = float(np.ravel(dm)[~np.isclose(np.ravel(dm), study_delta_max, rtol=1e-12, atol=0)][0])
        raise ValueError(
            f"delta_max = {bad:g}: this model was fitted at the single delta_max = "
            f"{study_delta_max:g} (not an input); fit a study with a delta_max axis to vary it"
        )
    return cols[:3], dm


#: The physical range of each input a query may ask (any model): a wavenumber is >= 0 (0 is the
#: smooth sphere, no ripple) and the Tabor parameter > 0; the amplitude xi2 has either sign
#: (< 0: a central trough).  Outside it no model answers: the query is refused, not flagged.
PHYSICAL = {"xi1": (">= 0", lambda a: a >= 0), "mu": ("> 0", lambda a: a > 0)}


def _physical(cols: list[np.ndarray]) -> None:
    """Refuse a query (the columns of :func:`finite_inputs`) outside :data:`PHYSICAL`, in one
    line naming the input and its range."""
    for name, col in zip(INPUTS, cols, strict=True):
        if name in PHYSICAL:
            rule, ok = PHYSICAL[name]
            good = ok(col)
            if not np.all(good):
                bad = float(np.ravel(col)[~np.ravel(good)][0])
                what = {"xi1": "ripple wavenumber k c_r; 0 is the smooth sphere",
                        "mu": "the Tabor parameter"}[name]  # fmt: skip
                raise ValueError(f"{name} = {bad:g} must be {rule} ({what})")


def _positive_delta_max(dm: np.ndarray) -> np.ndarray:
    if np.any(dm <= 0):
        bad = float(np.ravel(dm)[np.ravel(dm) <= 0][0])
        raise ValueError(f"delta_max = {bad:g} must be > 0 (c_r^2 / R)")
    return dm
