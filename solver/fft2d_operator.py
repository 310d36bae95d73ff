"""Transitional alias of :mod:`solver.substrate.fft2d` while the architecture step lands (removed at its end)."""

from solver.substrate.fft2d import *  # noqa: F403
