"""Transitional alias of :mod:`solver.reference` while the architecture step lands (removed at its end)."""

from solver.reference import *  # noqa: F403
from solver.reference import __all__  # noqa: F401
