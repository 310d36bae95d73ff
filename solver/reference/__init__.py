"""Analytic references: JKR, Guduru's full-contact solution (with its Struve functions and
validity verdict), Kesari's envelope, the displacement-controlled cycle on Guduru's curve, and
the Maugis-Dugdale sphere.  Each lives in its own module; this package re-exports their public
names.

Units contract
--------------
Guduru units (:mod:`solver.units`): contact radius ``C = c / c_r``, approach ``Delta = delta R / c_r^2``
(``delta > 0`` pushes the sphere in), load ``F = f / (3 pi R w)`` compressive positive (pull-off
forces are reported positive, ``F_c = -min F``), ripple ``xi1 = k c_r``, ``xi2 = 3 pi A R / (4 c_r^2)``.
The Tabor parameter does not enter: these are zero-range (JKR-limit) references.
Maugis's own units in :mod:`solver.reference.maugis`.
"""

from solver.reference import guduru
from solver.reference.cycle import (
    AnalyticCycle,
    AnalyticJump,
    CyclePath,
    analytic_cycle,
    pull_off_at_depths,
)
from solver.reference.guduru import *  # noqa: F403 (its __all__, listed once there)
from solver.reference.jkr import jkr_delta, jkr_force
from solver.reference.kesari import Envelope, kesari_envelope
from solver.reference.struve import struve_safe

__all__ = [
    "AnalyticCycle",
    "AnalyticJump",
    "CyclePath",
    "Envelope",
    "analytic_cycle",
    "jkr_delta",
    "jkr_force",
    "kesari_envelope",
    "pull_off_at_depths",
    "struve_safe",
    *guduru.__all__,
]
