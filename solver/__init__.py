"""Physics of the rippled-sphere adhesion problem: parameters, analytic references and the BEM.

Import the pieces from their modules (``solver.params``, ``solver.reference``, ``solver.run``); the
names below are the public entry points, loaded on first use so that ``import solver`` (and
``solver.threads``, which must run before numpy is first imported) stays free of numpy, scipy and
numba.
"""

__all__ = ["PhysicalScene", "Scene", "jump_to_contact", "monotonicity", "run_point", "seed_case"]
__version__ = "0.1.0"

_FROM = {
    "PhysicalScene": "solver.params",
    "Scene": "solver.params",
    "jump_to_contact": "solver.params",
    "monotonicity": "solver.params",
    "seed_case": "solver.params",
    "run_point": "solver.run",
}


def __getattr__(name):
    if name in _FROM:
        import importlib

        return getattr(importlib.import_module(_FROM[name]), name)
    raise AttributeError(f"module 'solver' has no attribute {name!r}")
