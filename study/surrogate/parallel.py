"""Independent pieces of a fit side by side on this machine's cores.

No units: this module only schedules.  A fit's Gaussian processes run single-threaded BLAS
(:data:`study.surrogate.gpr.SMALL_N`), so on a 2-core machine one core idled through the two
costly parts of a fit that are made of independent pieces: the k-fold cross-validation (one GP
fit per fold and target, :func:`study.surrogate.validation.cross_validate`) and the physics
prior's table (one Guduru cycle per node, :func:`study.surrogate.prior_fit.build_prior`).  Here
they go to a pool of worker processes (joblib's ``loky``, which scikit-learn itself uses: it
runs the functions by value, so a user's script needs no ``if __name__ == "__main__"`` guard,
and it limits the workers' BLAS pools to one thread each).  Every piece is deterministic (fixed
seeds), so the pooled result is the serial one, bit for bit (tests/test_surrogate_parallel.py).

Starting the pool costs about a second (each worker imports scikit-learn); work below
:data:`PARALLEL_MIN_POINTS` runs (CV) or :data:`PARALLEL_MIN_NODES` nodes (the table) takes
less than that and runs in this process.  ``RIPPLE_FIT_JOBS`` sets the number of processes
(default: the CPUs this process may use; 1 runs everything here).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

__all__ = [
    "JOBS_ENV",
    "PARALLEL_MIN_NODES",
    "PARALLEL_MIN_POINTS",
    "beside",
    "fit_jobs",
    "run_pieces",
]

#: The environment variable that sets the number of fitting processes.
JOBS_ENV = "RIPPLE_FIT_JOBS"
#: A cross-validation goes to the pool from this many training runs (below, a fold's three GP
#: fits take well under the pool's start-up second).
PARALLEL_MIN_POINTS = 100
#: The prior's table goes to the pool from this many nodes (about 6 ms a node).
PARALLEL_MIN_NODES = 1000


def fit_jobs() -> int:
    """Processes a fit may use: ``RIPPLE_FIT_JOBS`` if set, else the CPUs this process may use.

    Examples
    --------
    >>> fit_jobs() >= 1
    True
    """
    raw = os.environ.get(JOBS_ENV, "").strip()
    if raw:
        try:
            jobs = int(raw)
        except ValueError:
            raise ValueError(
                f"{JOBS_ENV} = {raw!r}: must be a whole number of processes >= 1"
            ) from None
        if jobs < 1:
            raise ValueError(f"{JOBS_ENV} = {jobs}: must be a whole number of processes >= 1")
        return jobs
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_pieces(
    fn: Callable[..., Any], pieces: Sequence[tuple], *, pooled: bool, jobs: int | None = None
) -> list[Any]:
    """``[fn(*p) for p in pieces]``, on a process pool when ``pooled`` and more than one job.

    Parameters
    ----------
    fn : callable
        A module-level function (the workers import it).
    pieces : sequence of tuples
        Its arguments, one tuple per call; the results come back in this order.
    pooled : bool
        Whether the work is large enough to be worth the pool (the caller's rule).
    jobs : int, optional
        Processes; default :func:`fit_jobs`.

    Examples
    --------
    >>> run_pieces(pow, [(2, 3), (3, 2)], pooled=False)
    [8, 9]
    """
    jobs = fit_jobs() if jobs is None else int(jobs)
    if not pooled or jobs < 2 or len(pieces) < 2:
        return [fn(*p) for p in pieces]
    from joblib import Parallel, delayed

    return Parallel(n_jobs=min(jobs, len(pieces)), backend="loky")(delayed(fn)(*p) for p in pieces)


def beside(fn: Callable[[], Any], *, concurrent: bool) -> Future:
    """``fn()`` in a thread of this process while the caller goes on, or now; its Future.

    For work of this process that can overlap a pooled step: with ``concurrent`` and more than
    one job the thread runs it (the caller waits on the pool meanwhile, so the two share the
    cores), else it runs before this returns.  ``result()`` gives its value or raises its error.

    Examples
    --------
    >>> beside(lambda: 6 * 7, concurrent=False).result()
    42
    >>> beside(lambda: 6 * 7, concurrent=True).result()
    42
    """
    if concurrent and fit_jobs() > 1:
        ex = ThreadPoolExecutor(1, thread_name_prefix="ripple-fit")
        fut = ex.submit(fn)
        ex.shutdown(wait=False)  # (the submitted call still runs; no idle thread is left behind)
        return fut
    fut = Future()
    try:
        fut.set_result(fn())
    except BaseException as exc:  # the Future carries it, as the threaded path's does
        fut.set_exception(exc)
    return fut
