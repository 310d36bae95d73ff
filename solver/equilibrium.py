"""Transitional alias of :mod:`solver.system.axisym` while the architecture step lands (removed at its end)."""

from solver.status import NotConverged  # noqa: F401
from solver.system.axisym import *  # noqa: F403
from solver.system.axisym import AxisymSystem, State, contact_measures  # noqa: F401
from solver.system.descent import backtrack, step_limit  # noqa: F401
