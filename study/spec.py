"""Sweep specifications: which (xi1, xi2, mu) points a parameter study runs, and how.

Units contract: the axes are the solver's dimensionless scene parameters (see :mod:`solver.params`):
``xi1 = k c_r`` (ripple wavenumber), ``xi2 = 3 pi A R / (4 c_r^2)`` (ripple amplitude), ``mu`` the
Tabor parameter; ``[run] delta_max`` is the deepest approach in Guduru units ``c_r^2 / R``,
``[run] stiffness`` the stage spring K in ``3 pi R w / (c_r^2 / R)`` (``inf``, the default:
displacement control; ``0``: load control; :mod:`solver.loading`).  Either of the two may instead
be an axis of the study (``[axes] delta_max = [0.5, 1, 2]``, a range or sampled bounds, as the
scene's axes; given once, under ``[axes]`` or under ``[run]``): the points then carry it as a
fourth (fifth) column, :data:`EXTRA_AXES` order after ``xi1, xi2, mu`` (:attr:`SweepSpec.point_axes`).

A spec is a TOML file (read with :mod:`tomllib`) or the same content as a :class:`SweepSpec`::

    [axes]
    xi1 = { min = 2.0, max = 20.0, num = 4, scale = "log" }   # a range (a grid axis)
    xi2 = [0.0, 0.05, 0.2]                                    # explicit values (a grid axis)
    mu  = [1.0, 2.0]
    [run]
    delta_max = 1.0
    point_timeout_s = 600     # optional: a point past it is stopped, stored as failed (timeout)
    max_worker_losses = 3     # optional: a point that lost this many workers is stored as failed
    [solver]          # optional overrides, passed to solver.settings.Settings.from_dict
    refine = 0.5

``point_timeout_s`` (seconds, > 0; default none) and ``max_worker_losses`` (an integer >= 1;
default 3) say how the sweep runs, not what it computes (:data:`EXECUTION_KEYS`): they stay out
of the study's canonical form, so a resume may change them.

Without ``[sample]`` the points are the cartesian product of the axes (a grid, ``xi1`` slowest).
With ``[sample] method = "sobol" | "lhs", n = .., seed = ..`` every axis given as bounds
``{min, max, scale}`` (no ``num``) is sampled jointly with :mod:`scipy.stats.qmc`; axes given as lists
or ranges are crossed with the sample (each sample row at every combination of their values).  The
points are then not a grid.
"""

from __future__ import annotations

import itertools
import json
import math
import tomllib
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from solver.params import RANGES, Scene, check_value

AXES: tuple[str, ...] = ("xi1", "xi2", "mu")
#: Run parameters that may also be axes of a study (in this order after AXES in a point's columns).
EXTRA_AXES: tuple[str, ...] = ("delta_max", "stiffness")
SCALES: tuple[str, ...] = ("linear", "log")
SAMPLE_METHODS: tuple[str, ...] = ("sobol", "lhs")
TOP_KEYS: tuple[str, ...] = ("description", "axes", "sample", "run", "solver")
RUN_KEYS: tuple[str, ...] = ("delta_max", "stiffness", "point_timeout_s", "max_worker_losses")
#: ``[run]`` keys that say how the sweep runs, not what it computes: they stay out of the study's
#: identity (:meth:`SweepSpec.canonical_json`), so a resume may change them (a larger time limit
#: for ``--retry-failed``); each run's provenance record keeps the values it ran with.
EXECUTION_KEYS: tuple[str, ...] = ("point_timeout_s", "max_worker_losses")
#: Default ``[run] max_worker_losses``: a point whose worker process is lost this many times is
#: stored as failed (code ``worker_lost``) instead of being rerun again.
MAX_WORKER_LOSSES = 3
SAMPLE_KEYS: tuple[str, ...] = ("method", "n", "seed")
RANGE_KEYS: tuple[str, ...] = ("min", "max", "num", "scale")
#: Largest number of points one spec may expand to (a typo guard, not a hard limit of the store).
MAX_POINTS = 200_000


def _refuse_unknown(where: str, given, known) -> None:
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; known keys: {list(known)}")


def _check_axis_value(field_name: str, axis: str, value) -> float:
    if isinstance(value, bool):  # bool is an int in Python; a typo here should not become 0/1
        raise ValueError(f"{field_name} must be a number, got {value!r}")
    if axis == "stiffness":
        return check_stiffness(field_name, value)
    lo, hi, lo_in, hi_in = RANGES[axis]
    return check_value(field_name, value, lo, hi, lo_in, hi_in)


def check_stiffness(field_name: str, value) -> float:
    """The stage stiffness K as a float in ``[0, inf]`` (``inf``: displacement control, ``0``: load
    control), or a ValueError naming ``field_name`` and that range."""
    if isinstance(value, bool):
        raise ValueError(f"{field_name} must be a number, got {value!r}")
    try:
        k = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field_name} = {value!r} is not a number") from None
    if math.isnan(k) or k < 0.0:
        raise ValueError(f"{field_name} = {value!r} is outside [0, inf] (0: load control)")
    return k


def check_point_timeout(field_name: str, value) -> float | None:
    """A point's time limit in seconds: None (no limit) or a finite number > 0, else a ValueError
    naming ``field_name`` and that range."""
    if value is None:
        return None
    if isinstance(value, bool):
        raise ValueError(f"{field_name} must be a number of seconds, got {value!r}")
    try:
        t = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field_name} = {value!r} is not a number of seconds") from None
    if not (math.isfinite(t) and t > 0.0):
        raise ValueError(
            f"{field_name} = {value!r} is outside (0, inf) seconds (leave it out: none)"
        )
    return t


def check_worker_losses(field_name: str, value) -> int:
    """How many lost workers mark a point failed: an integer >= 1, else a ValueError naming
    ``field_name`` and that range."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{field_name} = {value!r} must be an integer >= 1")
    return int(value)


@dataclass(frozen=True)
class Axis:
    """One axis of a sweep.

    Exactly one form: ``values`` (explicit list), ``min/max/num`` (a linear or log range), or
    ``min/max`` without ``num`` (bounds for a quasi-random sample).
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
            vals = tuple(_check_axis_value(f"{where}[{i}]", name, v) for i, v in enumerate(raw))
            if len(set(vals)) != len(vals):
                dup = sorted({v for v in vals if vals.count(v) > 1})
                raise ValueError(f"{where} has duplicate values {dup}; each value once")
            return cls(name=name, values=vals)
        if not isinstance(raw, dict):
            raise ValueError(
                f"{where} = {raw!r} must be a list of values or a table {{min, max, num, scale}}"
            )
        _refuse_unknown(where, raw, RANGE_KEYS)
        for key in ("min", "max"):
            if key not in raw:
                raise ValueError(f"{where}.{key} is missing; a range needs min and max")
        lo = _check_axis_value(f"{where}.min", name, raw["min"])
        hi = _check_axis_value(f"{where}.max", name, raw["max"])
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
    lo, hi, lo_in, hi_in = RANGES[name]
    return f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"


@dataclass(frozen=True)
class Sample:
    """A quasi-random sample over the bounded axes: ``method`` in ``sobol``/``lhs``, ``n`` points."""

    method: str
    n: int
    seed: int = 0

    @classmethod
    def parse(cls, raw: Any) -> Sample:
        if not isinstance(raw, dict):
            raise ValueError(f"sample = {raw!r} must be a table with keys {list(SAMPLE_KEYS)}")
        _refuse_unknown("sample", raw, SAMPLE_KEYS)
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


@dataclass(frozen=True)
class SweepSpec:
    """A parameter study: axes (or a sample), the run's ``delta_max`` and stage ``stiffness``,
    and solver overrides.

    Build it with :meth:`from_dict`, :meth:`from_toml` or :func:`load_preset`; constructing it
    directly validates the same way (``axes`` may hold raw TOML-like values or :class:`Axis`).
    ``delta_max`` / ``stiffness``: None when not given (1 and inf), and None when that parameter
    is an axis (``axes["delta_max"]``, ``axes["stiffness"]``), where giving it too is refused.

    Raises
    ------
    ValueError
        One clear message per bad field, naming the field, its value and the allowed range.
    """

    axes: dict[str, Any]
    sample: Any = None
    delta_max: float | None = None
    solver: dict = field(default_factory=dict)
    description: str = ""
    stiffness: float | None = None
    point_timeout_s: float | None = None
    max_worker_losses: int = MAX_WORKER_LOSSES

    def __post_init__(self):
        if not isinstance(self.axes, dict):
            raise ValueError(f"axes = {self.axes!r} must be a table naming {list(AXES)}")
        _refuse_unknown("axes", self.axes, AXES + EXTRA_AXES)
        missing = [a for a in AXES if a not in self.axes]
        if missing:
            raise ValueError(f"axes: missing {missing}; every sweep names {list(AXES)}")
        for a in EXTRA_AXES:
            if a in self.axes and getattr(self, a) is not None:
                raise ValueError(f"axes.{a} and run.{a}: give {a} once, as an axis or under [run]")
        names = AXES + tuple(a for a in EXTRA_AXES if a in self.axes)
        axes = {
            a: (self.axes[a] if isinstance(self.axes[a], Axis) else Axis.parse(a, self.axes[a]))
            for a in names
        }
        object.__setattr__(self, "axes", axes)
        sample = self.sample
        if sample is not None and not isinstance(sample, Sample):
            sample = Sample.parse(sample)
        object.__setattr__(self, "sample", sample)
        sampled = [a for a in names if axes[a].is_sampled]
        if sample is None and sampled:
            raise ValueError(
                f"axes.{sampled[0]} = {axes[sampled[0]].to_dict()} has no num: give num for a "
                "range, or add a [sample] section to sample within these bounds"
            )
        if sample is not None and not sampled:
            raise ValueError(
                "sample: no axis to sample; give at least one axis as bounds {min, max, scale} "
                "without num"
            )
        if "delta_max" not in axes:
            lo, hi, lo_in, hi_in = RANGES["delta_max"]
            dm = 1.0 if self.delta_max is None else self.delta_max
            object.__setattr__(
                self, "delta_max", check_value("run.delta_max", dm, lo, hi, lo_in, hi_in)
            )
        if not isinstance(self.solver, dict):
            raise ValueError(f"solver = {self.solver!r} must be a table of solver settings")
        object.__setattr__(self, "solver", dict(self.solver))
        if "stiffness" not in axes:
            k = math.inf if self.stiffness is None else self.stiffness
            object.__setattr__(self, "stiffness", check_stiffness("run.stiffness", k))
        if "stiffness" in self.solver and ("stiffness" in axes or math.isfinite(self.stiffness)):
            raise ValueError("run.stiffness and solver.stiffness: give the stage stiffness once")
        object.__setattr__(
            self,
            "point_timeout_s",
            check_point_timeout("run.point_timeout_s", self.point_timeout_s),
        )
        object.__setattr__(
            self,
            "max_worker_losses",
            check_worker_losses("run.max_worker_losses", self.max_worker_losses),
        )
        self.settings()  # validates the overrides with the solver's own messages
        if not isinstance(self.description, str):
            raise ValueError(f"description = {self.description!r} must be a string")
        n = self.n_points
        if n > MAX_POINTS:
            raise ValueError(f"the spec expands to {n} points; at most {MAX_POINTS} per spec")
        pts = self.points()
        dm_col = self.point_axes.index("delta_max") if "delta_max" in axes else None
        for i, row in enumerate(pts):
            x1, x2, m = row[:3]
            dm = self.delta_max if dm_col is None else row[dm_col]
            try:
                Scene(x1, x2, m, dm)
            except ValueError as exc:
                where = ", ".join(f"{a}={v:g}" for a, v in zip(self.point_axes, row, strict=True))
                raise ValueError(f"point {i} ({where}): {exc}") from None

    @property
    def point_axes(self) -> tuple[str, ...]:
        """The columns of :meth:`points`: ``xi1, xi2, mu`` and the run parameters that are axes."""
        return tuple(self.axes)

    @property
    def extra_axes(self) -> tuple[str, ...]:
        """The run parameters (of :data:`EXTRA_AXES`) that are axes of this study."""
        return tuple(a for a in EXTRA_AXES if a in self.axes)

    # --- constructors ---------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: dict) -> SweepSpec:
        """From the TOML-shaped dict (``axes``, optional ``sample``, ``run``, ``solver``)."""
        if not isinstance(d, dict):
            raise ValueError(f"a sweep spec must be a table, got {type(d).__name__}")
        _refuse_unknown("spec", d, TOP_KEYS)
        if "axes" not in d:
            raise ValueError("spec: missing [axes]; every sweep names xi1, xi2 and mu")
        run = d.get("run", {})
        if not isinstance(run, dict):
            raise ValueError(f"run = {run!r} must be a table with keys {list(RUN_KEYS)}")
        _refuse_unknown("run", run, RUN_KEYS)
        return cls(
            axes=dict(d["axes"]) if isinstance(d["axes"], dict) else d["axes"],
            sample=d.get("sample"),
            delta_max=run.get("delta_max"),
            solver=d.get("solver", {}),
            description=d.get("description", ""),
            stiffness=run.get("stiffness"),
            point_timeout_s=run.get("point_timeout_s"),
            max_worker_losses=run.get("max_worker_losses", MAX_WORKER_LOSSES),
        )

    @classmethod
    def from_toml(cls, path: str | Path) -> SweepSpec:
        """Read a TOML spec file (``FileNotFoundError`` if missing, ``ValueError`` if invalid)."""
        path = Path(path)
        with path.open("rb") as fh:
            try:
                raw = tomllib.load(fh)
            except tomllib.TOMLDecodeError as exc:
                raise ValueError(f"{path}: not valid TOML: {exc}") from None
        return cls.from_dict(raw)

    @classmethod
    def from_json(cls, text: str) -> SweepSpec:
        """Inverse of :meth:`canonical_json`."""
        return cls.from_dict(json.loads(text))

    # --- canonical form -------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Canonical TOML-shaped dict: defaults filled in, numbers as floats, fixed key order."""
        out: dict[str, Any] = {"axes": {a: self.axes[a].to_dict() for a in self.point_axes}}
        if self.sample is not None:
            out["sample"] = self.sample.to_dict()
        out["run"] = {}
        if "delta_max" not in self.axes:
            out["run"]["delta_max"] = float(self.delta_max)
        if "stiffness" not in self.axes and math.isfinite(self.stiffness):
            # (displacement control stays out: the canonical form of every earlier study holds)
            out["run"]["stiffness"] = float(self.stiffness)
        if self.point_timeout_s is not None:
            out["run"]["point_timeout_s"] = float(self.point_timeout_s)
        if self.max_worker_losses != MAX_WORKER_LOSSES:
            out["run"]["max_worker_losses"] = int(self.max_worker_losses)
        out["solver"] = dict(sorted(self.solver.items()))
        if self.description:
            out["description"] = self.description
        return out

    def canonical_json(self) -> str:
        """The spec as canonical JSON: two specs are the same study iff these strings are equal.

        The ``[run]`` keys of :data:`EXECUTION_KEYS` (how the sweep runs) are left out.
        """
        d = self.to_dict()
        for key in EXECUTION_KEYS:
            d["run"].pop(key, None)
        return json.dumps(d, sort_keys=True, separators=(",", ":"))

    # --- the points -----------------------------------------------------------------------------
    @property
    def is_grid(self) -> bool:
        """True when the points are the cartesian product of the axes (no ``[sample]``)."""
        return self.sample is None

    @property
    def n_points(self) -> int:
        n = 1 if self.sample is None else self.sample.n
        for a in self.point_axes:
            if not self.axes[a].is_sampled:
                n *= len(self.axes[a].grid_values())
        return n

    def grid_axes(self) -> dict[str, np.ndarray]:
        """The values of each grid axis (only for grid specs)."""
        if not self.is_grid:
            raise ValueError("a sampled spec has no grid axes")
        return {a: self.axes[a].grid_values() for a in self.point_axes}

    def grid_index(self) -> np.ndarray:
        """``(n_points, len(point_axes))`` integer index of each point on the grid axes (grid specs only)."""
        shape = [len(v) for v in self.grid_axes().values()]
        return np.array(list(itertools.product(*[range(s) for s in shape])), dtype=np.int32)

    def points(self) -> np.ndarray:
        """``(n_points, len(point_axes))`` array of (xi1, xi2, mu[, delta_max][, stiffness]), in
        the store's point order."""
        names = self.point_axes
        if self.is_grid:
            vals = self.grid_axes()
            pts = np.array(list(itertools.product(*vals.values())), dtype=float)
            return pts.reshape(-1, len(names))
        sampled = [a for a in names if self.axes[a].is_sampled]
        fixed = [a for a in names if not self.axes[a].is_sampled]
        u = self.sample.unit(len(sampled))
        cols = {a: self.axes[a].from_unit(u[:, k]) for k, a in enumerate(sampled)}
        rows = []
        combos = list(itertools.product(*[self.axes[a].grid_values() for a in fixed]))
        for combo in combos:  # each fixed combination crossed with the whole sample
            block = np.empty((self.sample.n, len(names)))
            for k, a in enumerate(names):
                block[:, k] = cols[a] if a in cols else combo[fixed.index(a)]
            rows.append(block)
        return np.concatenate(rows, axis=0)

    def mu_values(self) -> tuple[np.ndarray, bool]:
        """The distinct mu of the points and whether they are a finite set (False: sampled mu)."""
        ax = self.axes["mu"]
        if ax.is_sampled:
            return np.array([ax.min, ax.max]), False
        return np.unique(ax.grid_values()), True

    def settings(self):
        """The :class:`solver.settings.Settings` of this sweep (``[solver]`` overrides applied)."""
        from solver.settings import Settings

        over = dict(self.solver)
        # (a stiffness axis: each point's K is passed with the point, the base stays inf)
        if "stiffness" not in self.axes and math.isfinite(self.stiffness):
            over["stiffness"] = self.stiffness
        try:
            return Settings.from_dict(over)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"solver: {exc}") from None


def preset_names() -> list[str]:
    """Names of the built-in presets (``study/presets/*.toml``)."""
    base = resources.files("study") / "presets"
    return sorted(p.name[:-5] for p in base.iterdir() if p.name.endswith(".toml"))


def load_preset(name: str) -> SweepSpec:
    """A built-in preset by name (``demo``, ``tiny``); ``ValueError`` listing them if unknown."""
    names = preset_names()
    if name not in names:
        raise ValueError(f"preset = {name!r} is not a built-in preset; known: {names}")
    raw = (resources.files("study") / "presets" / f"{name}.toml").read_bytes()
    return SweepSpec.from_dict(tomllib.loads(raw.decode()))


def as_spec(spec: SweepSpec | dict | str | Path) -> SweepSpec:
    """Accept a :class:`SweepSpec`, a TOML-shaped dict, a path to a TOML file or a preset name."""
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, dict):
        return SweepSpec.from_dict(spec)
    p = Path(spec)
    if p.suffix == ".toml" or p.exists():
        return SweepSpec.from_toml(p)
    return load_preset(str(spec))
