"""What a walk records: the schedule itself, each direction's states, the jumps; the curve's trace.

Units contract: gap-equation units (``D`` in eps, contact radii in sqrt(R eps), energies in
(8 w / 3) R eps); forces ``F`` in 3 pi R w.  :mod:`solver.record` converts to the result's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solver.settings import Resolution

__all__ = ["CurveTrace", "JumpRecord", "PathOutcome", "StateColumns", "Track", "schedule"]


def schedule(res: Resolution, pressure_at=()) -> np.ndarray:
    """D values from an integer counter: D_k = d_start + k d_d up to d_max, plus requested D.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> from solver.settings import Settings
    >>> res = Settings().resolve(seed_case("A2"))
    >>> d = schedule(res, pressure_at=(-1.0,))
    >>> float(d[0]) == res.d_start, float(d[-1]) == res.d_max, -1.0 in d
    (True, True, True)
    """
    n = math.ceil((res.d_max - res.d_start) / res.d_d - 1e-9)
    d = res.d_start + res.d_d * np.arange(n + 1)
    d[-1] = min(d[-1], res.d_max) if n > 0 else d[-1]
    d = np.concatenate([d[:-1], [res.d_max]])
    extra = [x for x in pressure_at if res.d_start < x < res.d_max]
    return np.unique(np.concatenate([d, extra]))


@dataclass
class JumpRecord:
    """A jump as the path follower finds it, in gap-equation units (``D`` in eps, contact radii
    in sqrt(R eps), energies in (8 w / 3) R eps); :meth:`solver.result.Jump.from_record` converts."""

    direction: str  # "approach" or "retraction"
    d: float  # where the state jumped
    d_before: float  # the last state on the old branch (the fold lies in [d_before, d])
    force_before: float
    force_after: float
    contact_radius_before: float
    contact_radius_after: float
    energy_before: float
    energy_after: float
    #: energy released below the old branch's continuation
    dissipation: float
    #: largest change of the surface displacement (eps)
    size: float
    #: with a stage spring (solver.path.loading): the stage position at the jump (eps); NaN under
    #: displacement control (the jump is at fixed D) and under load control (at fixed load)
    stage: float = math.nan


@dataclass
class StateColumns:
    """The columns every walk records, one entry a state: approach D, force, energy, contact
    radius (gap-equation units); :class:`Track` and :class:`CurveTrace` add their own."""

    d: list = field(default_factory=list)
    force: list = field(default_factory=list)
    energy: list = field(default_factory=list)
    contact_radius: list = field(default_factory=list)


@dataclass
class Track(StateColumns):
    """Recorded states of one direction."""

    contact_fraction: list = field(default_factory=list)


@dataclass
class PathOutcome:
    approach: Track
    retraction: Track
    jumps: list
    pressures: dict
    n_iterations: int
    max_residual: float
    n_bisections: int
    converged: bool
    message: str
    warnings: list
    #: element-scale snaps of the edge (descents at the smallest step that were no jump)
    n_snaps: int = 0
    #: the failure's code (solver.status) when ``converged`` is False, else ""
    code: str = ""


@dataclass
class CurveTrace(StateColumns):
    """The traced states in arc-length order (gap-equation units)."""

    n_negative: list = field(default_factory=list)
    #: dD/ds at each state (the tangent's D component, unit arc length): folds where it changes sign
    d_rate: list = field(default_factory=list)
    #: dF/ds at each state (from the tangent: dH/ds = -tD - tu)
    f_rate: list = field(default_factory=list)
    #: the displacement of each state, where asked for (``trace(..., keep=True)``)
    u: list = field(default_factory=list)
    keep: bool = False
    #: the moving mesh: E_old - E_new summed over the rebuilds (keeps the energy continuous),
    #: how many rebuilds and the largest mesh
    energy_offset: float = 0.0
    n_remesh: int = 0
    n_nodes_max: int = 0
    n_factor: int = 0
    n_iterations: int = 0
    #: states taken from the displacement-controlled path (trace_from_path)
    n_path_states: int = 0
    #: rebuilds of the moving mesh after which the state's inertia differs (no fold recorded)
    remesh_inertia: int = 0
    wall_time_s: float = math.nan
    message: str = ""
    complete: bool = False

    #: ``(D, F, change of n_negative)`` at each fold, located where dD/ds = 0 (Illinois in arc
    #: length between the two states whose inertia differs)
    folds: list = field(default_factory=list)
