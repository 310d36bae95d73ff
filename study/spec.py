"""Sweep specifications: which (xi1, xi2, mu) points a parameter study runs, and how.

Units contract: the axes are the solver's dimensionless scene parameters (see :mod:`solver.params`):
``xi1 = k c_r`` (ripple wavenumber), ``xi2 = 3 pi A R / (4 c_r^2)`` (ripple amplitude), ``mu`` the
Tabor parameter; ``[run] delta_max`` is the deepest approach in Guduru units ``c_r^2 / R``,
``[run] stiffness`` the stage spring K in ``3 pi R w / (c_r^2 / R)`` (``inf``, the default:
displacement control; ``0``: load control; :mod:`solver.loading`).  Either of the two may instead
be an axis of the study (``[axes] delta_max = [0.5, 1, 2]``, a range or sampled bounds, as the
scene's axes; given once, under ``[axes]`` or under ``[run]``): the points then carry it as a
fourth (fifth) column, :data:`EXTRA_AXES` order after ``xi1, xi2, mu`` (:attr:`SweepSpec.point_axes`).

The surface (issue 26): ``[run] surface = "concentric"`` (the default, every earlier study's) or
``"waviness"`` (straight ripples ``U = -A_hat (1 - cos K X)`` with the same ``xi1, xi2``, on the 2D
grid; :mod:`solver.surface`), and where the sphere lands, ``[run] offset = [x, y]`` (sqrt(R eps),
from a crest line or the ripples' centre) or an axis ``[axes] offset_x = [...]`` (``y = 0``; given
once).  Concentric ripples run on the 2D grid with ``[solver] model = "2d"`` or an offset.  A 2D
study refuses the radial-only settings (``model = "axisym"``, a stage ``stiffness``, ``branches =
"all"``).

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
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from solver.params import RANGES, Scene, check_value
from study.spec_axis import Axis, Sample
from study.spec_keys import (
    AXES,
    EXECUTION_KEYS,
    EXTRA_AXES,
    MAX_POINTS,
    MAX_WORKER_LOSSES,
    RANGE_KEYS,
    RUN_KEYS,
    RUN_OF_AXIS,
    SAMPLE_KEYS,
    SAMPLE_METHODS,
    SCALES,
    TOP_KEYS,
    check_offset,
    check_point_timeout,
    check_stiffness,
    check_surface,
    check_worker_losses,
    refuse_unknown,
)

# (the spec's vocabulary and its axes live beside it; imported from here as before)
__all__ = [
    "AXES",
    "EXECUTION_KEYS",
    "EXTRA_AXES",
    "MAX_POINTS",
    "MAX_WORKER_LOSSES",
    "RANGE_KEYS",
    "RUN_KEYS",
    "SAMPLE_KEYS",
    "SAMPLE_METHODS",
    "SCALES",
    "TOP_KEYS",
    "Axis",
    "Sample",
    "SweepSpec",
    "as_spec",
    "check_point_timeout",
    "check_stiffness",
    "check_worker_losses",
    "load_preset",
    "preset_names",
]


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

    Examples
    --------
    A 2 x 2 x 1 grid; ``xi1`` is the slowest axis:

    >>> import tomllib
    >>> spec = SweepSpec.from_dict(tomllib.loads('''
    ... [axes]
    ... xi1 = [2.0, 4.0]
    ... xi2 = { min = 0.0, max = 0.1, num = 2 }
    ... mu = [1.0]
    ... '''))
    >>> spec.n_points, spec.points()[1].tolist(), spec.delta_max
    (4, [2.0, 0.1, 1.0], 1.0)
    >>> SweepSpec.from_dict({"axes": {"xi1": [2.0], "xi2": [0.0], "mu": [-1.0]}})
    Traceback (most recent call last):
    ValueError: axes.mu[0] = -1 is outside the allowed range (0, 20]
    """

    axes: dict[str, Any]
    sample: Any = None
    delta_max: float | None = None
    solver: dict = field(default_factory=dict)
    description: str = ""
    stiffness: float | None = None
    point_timeout_s: float | None = None
    max_worker_losses: int = MAX_WORKER_LOSSES
    #: the study's surface (:data:`study.spec_keys.SURFACES`; None: concentric) and the sphere's
    #: offset (x, y) in sqrt(R eps) (None: centred, or x the ``offset_x`` axis)
    surface: str | None = None
    offset: Any = None

    def __post_init__(self):
        if not isinstance(self.axes, dict):
            raise ValueError(f"axes = {self.axes!r} must be a table naming {list(AXES)}")
        refuse_unknown("axes", self.axes, AXES + EXTRA_AXES)
        missing = [a for a in AXES if a not in self.axes]
        if missing:
            raise ValueError(f"axes: missing {missing}; every sweep names {list(AXES)}")
        for a in EXTRA_AXES:
            r = RUN_OF_AXIS.get(a, a)
            if a in self.axes and getattr(self, r) is not None:
                raise ValueError(f"axes.{a} and run.{r}: give {r} once, as an axis or under [run]")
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
        object.__setattr__(
            self, "surface", check_surface("run.surface", self.surface or "concentric")
        )
        off = None if self.offset is None else check_offset("run.offset", self.offset)
        object.__setattr__(self, "offset", off)
        self._refuse_radial_only()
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
    def is_2d(self) -> bool:
        """Whether the study's rippled points run on the 2D grid: straight ripples, an offset
        sphere (or an ``offset_x`` axis), or ``[solver] model = "2d"``."""
        off = self.offset is not None and self.offset != (0.0, 0.0)
        return (
            self.surface != "concentric"
            or off
            or "offset_x" in self.axes
            or self.solver.get("model") == "2d"
        )

    def _refuse_radial_only(self) -> None:
        """A study on the 2D grid with a setting only the radial mesh has: refused, named."""
        if not self.is_2d:
            return
        what = (
            f"run.surface = {self.surface!r}"
            if self.surface != "concentric"
            else ("axes.offset_x" if "offset_x" in self.axes else "run.offset")
            if self.solver.get("model") != "2d"
            else "solver.model = '2d'"
        )
        if self.solver.get("model") == "axisym":
            raise ValueError(
                f"solver.model = 'axisym' with {what}: these scenes are not axisymmetric and run "
                "on the 2D grid; use model = 'auto' or '2d'"
            )
        if "stiffness" in self.axes or math.isfinite(self.stiffness):
            raise ValueError(
                f"run.stiffness with {what}: a stage spring is implemented on the radial mesh "
                "only, and these scenes run on the 2D grid (leave stiffness out: inf)"
            )
        if self.solver.get("branches", "stable") != "stable":
            raise ValueError(
                f"solver.branches = {self.solver['branches']!r} with {what}: the whole "
                "equilibrium curve is traced on the radial mesh only (branches = 'stable')"
            )

    @property
    def geometry(self) -> tuple[str, tuple[float, float]]:
        """``(surface, offset)`` the store records (offset ``(0, 0)`` where none is given; with
        an ``offset_x`` axis the points carry x)."""
        return self.surface, self.offset or (0.0, 0.0)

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
        refuse_unknown("spec", d, TOP_KEYS)
        if "axes" not in d:
            raise ValueError("spec: missing [axes]; every sweep names xi1, xi2 and mu")
        run = d.get("run", {})
        if not isinstance(run, dict):
            raise ValueError(f"run = {run!r} must be a table with keys {list(RUN_KEYS)}")
        refuse_unknown("run", run, RUN_KEYS)
        return cls(
            axes=dict(d["axes"]) if isinstance(d["axes"], dict) else d["axes"],
            sample=d.get("sample"),
            delta_max=run.get("delta_max"),
            solver=d.get("solver", {}),
            description=d.get("description", ""),
            stiffness=run.get("stiffness"),
            point_timeout_s=run.get("point_timeout_s"),
            max_worker_losses=run.get("max_worker_losses", MAX_WORKER_LOSSES),
            surface=run.get("surface"),
            offset=run.get("offset"),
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
        # (the concentric, centred surface stays out: the canonical form of every earlier study
        # holds)
        if self.surface != "concentric":
            out["run"]["surface"] = self.surface
        if self.offset is not None and self.offset != (0.0, 0.0):
            out["run"]["offset"] = [float(v) for v in self.offset]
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
    """Names of the built-in presets (``study/presets/*.toml``).

    Examples
    --------
    >>> {"demo", "tiny"} <= set(preset_names())
    True
    """
    base = resources.files("study") / "presets"
    return sorted(p.name[:-5] for p in base.iterdir() if p.name.endswith(".toml"))


def load_preset(name: str) -> SweepSpec:
    """A built-in preset by name (``demo``, ``tiny``); ``ValueError`` listing them if unknown.

    Examples
    --------
    >>> load_preset("tiny").point_axes
    ('xi1', 'xi2', 'mu')
    """
    names = preset_names()
    if name not in names:
        raise ValueError(f"preset = {name!r} is not a built-in preset; known: {names}")
    raw = (resources.files("study") / "presets" / f"{name}.toml").read_bytes()
    return SweepSpec.from_dict(tomllib.loads(raw.decode()))


def as_spec(spec: SweepSpec | dict | str | Path) -> SweepSpec:
    """Accept a :class:`SweepSpec`, a TOML-shaped dict, a path to a TOML file or a preset name.

    Examples
    --------
    A name that is no file is a preset's:

    >>> as_spec("tiny") == load_preset("tiny")
    True
    """
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, dict):
        return SweepSpec.from_dict(spec)
    p = Path(spec)
    if p.suffix == ".toml" or p.exists():
        return SweepSpec.from_toml(p)
    return load_preset(str(spec))
