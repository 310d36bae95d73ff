"""The result record of one approach-retraction cycle.

Units contract: forces ``F`` in units of 3 pi R w (compressive positive), approach ``delta`` in Guduru
units c_r^2 / R, ``D`` in units of eps (gap equation), contact radius ``C`` in units of c_r, pressure
``P = p / (8 w / 3 eps)`` (attraction positive) on ``rho = r / sqrt(R eps)``, dissipated energy
``W_d = loop integral of F dDelta`` in units of 3 pi w c_r^2.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from solver.status import Flag
from solver.units import WD_PER_ENERGY, d_to_delta


@dataclass
class Branch:
    """The recorded stable states of one direction (approach or retraction), in schedule order."""

    d: np.ndarray
    delta: np.ndarray
    force: np.ndarray
    contact_radius: np.ndarray
    contact_fraction: np.ndarray
    #: total energy (elastic + interaction) of each state, units (8 w / 3) R eps
    energy: np.ndarray | None = None
    #: stage position of each state with a stage spring (0 < K < inf), units c_r^2 / R
    stage: np.ndarray | None = None
    #: 2D grid only (:mod:`solver.contact2d`): contact area (cells with H <= 1) in c_r^2, its
    #: extents along X (across waviness) and Y (along its crests) in c_r, separate patches
    contact_area: np.ndarray | None = None
    extent_x: np.ndarray | None = None
    extent_y: np.ndarray | None = None
    n_patches: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.d)

    def to_dict(self) -> dict:
        return {k: _jsonable(v) for k, v in asdict(self).items() if v is not None}

    @classmethod
    def empty(cls) -> Branch:
        z = np.zeros(0)
        return cls(z, z.copy(), z.copy(), z.copy(), z.copy(), z.copy())


@dataclass
class Jump:
    """An instability: at fixed ``d`` the state left its branch for another stable state."""

    direction: str  # "approach" or "retraction"
    d: float
    delta: float
    force_before: float
    force_after: float
    contact_radius_before: float
    contact_radius_after: float
    #: D of the last state on the old branch (the fold lies in [d_before, d])
    d_before: float = float("nan")
    #: total energy before (at d_before) and after (at d), units (8 w / 3) R eps
    energy_before: float = float("nan")
    energy_after: float = float("nan")
    #: energy the jump released below the old branch's continuation, units 3 pi w c_r^2 (those
    #: of W_d: under displacement control the loop area is the sum over the cycle's jumps)
    dissipated_energy: float = float("nan")
    #: with a stage spring: the stage position at the jump (c_r^2 / R), NaN otherwise (left out
    #: of the JSON)
    stage: float = float("nan")

    def to_dict(self) -> dict:
        d = {k: _jsonable(v) for k, v in asdict(self).items()}
        if not math.isfinite(self.stage):
            del d["stage"]
        return d

    @classmethod
    def from_record(cls, rec, mu: float, rho_per_c: float) -> Jump:
        """The jump of a :class:`solver.path.follower.JumpRecord` (gap-equation units) in this record's
        units; ``rho_per_c`` is c_r in sqrt(R eps)."""
        return cls(
            direction=rec.direction,
            d=rec.d,
            delta=d_to_delta(rec.d, mu),
            force_before=rec.force_before,
            force_after=rec.force_after,
            contact_radius_before=rec.contact_radius_before / rho_per_c,
            contact_radius_after=rec.contact_radius_after / rho_per_c,
            d_before=rec.d_before,
            energy_before=rec.energy_before,
            energy_after=rec.energy_after,
            dissipated_energy=WD_PER_ENERGY * rec.dissipation / mu,
            stage=d_to_delta(rec.stage, mu),
        )


@dataclass
class Curve:
    """The whole equilibrium curve in arc-length order (:mod:`solver.path.curve`), stable and
    unstable branches alike; units as :class:`Branch`.  ``n_negative`` counts the Hessian's
    negative eigenvalues under displacement control (``stable``: none)."""

    d: np.ndarray
    delta: np.ndarray
    force: np.ndarray
    contact_radius: np.ndarray
    energy: np.ndarray
    n_negative: np.ndarray
    #: what the tracing says of itself (mesh, steps, wall time, how it ended)
    info: dict = field(default_factory=dict)

    @property
    def stable(self) -> np.ndarray:
        return np.asarray(self.n_negative) == 0

    def __len__(self) -> int:
        return len(self.d)

    def to_dict(self) -> dict:
        return {
            "delta": _jsonable(np.asarray(self.delta, float)),
            "force": _jsonable(np.asarray(self.force, float)),
            "contact_radius": _jsonable(np.asarray(self.contact_radius, float)),
            "stable": [bool(x) for x in self.stable],
            "n_negative": [int(x) for x in self.n_negative],
            "d": _jsonable(np.asarray(self.d, float)),
            "energy": _jsonable(np.asarray(self.energy, float)),
            "info": {k: _jsonable(v) for k, v in self.info.items()},
        }


@dataclass
class Result:
    """What :func:`solver.run_point` returns; see the module docstring for units.

    Examples
    --------
    >>> from solver.run import run_point
    >>> r = run_point({"xi1": 0.0, "xi2": 0.0, "mu": 1.0})
    >>> r.status, r.code, sorted(r.summary())[:3]
    ('ok', '', ['code', 'converged', 'delta_max'])
    """

    xi1: float
    xi2: float
    mu: float
    delta_max: float
    model: str
    approach: Branch
    retraction: Branch
    pull_off_force: float
    dissipated_energy: float
    jumps: list[Jump]
    converged: bool
    status: str  # "ok" or "failed"
    message: str = ""
    #: what the result should be read with (codes of solver.status; each a str, its message)
    warnings: list[Flag] = field(default_factory=list)
    n_steps: int = 0
    n_iterations: int = 0
    max_residual: float = math.nan
    wall_time_s: float = math.nan
    resolution: dict = field(default_factory=dict)
    model_reason: str = ""
    #: label -> {"direction", "d", "rho", "pressure"}; on the 2D grid (model "2d") the profiles
    #: through the sphere axis: "rho" the signed X of the cells, "pressure" along X, "rho_y"
    #: the signed Y and "pressure_y" along Y
    pressures: dict = field(default_factory=dict)
    #: the failure's code (solver.status) when ``status == "failed"``, else ""
    code: str = ""
    #: stage spring K (3 pi R w / (c_r^2 / R)); inf: displacement control, 0: load control
    stiffness: float = math.inf
    #: ``Settings(branches="all")``: the whole equilibrium curve, unstable branches included
    equilibrium: Curve | None = None
    #: 2D grid only: label -> {"direction", "d", "delta", "force", "x", "pressure", "gap"}, the
    #: whole P and H fields (n x n, X along axis 0, on cell centres x) at the pressure_at states,
    #: the deepest approach ("deepest") and pull-off ("pull-off"); left out of the JSON (size)
    fields: dict = field(default_factory=dict)

    @property
    def warning_codes(self) -> list[str]:
        """The codes of :attr:`warnings`, for matching."""
        return [Flag.from_any(w).code for w in self.warnings]

    @property
    def n_jumps(self) -> int:
        return len(self.jumps)

    def summary(self) -> dict:
        """The scalar part of the record, JSON-ready."""
        return (
            scalars(self, _SUMMARY_SCENE)
            | {"warnings": [Flag.from_any(w).to_dict() for w in self.warnings]}
            | scalars(self, _SUMMARY_WORK)
            | {"resolution": {k: _jsonable(v) for k, v in self.resolution.items()}}
            | ({"stiffness": self.stiffness} if math.isfinite(self.stiffness) else {})
        )

    def to_dict(self, curves: bool = True) -> dict:
        out = self.summary()
        out["jumps"] = [j.to_dict() for j in self.jumps]
        if curves:
            out["approach"] = self.approach.to_dict()
            out["retraction"] = self.retraction.to_dict()
            if self.equilibrium is not None:
                out["equilibrium"] = self.equilibrium.to_dict()
            out["pressures"] = {
                k: {kk: _jsonable(vv) for kk, vv in v.items()} for k, v in self.pressures.items()
            }
        return out

    def to_json(self, curves: bool = True, **kw) -> str:
        return json.dumps(self.to_dict(curves=curves), **kw)


#: The record's scalars in the order a summary lists them: the scene and outcome, then the work.
_SUMMARY_SCENE = (
    "xi1", "xi2", "mu", "delta_max", "model", "model_reason", "pull_off_force",
    "dissipated_energy", "converged", "status", "code", "message",
)  # fmt: skip
_SUMMARY_WORK = ("n_jumps", "n_steps", "n_iterations", "max_residual", "wall_time_s")


def scalars(obj, names) -> dict:
    """``{name: obj.name}`` for ``names``, JSON-ready (floats that are not finite as None, numpy
    scalars as Python's): the scalar part of a record.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> scalars(SimpleNamespace(f=float("nan"), n=np.int64(3), ok=np.bool_(True)), ("f", "n", "ok"))
    {'f': None, 'n': 3, 'ok': True}
    """
    return {k: _jsonable(getattr(obj, k)) for k in names}


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _jsonable(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, np.ndarray):
        return [_num(x) for x in v.tolist()] if v.dtype.kind == "f" else v.tolist()
    if isinstance(v, (np.floating, float)):
        return _num(v)
    if isinstance(v, np.integer):
        return int(v)
    return v
