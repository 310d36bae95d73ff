"""Physics of the rippled-sphere adhesion problem: parameters, analytic references and the BEM.

Import the pieces from their modules (``solver.params``, ``solver.analytic``, ``solver.run``); the
names below are the public entry points.
"""

from solver.params import PhysicalScene, Scene, jump_to_contact, monotonicity, seed_case

__all__ = ["PhysicalScene", "Scene", "jump_to_contact", "monotonicity", "run_point", "seed_case"]
__version__ = "0.1.0"


def __getattr__(name):
    # run_point pulls in scipy and numba; keep `import solver` light for the CLI and the workers.
    if name == "run_point":
        from solver.run import run_point

        return run_point
    raise AttributeError(name)
