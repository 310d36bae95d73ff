"""Parameter studies: Dask sweeps into Zarr stores, GP surrogates, phase maps and the ``ripple`` CLI.

Units contract: inputs and outputs use the solver's Guduru units (``F`` in 3 pi R w, ``Delta`` in
c_r^2 / R, ``W_d`` in 3 pi w c_r^2); see :mod:`solver.result`.
"""

__all__ = ["open_store"]


def __getattr__(name):
    if name == "open_store":
        from study.store import open_store

        return open_store
    raise AttributeError(name)
