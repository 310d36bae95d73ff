"""What runs on a Dask worker: one task = one whole :func:`solver.run.run_point` call.

Units contract: the record carries the solver's units unchanged (see :mod:`solver.result`): forces
in 3 pi R w, approach ``delta`` in c_r^2 / R, ``d`` in eps, contact radius in c_r, dissipated energy
in 3 pi w c_r^2.

The task never raises for a solver problem: an exception or an unconverged solve comes back as a
record with ``status = "failed"``, its ``code`` (:mod:`solver.status`), message and diagnostics, so
the client stores it as a result (Dask's ``retries``/``allowed-failures`` stay reserved for
infrastructure failures such as a dying worker process).

With a time limit (the sweep's ``point_timeout_s``) the solve runs in a forked child of the worker
(:func:`solve_point_isolated`, :mod:`study.isolation`; one child per worker thread, serving point
after point): past the limit the child is killed (and a fresh one forked for the next point) and
the record is failed with code ``timeout`` and the elapsed time; a child that dies (a crash in
compiled code) gives code ``crashed``; the worker itself carries on.  This module lives in the package (not ``__main__``) so workers import it rather
than unpickling a function, and numba's cache is shared.

Compiled once per host: a fresh install has no numba cache, and every worker's first task used to
compile the kernels at the same time (~9 s of one core each here; 27 s each for 4 workers on 2
cores).  :func:`warm_up` runs first in each worker process: the first process on the host to get
the compile lock (a file lock in the temporary directory) solves a tiny smooth-sphere scene, which
compiles every kernel and writes numba's cache; the others wait for it and then load that cache.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import socket
import tempfile
import threading
import time
import traceback
from contextlib import contextmanager
from pathlib import Path

from solver.status import CRASHED, OK, RAISED, TIMEOUT, Flag
from solver.threads import THREAD_ENV, pin_pools
from study import faults

#: Lines of traceback kept with a failed record.
TRACEBACK_LINES = 12
#: The warm-up scene (xi1, xi2, mu, delta_max) and settings: the smooth sphere at mu = 1 on a
#: coarse mesh, 0.02 s once compiled, reaches every kernel signature the sweeps use (checked for
#: smooth, rippled and 2D points: the same three compiled signatures).
WARMUP_SCENE = (0.0, 0.0, 1.0, 1.0)
WARMUP_SETTINGS = {"refine": 0.5}

_WARM: list[float] = []  # seconds this process spent in warm_up, once it has run


def compile_lock_path() -> Path:
    """The host-local lock file that serializes the first compilation of the kernels.

    One per solver installation and numba cache directory (processes that share a cache share the
    lock); in the temporary directory, so it is per host (a file lock on a network file system may
    not work, and each host then compiles once for itself).

    Examples
    --------
    >>> import tempfile
    >>> from study.workers import compile_lock_path
    >>> p = compile_lock_path()
    >>> p.parent == Path(tempfile.gettempdir()), p.name.startswith("ripple-numba-"), p == compile_lock_path()
    (True, True, True)
    """
    import solver

    key = f"{Path(solver.__file__).resolve().parent}|{os.environ.get('NUMBA_CACHE_DIR', '')}"
    digest = hashlib.sha1(key.encode()).hexdigest()[:12]
    return Path(tempfile.gettempdir()) / f"ripple-numba-{digest}.lock"


def _warm_solve() -> None:
    from solver.params import Scene
    from solver.run import run_point
    from solver.settings import Settings

    run_point(Scene(*WARMUP_SCENE), Settings.from_dict(WARMUP_SETTINGS))


@contextmanager
def _compile_turn():
    """Run the body holding the host's compile lock if nobody holds it; else wait until the holder
    lets go (its compilation has then written the cache) and run the body unlocked."""
    try:
        import fcntl

        # read-only suffices for flock, and opens a lock file another user created
        fd = os.open(compile_lock_path(), os.O_RDONLY | os.O_CREAT, 0o666)
    except (ImportError, OSError):  # no POSIX file locks (Windows) or no lock file: unserialized
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:  # another process compiles: wait for it, then load its cache
            fcntl.flock(fd, fcntl.LOCK_SH)
            fcntl.flock(fd, fcntl.LOCK_UN)
        yield
    finally:
        os.close(fd)  # releases the lock, also if the body raised


def warm_up() -> float:
    """Compile, or load from numba's cache, the solver's kernels in this process, once.

    The first process on the host to take the compile lock compiles and so writes the cache; a
    process that finds the lock taken waits until it is released, then loads that cache (its own
    warm-up then takes ~0.4 s).  Without POSIX file locks every process compiles for itself, as
    before.  A warm-up solve that raises is ignored: the task's own solve then compiles, and reports
    the problem if there is one.

    Returns
    -------
    float
        Seconds spent here by this call (0 once this process is warm).

    Examples
    --------
    >>> from study.workers import warm_up
    >>> first = warm_up()  # compiles, or loads the cache, unless this process is warm already
    >>> first >= 0.0, warm_up()  # the second call finds the process warm
    (True, 0.0)
    """
    if _WARM:
        return 0.0
    t0 = time.perf_counter()
    with _compile_turn():
        try:
            _warm_solve()
        except Exception:  # see above: the real solve reports it
            pass
    _WARM.append(time.perf_counter() - t0)
    return _WARM[-1]


def _record_from_result(res, record: dict) -> dict:
    ok = bool(res.converged) and res.status == "ok"
    record.update(
        status="done" if ok else "failed",
        # the failure's code (solver.status); an unconverged "ok" is the solver's not_converged
        code=OK if ok else str(getattr(res, "code", "") or "not_converged"),
        converged=bool(res.converged),
        message=str(res.message or ("" if ok else f"solver status {res.status!r}, not converged")),
        pull_off_force=float(res.pull_off_force),
        dissipated_energy=float(res.dissipated_energy),
        n_iterations=int(res.n_iterations),
        n_steps=int(res.n_steps),
        n_jumps=int(res.n_jumps),
        max_residual=float(res.max_residual),
        model=str(res.model),
        # code and message of each (solver.status), so a store's readers can match codes
        warnings=[Flag.from_any(w).to_dict() for w in res.warnings],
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
    geometry: dict | None = None,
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
    geometry : dict, optional
        ``{"surface", "offset"}`` of a study on straight ripples or with an off-centre sphere
        (:class:`solver.surface.Scene2D`; offset in sqrt(R eps)); None: concentric, centred.

    Returns
    -------
    dict
        ``index``, ``kind``, ``status`` ('done' or 'failed'), ``code`` (``ok``, or the failure's
        code of :mod:`solver.status`: the solver's, or ``raised``), ``message``, ``traceback``, the scalars
        (``pull_off_force``, ``dissipated_energy``, ``n_iterations``, ...), ``curves`` for done runs,
        ``wall_time_s`` (the solver's, else the whole call's), ``task_time_s`` (warm-up included),
        ``warmup_s`` (compiling or loading the kernels, :func:`warm_up`: nonzero only in a worker
        process's first task), ``worker`` (host:pid) and ``finished_at``.

    Examples
    --------
    The smooth sphere at a coarse resolution (~0.1 s once the kernels are compiled), and a scene
    the solver refuses, which comes back as a failed record instead of raising:

    >>> from study.workers import solve_point
    >>> rec = solve_point(0, 0.0, 0.0, 1.0, 1.0, {"refine": 0.5}, "doc")
    >>> rec["status"], rec["code"], rec["converged"], sorted(rec["curves"])
    ('done', 'ok', True, ['approach', 'retraction'])
    >>> bad = solve_point(1, 0.0, 0.0, -1.0, 1.0, {"refine": 0.5}, "doc")
    >>> bad["status"], bad["code"], "mu" in bad["message"]
    ('failed', 'raised', True)
    """
    t0 = time.perf_counter()
    record = _new_record(index, kind, run_id)
    try:
        from solver.params import Scene
        from solver.run import run_point
        from solver.settings import Settings

        pin_pools()
        record["warmup_s"] = warm_up()  # the kernels, compiled once per host (module docstring)
        faults.in_solve(kind, index)  # TEST-ONLY hook, inert unless RIPPLE_TEST_FAULTS is set
        scene = Scene(xi1, xi2, mu, delta_max)
        if geometry is not None:
            scene = scene.to_dict() | {"surface": geometry["surface"],
                                       "offset": tuple(geometry["offset"])}  # fmt: skip
        res = run_point(scene, Settings.from_dict(settings))
        _record_from_result(res, record)
    except Exception as exc:  # a point that raises is a failed result, not a task error
        tb = traceback.format_exc().strip().splitlines()
        record.update(
            status="failed",
            code=RAISED,
            message=f"{type(exc).__name__}: {exc}",
            traceback="\n".join(tb[-TRACEBACK_LINES:]),
        )
    return _finish(record, t0)


def _new_record(index: int, kind: str, run_id: str) -> dict:
    """The fields every record has, before the solve."""
    return {
        "index": int(index),
        "kind": kind,
        "run_id": run_id,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "traceback": "",
        "converged": False,
        "warmup_s": 0.0,
    }


def _finish(record: dict, t0: float) -> dict:
    """Stamp the task's time, the wall time a cost model reads, and the finishing time."""
    from study.store.provenance import now_iso

    record["task_time_s"] = time.perf_counter() - t0
    # the solver's own time where it has one (a cost model wants that), else the whole call's
    wt = record.get("solver_time_s")
    record["wall_time_s"] = wt if wt is not None and wt == wt else record["task_time_s"]
    record["finished_at"] = now_iso()
    return record


_THREAD = threading.local()  # each worker thread's isolated child (study.isolation.Isolated)


def _isolated():
    """This thread's :class:`study.isolation.Isolated` of :func:`solve_point` (forked at its
    first call, after the warm-up: every child starts with the kernels compiled)."""
    if getattr(_THREAD, "isolated", None) is None:
        from study.isolation import Isolated

        _THREAD.isolated = Isolated(solve_point)
    return _THREAD.isolated


def solve_point_isolated(*args, timeout_s: float | None) -> dict:
    """:func:`solve_point` (the same arguments) in a forked child of this process, killed after
    ``timeout_s`` seconds.

    The kernels are compiled (or loaded) here first, so every child starts warm.  Past the limit
    the record is failed with code ``timeout`` (:data:`solver.status.TIMEOUT`) and ``wall_time_s``
    the time it ran; a child that dies without a result is failed with code ``crashed``.  A done
    record is the child's :func:`solve_point` record, unchanged.

    Examples
    --------
    >>> from study.workers import solve_point_isolated
    >>> rec = solve_point_isolated(0, 0.0, 0.0, 1.0, 1.0, {"refine": 0.5}, "doc", timeout_s=120)
    >>> rec["status"], rec["code"]
    ('done', 'ok')
    """
    t0 = time.perf_counter()
    pin_pools()
    warm = warm_up()
    import study.store.provenance  # noqa: F401  (imported once here, not in every child)

    index, run_id = args[0], args[6]
    kind = args[7] if len(args) > 7 else "point"
    out = _isolated()(args, timeout_s=timeout_s)
    if out.kind == "ok":
        # the worker process that ran it, and the whole task's time (the fork included)
        out.value.update(
            warmup_s=warm,
            worker=_new_record(index, kind, run_id)["worker"],
            task_time_s=time.perf_counter() - t0,
        )
        return out.value
    record = _new_record(index, kind, run_id)
    record["warmup_s"] = warm
    if out.kind == "timeout":
        record.update(
            code=TIMEOUT,
            message=f"stopped after {out.elapsed_s:.1f} s: the point ran past point_timeout_s = "
            f"{timeout_s:g} s (its process was killed)",
        )
    elif out.kind == "error":  # an exception outside solve_point's own handling
        record.update(code=RAISED, message=out.value)
    else:
        record.update(code=CRASHED, message=f"the process solving the point {out.value}")
    record.update(status="failed", solver_time_s=out.elapsed_s)
    return _finish(record, t0)


def solve_point_packed(*args, timeout_s: float | None = None) -> bytes:
    """:func:`solve_point` (with ``timeout_s``: :func:`solve_point_isolated`), its record pickled
    into one bytes object for the trip to the client.

    Dask serializes a returned dict value by value (a record: 23-33 frames, ~0.6 ms to pack and
    ~0.8 ms to unpack), in the worker's event loop, which shares the solver's core and GIL; one
    bytes frame costs ~0.04 ms.  Only the sweep's own client unpickles it (:func:`unpack_record`),
    from its own workers, as Dask itself does with task results; nothing pickled is stored.

    Examples
    --------
    >>> from study.workers import solve_point_packed, unpack_record
    >>> payload = solve_point_packed(0, 0.0, 0.0, 1.0, 1.0, {"refine": 0.5}, "doc")
    >>> type(payload).__name__, unpack_record(payload)["status"]
    ('bytes', 'done')
    """
    faults.before_solve(args[7] if len(args) > 7 else "point", args[0])  # TEST-ONLY, inert
    if timeout_s is None:
        rec = solve_point(*args)
    else:
        rec = solve_point_isolated(*args, timeout_s=timeout_s)
    return pickle.dumps(rec, protocol=pickle.HIGHEST_PROTOCOL)


def unpack_record(payload) -> dict:
    """The record of :func:`solve_point_packed` (a dict passes through unchanged).

    Examples
    --------
    >>> import pickle
    >>> from study.workers import unpack_record
    >>> unpack_record(pickle.dumps({"index": 3})), unpack_record({"index": 3})
    ({'index': 3}, {'index': 3})
    """
    return pickle.loads(payload) if isinstance(payload, bytes | bytearray) else payload


def worker_info() -> dict:
    """pid and thread settings of this worker (for tests and benchmarks).

    Examples
    --------
    >>> import os
    >>> from solver.threads import THREAD_ENV
    >>> from study.workers import worker_info
    >>> info = worker_info()
    >>> info["pid"] == os.getpid(), sorted(info["env"]) == sorted(THREAD_ENV)
    (True, True)
    """
    from threadpoolctl import threadpool_info

    return {
        "pid": os.getpid(),
        "env": {k: os.environ.get(k) for k in THREAD_ENV},
        "threadpools": [(p.get("internal_api"), p.get("num_threads")) for p in threadpool_info()],
    }
