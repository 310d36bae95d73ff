"""Transitional alias of :mod:`solver.system.system2d` while the architecture step lands (removed at its end)."""

from solver.system.system2d import *  # noqa: F403
from solver.system.system2d import FarField, State2D, System2D  # noqa: F401
