"""What the three failure maps share: the contact and refinement thresholds, the default grid, a
solver run on one thread.

Units contract: as :mod:`study.failure_maps` (contact fractions dimensionless, relative changes).
"""

from __future__ import annotations

import numpy as np

from solver.params import Scene
from solver.result import Result
from solver.run import run_point
from solver.settings import Settings
from solver.status import UNDER_RESOLVED_RIPPLE, UNDER_RESOLVED_ZONE
from solver.threads import single_thread

__all__ = [
    "DEFAULT_MU", "DEFAULT_XI1", "DEFAULT_XI2", "FULL_CONTACT", "REFINE_TOL", "UNDER_RESOLVED",
]  # fmt: skip

#: Contact fraction at delta_max above which the contact counts as full.  A full disc on the radial
#: mesh reads 0.97-1.0 (the edge annulus is partly open); ring contact in the troughs of A4 reads
#: ~0.3-0.6, so 0.9 separates the two with margin on both sides.
FULL_CONTACT = 0.9
#: A relative change of F_c above this between a setting and refine 2 means "needs refinement".
REFINE_TOL = 0.01
#: The warnings that mark a run under-resolved (:mod:`solver.status` codes).
UNDER_RESOLVED = frozenset({UNDER_RESOLVED_ZONE, UNDER_RESOLVED_RIPPLE})

DEFAULT_XI1 = tuple(float(x) for x in np.geomspace(3.0, 50.0, 5))
DEFAULT_XI2 = (-0.15, 0.05, 0.25, 0.45)
DEFAULT_MU = 1.6  # the seed's A4 (mu = 1.6) lies inside the default map


def logger(log):
    """``log`` or a logger that says nothing."""
    return log or (lambda _msg: None)


def run(scene: Scene, settings: Settings) -> Result:
    """``run_point(scene, settings)`` on one BLAS/OpenMP thread (a map runs many small solves)."""
    with single_thread():
        return run_point(scene, settings)
