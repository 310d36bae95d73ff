"""The displacement-controlled path's states, kept for the whole equilibrium curve.

Units contract: gap-equation units (``D``, ``u`` in eps, energies in (8 w / 3) R eps, contact radii
in sqrt(R eps)); forces ``F`` in 3 pi R w: those of :class:`solver.path.follower.Track`.

Every state the path records is a certified stable equilibrium, and so a state of the whole
equilibrium curve; between two jumps (or a jump and an end of the cycle) a direction's states form
a *run* on one stable branch.  :class:`RecordingFollower` is :class:`~solver.path.follower.PathFollower`
unchanged (the same steps, the same records) that also keeps, per run, its states' ``D``, force,
energy and contact radius, every state's displacement, and at the runs' ends the mesh (system) and
the fine zone the state lives on, from which :mod:`solver.path.splice` resumes the curve across
the unstable stretches.  Interior states keep no system (on the moving mesh a system per rebuild
would hold its dense matrices): only ends can be resumed from.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver.path.follower import PathFollower, Track

__all__ = ["PathRun", "RecordingFollower", "RunEnd"]


@dataclass
class RunEnd:
    """A run's end state as the curve resumes from it: its displacement on ``system`` (the mesh it
    was solved on, with the moving mesh's fine ``zone``), its raw energy on that mesh and the
    energy the path recorded (raw + the path's remesh offsets)."""

    d: float
    u: np.ndarray
    system: object
    zone: object
    energy_raw: float
    energy: float


@dataclass
class PathRun:
    """The states of one direction between two jumps, in the order the path walked them."""

    direction: str
    d: list = field(default_factory=list)
    force: list = field(default_factory=list)
    energy: list = field(default_factory=list)
    contact_radius: list = field(default_factory=list)
    u: list = field(default_factory=list)
    first: RunEnd | None = None
    last: RunEnd | None = None

    def ascending(self) -> bool:
        """Whether the run walks D upwards (the approach's) or downwards (the retraction's)."""
        return self.direction == "approach"


class RecordingFollower(PathFollower):
    """:class:`~solver.path.follower.PathFollower` that keeps its states by run (:attr:`runs`).

    Examples
    --------
    >>> from solver.params import seed_case
    >>> from solver.path.track import schedule
    >>> from solver.settings import Settings
    >>> from solver.system.axisym import AxisymSystem
    >>> res = Settings().resolve(seed_case("A2"))
    >>> f = RecordingFollower(AxisymSystem.of(seed_case("A2")), schedule(res), Settings(), res.d_min_step)
    >>> f.run().converged, [r.direction for r in f.runs][:2]
    (True, ['approach', 'approach'])
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.runs: list[PathRun] = []
        self._n_jumps = 0

    def _record(self, track: Track, st, direction: str):
        super()._record(track, st, direction)
        end = RunEnd(
            st.d, st.u.copy(), self.sys, self.remesher.zone if self.remesher is not None else None,
            st.energy, track.energy[-1],
        )  # fmt: skip
        new_run = (
            not self.runs
            or self.runs[-1].direction != direction
            or len(self.jumps) != self._n_jumps
        )
        if new_run:
            self.runs.append(PathRun(direction, first=end))
            self._n_jumps = len(self.jumps)
        run = self.runs[-1]
        run.d.append(float(st.d))
        run.force.append(float(st.force))
        run.energy.append(float(track.energy[-1]))
        run.contact_radius.append(float(track.contact_radius[-1]))
        run.u.append(end.u)
        run.last = end
