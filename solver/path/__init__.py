"""Path following: the cycle walked along the schedule, its moving mesh and the whole curve.

Units contract: gap-equation units (``D``, ``u``, ``H`` in eps, ``rho`` in sqrt(R eps), energies in
(8 w / 3) R eps); forces ``F`` in 3 pi R w.  Each module converts nothing; :mod:`solver.record`
turns what they record into the result's units.

One job a module:

* :mod:`~solver.path.track`: the schedule and what a walk records (tracks, jumps, the outcome);
* :mod:`~solver.path.follower`: the displacement-controlled cycle (:class:`PathFollower`);
* :mod:`~solver.path.loading`: a stage spring or load control (:class:`StageFollower`);
* :mod:`~solver.path.states`: the path's states kept by run, for the whole curve;
* :mod:`~solver.path.adaptive_mesh`: the radial mesh fine only around the contact edges;
* :mod:`~solver.path.remesh`: carrying a state onto a new mesh as the edge moves;
* :mod:`~solver.path.transport`: the predictor that carries a fast edge along;
* :mod:`~solver.path.tracer`: one pseudo-arc-length walk along the curve, through its folds;
* :mod:`~solver.path.moving_mesh`: the moving fine zone for such a walk;
* :mod:`~solver.path.splice`: the whole curve from the path's states and walks between them;
* :mod:`~solver.path.curve`: the whole curve of a run (:func:`equilibrium_curve`).

The schedule and the records (:mod:`~solver.path.track`) are re-exported here (``from solver.path
import schedule``, as before the package); the followers are imported from their modules (the
systems import :mod:`~solver.path.transport`, so this package imports nothing that imports them).
"""

from solver.path.track import JumpRecord, PathOutcome, Track, schedule

__all__ = ["JumpRecord", "PathOutcome", "Track", "schedule"]
