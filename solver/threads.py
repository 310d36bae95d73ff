"""One thread per process for BLAS, OpenMP and numba: the one place that says how.

The solver's dense calls are small (a few hundred unknowns); on a shared machine a second BLAS
thread made small dot products ~100x slower.  A process that runs solver work (a Dask worker, a
benchmark, a timed notebook cell) pins its pools once; ``pin_environment`` must run before numpy
is first imported to reach OpenBLAS's own start-up, ``pin_pools`` covers libraries already loaded.
No units here.
"""

from __future__ import annotations

import os
import sys

#: Thread-count variables pinned to 1 (one single-threaded task per core).
THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}

_PINNED: list = []  # the process-wide threadpool limit, once set (kept referenced on purpose)


def pin_environment(overwrite: bool = False) -> None:
    """Set :data:`THREAD_ENV` in ``os.environ`` (without overwriting a user's choice by default).

    Effective for libraries loaded afterwards and for child processes (Dask's worker processes).

    Examples
    --------
    >>> import os
    >>> pin_environment()
    >>> os.environ["OMP_NUM_THREADS"] != ""
    True
    """
    for var, value in THREAD_ENV.items():
        if overwrite:
            os.environ[var] = value
        else:
            os.environ.setdefault(var, value)


def single_thread():
    """A context manager limiting every loaded BLAS/OpenMP pool to one thread while it is open.

    Examples
    --------
    >>> import numpy as np
    >>> with single_thread():
    ...     x = np.ones((4, 4)) @ np.ones(4)
    >>> x.tolist()
    [4.0, 4.0, 4.0, 4.0]
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)


def pin_pools() -> None:
    """Pin the loaded BLAS/OpenMP pools (threadpoolctl) and numba to one thread, for good, once.

    The limit persists for the process; doing it per call costs ~3.5 ms (threadpoolctl walks the
    loaded libraries), a few per cent of a short solve.

    Examples
    --------
    >>> pin_pools()
    """
    if _PINNED:
        return
    _PINNED.append(single_thread())
    if "numba" in sys.modules:
        try:
            import numba

            numba.set_num_threads(1)
        except Exception:  # numba without a threading layer: nothing to pin
            pass
