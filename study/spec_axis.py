"""One axis of a sweep spec and its quasi-random sample: parsing, values, canonical form.

Units contract: an axis holds values of one of the solver's dimensionless scene parameters
(:mod:`solver.params`) or of a run parameter that is an axis (``delta_max`` in ``c_r^2 / R``,
``stiffness`` in ``3 pi R w / (c_r^2 / R)``); a sample lives in the unit cube until
:meth:`Axis.from_unit` maps it to an axis' bounds.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from solver.params import RANGES
from solver.surface import MAX_OFFSET
from study.spec_keys import (
    MAX_POINTS,
    RANGE_KEYS,
    SAMPLE_KEYS,
    SAMPLE_METHODS,
    SCALES,
    check_axis_value,
    refuse_unknown,
)


@dataclass(frozen=True)
class Axis:
    """One axis of a sweep.

    Exactly one form: ``values`` (explicit list), ``min/max/num`` (a linear or log range), or
    ``min/max`` without ``num`` (bounds for a quasi-random sample).

    Examples
    --------
    >>> Axis.parse("xi1", {"min": 1.0, "max": 100.0, "num": 3, "scale": "log"}).grid_values().tolist()
    [1.0, 10.0, 100.0]
    >>> Axis.parse("mu", {"min": 1.0, "max": 4.0}).is_sampled  # bounds: sampled by [sample]
    True
    """

    name: str
    values: tuple[float, ...] | None = None
    min: float | None = None
    max: float | None = None
    num: int | None = None
    scale: str = "linear"

    @property
    def is_sampled(self) -> bool:
        """True for bounds (sampled by ``[sample]``), False for a list or a range (grid axis)."""
        return self.values is None and self.num is None

    @classmethod
    def parse(cls, name: str, raw: Any) -> Axis:
        """Validate one ``[axes]`` entry: a number, a list, or a ``{min, max[, num][, scale]}`` table."""
        where = f"axes.{name}"
        if isinstance(raw, (int, float)) and not isinstance(raw, bool):
            raw = [raw]
        if isinstance(raw, (list, tuple)):
            if not raw:
                raise ValueError(f"{where} = [] is empty; give at least one value")
            vals = tuple(check_axis_value(f"{where}[{i}]", name, v) for i, v in enumerate(raw))
            if len(set(vals)) != len(vals):
                dup = sorted({v for v in vals if vals.count(v) > 1})
                raise ValueError(f"{where} has duplicate values {dup}; each value once")
            return cls(name=name, values=vals)
        if not isinstance(raw, dict):
            raise ValueError(
                f"{where} = {raw!r} must be a list of values or a table {{min, max, num, scale}}"
            )
        refuse_unknown(where, raw, RANGE_KEYS)
        for key in ("min", "max"):
            if key not in raw:
                raise ValueError(f"{where}.{key} is missing; a range needs min and max")
        lo = check_axis_value(f"{where}.min", name, raw["min"])
        hi = check_axis_value(f"{where}.max", name, raw["max"])
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"{where}: a range needs finite min and max (list inf as a value)")
        if hi < lo:
            raise ValueError(f"{where}.max = {hi:g} is below {where}.min = {lo:g}; need min <= max")
        scale = raw.get("scale", "linear")
        if scale not in SCALES:
            raise ValueError(f"{where}.scale = {scale!r} is not allowed; allowed: {list(SCALES)}")
        if scale == "log" and lo <= 0.0:
            raise ValueError(
                f"{where}.min = {lo:g} with scale = 'log': a log range needs min > 0 "
                f"(allowed range of {name} is otherwise {_fmt(name)})"
            )
        num = raw.get("num")
        if num is not None:
            if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= 10_000:
                raise ValueError(f"{where}.num = {num!r} must be an integer in [1, 10000]")
            if num == 1 and lo != hi:
                raise ValueError(f"{where}.num = 1 needs min == max (got {lo:g} and {hi:g})")
            if num > 1 and lo == hi:
                raise ValueError(f"{where}: min == max = {lo:g} with num = {num}; use num = 1")
        return cls(name=name, min=lo, max=hi, num=num, scale=scale)

    def grid_values(self) -> np.ndarray:
        """The values of a grid axis (a list or a range), in order."""
        if self.values is not None:
            return np.asarray(self.values, dtype=float)
        if self.num is None:
            raise ValueError(f"axes.{self.name} has bounds but no num: it needs a [sample] section")
        if self.scale == "log":
            return np.geomspace(self.min, self.max, self.num)
        return np.linspace(self.min, self.max, self.num)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map unit-cube coordinates to this axis' bounds (linear or log)."""
        if self.scale == "log":
            a, b = math.log(self.min), math.log(self.max)
            return np.exp(a + u * (b - a))
        return self.min + u * (self.max - self.min)

    def to_dict(self):
        if self.values is not None:
            return [float(v) for v in self.values]
        out = {"min": float(self.min), "max": float(self.max), "scale": self.scale}
        if self.num is not None:
            out["num"] = int(self.num)
        return out


def _fmt(name: str) -> str:
    if name == "stiffness":
        return "[0, inf]"
    if name == "offset_x":
        return f"[{-MAX_OFFSET:g}, {MAX_OFFSET:g}]"
    lo, hi, lo_in, hi_in = RANGES[name]
    return f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"


@dataclass(frozen=True)
class Sample:
    """A quasi-random sample over the bounded axes: ``method`` in ``sobol``/``lhs``, ``n`` points.

    Examples
    --------
    >>> Sample.parse({"method": "lhs", "n": 4, "seed": 1}).unit(2).shape
    (4, 2)
    """

    method: str
    n: int
    seed: int = 0

    @classmethod
    def parse(cls, raw: Any) -> Sample:
        if not isinstance(raw, dict):
            raise ValueError(f"sample = {raw!r} must be a table with keys {list(SAMPLE_KEYS)}")
        refuse_unknown("sample", raw, SAMPLE_KEYS)
        method = raw.get("method", "sobol")
        if method not in SAMPLE_METHODS:
            raise ValueError(
                f"sample.method = {method!r} is not allowed; allowed: {list(SAMPLE_METHODS)}"
            )
        n = raw.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_POINTS:
            raise ValueError(f"sample.n = {n!r} must be an integer in [1, {MAX_POINTS}]")
        seed = raw.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"sample.seed = {seed!r} must be an integer >= 0")
        return cls(method=method, n=n, seed=seed)

    def unit(self, d: int) -> np.ndarray:
        """``(n, d)`` points in the unit cube, deterministic given ``seed``."""
        from scipy.stats import qmc

        if self.method == "sobol":
            engine = qmc.Sobol(d=d, scramble=True, seed=self.seed)
            with warnings.catch_warnings():
                # n need not be a power of 2 here; the balance warning is noise for a sweep.
                warnings.filterwarnings("ignore", message=".*balance properties.*")
                return engine.random(self.n)
        return qmc.LatinHypercube(d=d, seed=self.seed).random(self.n)

    def to_dict(self) -> dict:
        return {"method": self.method, "n": int(self.n), "seed": int(self.seed)}
