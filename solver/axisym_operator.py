"""Transitional alias of :mod:`solver.substrate.axisym` while the architecture step lands (removed at its end)."""

from solver.substrate.axisym import *  # noqa: F403
