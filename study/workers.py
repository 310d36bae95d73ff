"""What runs on a Dask worker: one task = one whole :func:`solver.run.run_point` call.

Units contract: the record carries the solver's units unchanged (see :mod:`solver.result`): forces
in 3 pi R w, approach ``delta`` in c_r^2 / R, ``d`` in eps, contact radius in c_r, dissipated energy
in 3 pi w c_r^2.

The task never raises for a solver problem: an exception or an unconverged solve comes back as a
record with ``status = "failed"``, its message and diagnostics, so the client stores it as a result
(Dask's ``retries``/``allowed-failures`` stay reserved for infrastructure failures such as a dying
worker process).  This module lives in the package (not ``__main__``) so workers import it rather
than unpickling a function, and numba's cache is shared.
"""

from __future__ import annotations

import os
import pickle
import socket
import time
import traceback

#: Thread-count variables pinned to 1 per worker (one single-threaded task per core).
THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}
#: Lines of traceback kept with a failed record.
TRACEBACK_LINES = 12


_PINNED: list = []  # the process-wide threadpool limit, once set (kept referenced on purpose)


def _pin_threads_once() -> None:
    """Pin the BLAS/OpenMP pools (threadpoolctl) and numba to one thread in this process, once.

    The limit persists for the process (a worker runs one single-threaded task at a time); doing it
    per task cost ~3.5 ms a call (threadpoolctl walks the loaded libraries), a few per cent of a
    short solve.  Called after the solver's imports, so every pool it loads is covered.
    """
    if _PINNED:
        return
    from threadpoolctl import threadpool_limits

    _PINNED.append(threadpool_limits(limits=1))
    try:
        import sys

        if "numba" in sys.modules:
            import numba

            numba.set_num_threads(1)
    except Exception:  # numba without a threading layer: nothing to pin
        pass


def _record_from_result(res, record: dict) -> dict:
    ok = bool(res.converged) and res.status == "ok"
    record.update(
        status="done" if ok else "failed",
        converged=bool(res.converged),
        message=str(res.message or ("" if ok else f"solver status {res.status!r}, not converged")),
        pull_off_force=float(res.pull_off_force),
        dissipated_energy=float(res.dissipated_energy),
        n_iterations=int(res.n_iterations),
        n_steps=int(res.n_steps),
        n_jumps=int(res.n_jumps),
        max_residual=float(res.max_residual),
        model=str(res.model),
        warnings=list(res.warnings),
        resolution=res.summary()["resolution"],
        solver_time_s=float(res.wall_time_s),
    )
    if ok:
        # only converged runs carry curves: unconverged numbers are never stored as valid
        record["curves"] = {
            br: {
                f: getattr(getattr(res, br), f)
                for f in ("d", "delta", "force", "contact_radius", "contact_fraction")
            }
            for br in ("approach", "retraction")
        }
    return record


def solve_point(
    index: int,
    xi1: float,
    xi2: float,
    mu: float,
    delta_max: float,
    settings: dict,
    run_id: str,
    kind: str = "point",
) -> dict:
    """Run one scene and return a JSON-friendly record (never raises for solver problems).

    Parameters
    ----------
    index : int
        Row of the point (``kind="point"``) or of the smooth table (``kind="smooth"``).
    xi1, xi2, mu, delta_max : float
        The scene (see :class:`solver.params.Scene`).
    settings : dict
        ``Settings.to_dict()``.
    run_id : str
        The sweep run that submitted the task (kept with the record).
    kind : {"point", "smooth"}

    Returns
    -------
    dict
        ``index``, ``kind``, ``status`` ('done' or 'failed'), ``message``, ``traceback``, the scalars
        (``pull_off_force``, ``dissipated_energy``, ``n_iterations``, ...), ``curves`` for done runs,
        ``wall_time_s`` (the solver's, else the whole call's), ``task_time_s``, ``worker`` (host:pid) and ``finished_at``.
    """
    from study.store import now_iso

    t0 = time.perf_counter()
    record: dict = {
        "index": int(index),
        "kind": kind,
        "run_id": run_id,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "traceback": "",
        "converged": False,
    }
    try:
        from solver.params import Scene
        from solver.run import run_point
        from solver.settings import Settings

        _pin_threads_once()
        res = run_point(Scene(xi1, xi2, mu, delta_max), Settings.from_dict(settings))
        _record_from_result(res, record)
    except Exception as exc:  # a point that raises is a failed result, not a task error
        tb = traceback.format_exc().strip().splitlines()
        record.update(
            status="failed",
            message=f"{type(exc).__name__}: {exc}",
            traceback="\n".join(tb[-TRACEBACK_LINES:]),
        )
    record["task_time_s"] = time.perf_counter() - t0
    # the solver's own time where it has one (a cost model wants that), else the whole call's
    wt = record.get("solver_time_s")
    record["wall_time_s"] = wt if wt is not None and wt == wt else record["task_time_s"]
    record["finished_at"] = now_iso()
    return record


def solve_point_packed(*args, **kwargs) -> bytes:
    """:func:`solve_point`, its record pickled into one bytes object for the trip to the client.

    Dask serializes a returned dict value by value (a record: 23-33 frames, ~0.6 ms to pack and
    ~0.8 ms to unpack), in the worker's event loop, which shares the solver's core and GIL; one
    bytes frame costs ~0.04 ms.  Only the sweep's own client unpickles it (:func:`unpack_record`),
    from its own workers, as Dask itself does with task results; nothing pickled is stored.
    """
    return pickle.dumps(solve_point(*args, **kwargs), protocol=pickle.HIGHEST_PROTOCOL)


def unpack_record(payload) -> dict:
    """The record of :func:`solve_point_packed` (a dict passes through unchanged)."""
    return pickle.loads(payload) if isinstance(payload, bytes | bytearray) else payload


def worker_info() -> dict:
    """pid and thread settings of this worker (for tests and benchmarks)."""
    from threadpoolctl import threadpool_info

    return {
        "pid": os.getpid(),
        "env": {k: os.environ.get(k) for k in THREAD_ENV},
        "threadpools": [(p.get("internal_api"), p.get("num_threads")) for p in threadpool_info()],
    }
