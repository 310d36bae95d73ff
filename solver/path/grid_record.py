"""What a 2D run records beyond the path's own track: each state's contact, and whole fields.

Units contract: in, the 2D system's states (:class:`solver.system.system2d.State2D`: ``H`` in eps,
``P`` in 8 w / (3 eps), flat ``nx ny`` arrays, ``X`` along axis 0); out, the record's
(:mod:`solver.result`): contact area in ``c_r^2``, extents in ``c_r``
(:mod:`solver.contact2d`), fields ``P`` and ``H`` as ``nx x ny`` arrays on cell centres ``x``,
``y`` in sqrt(R eps).

:class:`GridFollower` is :class:`~solver.path.follower.PathFollower` unchanged (the same steps,
the same records) that also measures the contact of every state it records, and keeps the whole
pressure and gap fields at the states a figure shows (seed Fig. A3(c) in 2D): the ``pressure_at``
states, the deepest approach and the pull-off state (the most tensile one on retraction).
"""

from __future__ import annotations

import numpy as np

from solver.contact2d import Contact2D, contact_metrics
from solver.path.follower import PathFollower, Track
from solver.units import d_to_delta

__all__ = ["GridFollower", "attach_contact"]

#: Labels of the fields kept without being asked for.
DEEPEST, PULL_OFF = "deepest", "pull-off"


class GridFollower(PathFollower):
    """:class:`~solver.path.follower.PathFollower` on the 2D grid that keeps, per direction, the
    contact of every recorded state (:attr:`contacts`) and the fields at chosen states
    (:attr:`fields`).

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`~solver.path.follower.PathFollower`.
    shape, cell : (int, int), (float, float)
        The grid: ``nx x ny`` cells of ``hx x hy`` (sqrt(R eps); one number each: square).
    x, y : ndarray
        The cells' centre coordinates along X and along Y (sqrt(R eps); ``y`` default ``x``).
    c_r : float
        The JKR radius in sqrt(R eps) (the contact's units).

    Examples
    --------
    >>> from solver.params import Scene
    >>> from solver.path.track import schedule
    >>> from solver.settings import Grid2D, Settings
    >>> from solver.surface import Scene2D
    >>> from solver.system.system2d import System2D
    >>> scene = Scene(0.0, 0.0, 1.0, delta_max=0.1); s = Settings(grid_n=11, grid_h=0.5, d_d=0.2)
    >>> sysm = System2D.build(Scene2D(scene), Grid2D.choose(scene, s)); res = s.resolve(scene)
    >>> f = GridFollower(sysm, schedule(res), s, res.d_min_step, shape=11, cell=0.5, x=sysm.op.x, c_r=scene.c_r)
    >>> out = f.run()
    >>> len(f.contacts["approach"]) == len(out.approach.d), sorted(f.fields)
    (True, ['deepest', 'pull-off'])
    """

    def __init__(self, *args, shape, cell, x: np.ndarray, c_r: float, y=None, **kw):
        super().__init__(*args, **kw)
        self.shape = (shape, shape) if np.ndim(shape) == 0 else tuple(shape)
        self.cell = (cell, cell) if np.ndim(cell) == 0 else tuple(cell)
        self.x = np.asarray(x)
        self.y = self.x if y is None else np.asarray(y)
        self.c_r = c_r
        self.contacts: dict[str, list[Contact2D]] = {"approach": [], "retraction": []}
        self.fields: dict[str, dict] = {}
        self._d_end = float(self.schedule[-1])

    def _keep(self, label: str, st, direction: str) -> None:
        self.fields[label] = {
            "direction": direction,
            "d": float(st.d),
            "force": float(st.force),
            "x": self.x.copy(),
            "y": self.y.copy(),
            "pressure": np.array(self.sys.op.unfold(st.p)).reshape(self.shape),
            "gap": np.array(self.sys.op.unfold(st.h)).reshape(self.shape),
        }

    def _record(self, track: Track, st, direction: str):
        super()._record(track, st, direction)
        h = self.sys.op.unfold(st.h)  # the whole grid's (the mirror path's unknowns: a quarter)
        self.contacts[direction].append(
            contact_metrics(np.reshape(h, self.shape), self.cell, self.c_r)
        )
        for dp in self.pressure_at:
            if st.d == dp:
                self._keep(f"{direction}@{dp:g}", st, direction)
        if direction == "approach" and st.d == self._d_end:
            self._keep(DEEPEST, st, direction)
        if direction == "retraction" and (
            PULL_OFF not in self.fields or st.force < self.fields[PULL_OFF]["force"]
        ):
            self._keep(PULL_OFF, st, direction)


def attach_contact(result, follower: GridFollower) -> None:
    """Put the follower's per-state contact into ``result``'s branches (``contact_area``,
    ``extent_x``, ``extent_y``, ``n_patches``) and its fields, with their ``delta``, into
    ``result.fields``."""
    for direction in ("approach", "retraction"):
        cs = follower.contacts[direction]
        br = getattr(result, direction)
        br.contact_area = np.array([c.area for c in cs], float)
        br.extent_x = np.array([c.extent_x for c in cs], float)
        br.extent_y = np.array([c.extent_y for c in cs], float)
        br.n_patches = np.array([c.n_patches for c in cs], dtype=np.int64)
    result.fields = {
        k: v | {"delta": float(d_to_delta(v["d"], result.mu))} for k, v in follower.fields.items()
    }
