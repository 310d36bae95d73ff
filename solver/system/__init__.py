"""The systems the path follower drives: substrate + interaction + undeformed gap at fixed D.

:mod:`~solver.system.protocol` declares what a system offers (:class:`System`); the radial
mesh's (:mod:`~solver.system.axisym`) and the 2D grid's (:mod:`~solver.system.system2d`)
implement it (``benchmarks/baseline.py`` wraps the radial one as the benchmark's dense-LU
baseline).  Units: gap-equation units (:mod:`solver.units`).
"""

from solver.system.protocol import System, SystemState

__all__ = ["System", "SystemState"]
