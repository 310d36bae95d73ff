"""Run a parameter study on Dask: one task per point, the client the only writer of the store.

Units contract: points are (xi1, xi2, mu) as in :mod:`solver.params`, with ``delta_max`` (c_r^2 / R)
and the stage ``stiffness`` (3 pi R w / (c_r^2 / R)) where the study has them as axes; the stored results keep the
solver's units (forces in 3 pi R w, approach in c_r^2 / R, energies in 3 pi w c_r^2; see
:mod:`study.store`).

How a sweep runs
----------------
* Each task is one whole :func:`solver.run.run_point` call (:func:`study.workers.solve_point`):
  approach and retraction warm-start from step to step, so a curve never splits across tasks.
  The record travels back as one pickled bytes object (:func:`study.workers.solve_point_packed`),
  cheaper for the worker's event loop than Dask's value-by-value packing of a dict.
* Keys are ``bem-<index>-<runid>`` (``smooth-<index>-<runid>`` for the smooth references); a new run
  id per invocation keeps Dask from handing back a stale or erred result of an earlier run.
* The client keeps a sliding window of about 3x the worker threads in flight
  (``as_completed(...).add``), writes the finished records (data first, status last; in batches
  every few seconds so the writer stays cheap) and drops the futures.
* A worker process that dies costs only its task, which the scheduler reruns (``allowed-failures``);
  a solve that raises or does not converge comes back as a failed record and is stored as such.
* Ctrl-C: records already received are written, outstanding tasks cancelled, derived columns updated,
  and the store resumes with the same command (points not done are rerun; ``retry_failed`` also
  reruns failed ones).
* One writer per store: :func:`run_sweep` and :func:`extend_sweep` take the store's writer lease
  (:mod:`study.store.lease`) before they read which points to run, and keep it until the run's
  provenance record is written; a second writer is refused
  (:class:`study.store.lease.LeaseHeld`) or, with ``wait``, waits.  Every write of the store
  (records, appended rows, derived columns, provenance) checks the lease is still held.
* When a sweep finishes or stops (done, Ctrl-C, an error), still under the lease, the store's
  consolidated metadata is written (:func:`study.store.writer.consolidate`), so plain
  ``xarray.open_zarr`` opens it without a warning.
"""

from __future__ import annotations

import json
import os
import sys
import time
import uuid
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from solver.threads import THREAD_ENV
from study.spec import SweepSpec, as_spec
from study.store import lease as _lease
from study.store.provenance import now_iso
from study.store.schema import (
    DONE,
    FAILED,
    PENDING,
    STATUS_NAMES,
    open_group,
    point_axes,
    reference_delta_max,
)
from study.store.writer import StoreWriter, consolidated_on_exit, create_store
from study.workers import solve_point_packed, unpack_record

#: Smooth-reference table size when mu is sampled (log-spaced over the spec's mu range).
N_SMOOTH_TABLE = 10
#: Received records are written at least this often (seconds), or once FLUSH_N are buffered: a
#: zarr write costs ~1-3 ms per array whatever its size, so batches keep the writer at a few ms per
#: point.  Ctrl-C flushes the buffer; only a hard kill of the client loses (at most) these seconds.
FLUSH_S = 5.0
FLUSH_N = 64
#: In-flight tasks per worker thread.
WINDOW_PER_THREAD = 3
#: Dask's housekeeping clocks for a local cluster, slowed down.  Idle, at dask's defaults (event
#: loop health tick every 20 ms, memory monitor every 100 ms, system monitor every 500 ms) a worker
#: process used 2.4 % of a CPU and the client process (scheduler, nannies) 4.4 %; with these, 0.3 %
#: and 0.6 % (measured, /proc CPU times over 10 s).  That CPU is taken from the solves: a worker's
#: event loop shares the solver's core and GIL.  The cost: a blocked event loop is reported after
#: seconds instead of 20 ms, memory limits are checked once a second (a solve's memory is small and
#: steady), the dashboard's system plots update every 2 s.
QUIET_CLOCKS = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.tick.limit": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}


def new_run_id() -> str:
    """Short random id of one sweep invocation (part of every task key)."""
    return uuid.uuid4().hex[:8]


def smooth_table_for(spec: SweepSpec) -> tuple[np.ndarray, str]:
    """The mu values of the smooth-sphere references a spec needs, and the table's kind.

    ``exact`` when mu takes a finite set of values (a grid, or mu given as a list in a sampled spec);
    ``table`` (``N_SMOOTH_TABLE`` log-spaced values over the bounds, interpolated by the rule of
    :mod:`study.smooth_reference`)
    when mu itself is sampled.
    """
    mu, finite = spec.mu_values()
    if finite:
        return np.unique(mu), "exact"
    return np.geomspace(mu[0], mu[1], N_SMOOTH_TABLE), "table"


def start_client(
    workers: int | None = None, scheduler: str | None = None, *, pin_cpus: bool = False
) -> tuple[Any, Any]:
    """A Dask client: connect to ``scheduler`` or start a local process cluster.

    Without ``scheduler``: ``LocalCluster(n_workers=workers or cores, threads_per_worker=1,
    processes=True)`` with OMP/OpenBLAS/MKL/NUMBA threads pinned to 1 in each worker's environment
    (``distributed.nanny.pre-spawn-environ``; dask sets the first three itself but not numba's),
    dask's ``MALLOC_TRIM_THRESHOLD_`` left out, the workers' profiler off and dask's housekeeping
    clocks slowed (:data:`QUIET_CLOCKS`; all three cost solver time, see the comments).
    With ``pin_cpus``: each local worker process is pinned to a CPU of its own and this process
    (client, scheduler, nannies, writer) to the CPUs left over, until :func:`close_client`
    (:mod:`study.affinity`: a solve then keeps its core and cache; Linux only).
    With ``scheduler``: ``Client(scheduler)``, and nothing on that cluster is changed.

    Returns
    -------
    (client, cluster)
        ``cluster`` is None for an external scheduler; close both when done (:func:`close_client`).
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        if pin_cpus:
            raise ValueError(
                "pin_cpus applies to a local cluster only: an external cluster is left as it is "
                "(pin its workers where they start, e.g. with the batch system's CPU binding)"
            )
        return Client(scheduler), None
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers = {workers!r} must be an integer >= 1")
    n = workers or len(os.sched_getaffinity(0))
    pin_plan = None
    if pin_cpus:  # planned (and refused where unsupported) before any process starts
        from study.affinity import available_cpus, plan

        pin_plan = plan(n, available_cpus())
    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}) or {})
    env.update(THREAD_ENV)
    # dask sets MALLOC_TRIM_THRESHOLD_=65536 to hand memory back to the OS; setting it switches
    # off glibc's dynamic mmap threshold, so every solver array > 128 kB is mmap'ed and faulted in
    # afresh: measured 2.6x slower per point (0.37 s -> 0.96 s, sys time 0 -> 0.33 s).  Our tasks
    # return small records, so the memory it would trim is the solver's own reusable arena.
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    # the workers' statistical profiler (a stack sample every 10 ms) feeds only the dashboard;
    # measured ~10-20 % extra worker CPU on this solver's many short numba/LAPACK calls
    cfg = {
        "distributed.nanny.pre-spawn-environ": env,
        "distributed.worker.profile.enabled": False,
        **QUIET_CLOCKS,
    }
    with dask.config.set(cfg):
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # a free port: other clusters may hold 8787
        )
    client = Client(cluster)
    if pin_plan is not None:
        try:
            _pin_local(client, cluster, *pin_plan)
        except BaseException:
            close_client(client, cluster)
            raise
    return client, cluster


def _pin_local(client, cluster, worker_cpus: list[int], client_cpus: list[int]) -> None:
    from study import affinity

    # the plugin pins every worker now and any worker a nanny restarts later
    client.register_plugin(affinity.PinWorkerCPU(worker_cpus))
    cluster._ripple_affinity = affinity.thread_affinities()  # restored by close_client
    affinity.pin_process(None, set(client_cpus))


def close_client(client, cluster) -> None:
    """Close what :func:`start_client` opened (and give this process its CPUs back)."""
    try:
        client.close()
    finally:
        if cluster is not None:
            try:
                cluster.close()
            finally:
                saved = getattr(cluster, "_ripple_affinity", None)
                if saved:
                    from study.affinity import restore

                    restore(saved)


def _check_spec(root, spec: SweepSpec, path) -> None:
    stored = root.attrs.get("spec")
    given = spec.canonical_json()
    a, b = json.loads(stored), json.loads(given)
    # the description is prose, not part of the study: editing it must not block a resume
    a.pop("description", None)
    b.pop("description", None)
    if a == b:
        return
    diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    raise ValueError(
        f"{path} holds a different sweep (sections differ: {diff}); refusing to merge. "
        f"Stored spec: {stored} -- given spec: {given}. Use the stored spec to resume "
        "(see `ripple status`), or a new --store path."
    )


def _task_error_record(task: tuple, run_id: str, exc: BaseException) -> dict:
    kind, index = task[0], task[1]
    return {
        "index": index,
        "kind": kind,
        "run_id": run_id,
        "status": "failed",
        "message": f"task error: {type(exc).__name__}: {exc}",
        "traceback": "",
        "converged": False,
    }


def _execute(
    writer: StoreWriter,
    tasks: list[tuple],
    client,
    run_id: str,
    *,
    progress: bool,
    callback: Callable[[dict], None] | None,
    window: int | None,
    flush_s: float = FLUSH_S,
) -> dict:
    """Submit ``tasks`` ``(kind, index, xi1, xi2, mu, delta_max, stiffness)`` (stiffness None:
    the store's settings) with a sliding window and write results."""
    from distributed import as_completed
    from tqdm.auto import tqdm

    attrs = writer.root.attrs
    settings = dict(attrs["settings"])
    nthreads = sum(client.nthreads().values()) or 1
    window = window or max(2, WINDOW_PER_THREAD * nthreads)
    todo = iter(tasks)
    pending: dict[str, tuple] = {}  # key -> (task, future), only for the tasks in flight
    ac = as_completed()
    counts = {"done": 0, "failed": 0, "smooth_done": 0, "smooth_failed": 0}

    exhausted = [False]
    wave_flushed = [False]

    def submit_next() -> bool:
        task = next(todo, None)
        if task is None:
            exhausted[0] = True
            return False
        kind, index, x1, x2, mu, delta_max, k = task
        key = f"{'bem' if kind == 'point' else 'smooth'}-{index}-{run_id}"
        fut = client.submit(
            solve_point_packed,
            index,
            x1,
            x2,
            mu,
            delta_max,
            settings if k is None else {**settings, "stiffness": k},
            run_id,
            kind,
            key=key,
            pure=False,
            retries=1,  # infrastructure hiccups only: solver failures come back as records
        )
        pending[key] = (task, fut)
        ac.add(fut)
        return True

    buf: dict[str, list] = {"point": [], "smooth": []}
    last = time.monotonic()

    def flush():
        writer.write_smooth(buf["smooth"])
        writer.write_points(buf["point"])
        buf["point"].clear()
        buf["smooth"].clear()

    bar = tqdm(total=len(tasks), unit="pt", desc="sweep", disable=None if progress else True)
    t0 = t_last = time.perf_counter()
    interrupted = False
    try:
        for _ in range(window):
            if not submit_next():
                break
        for fut in ac:
            task, _ = pending.pop(fut.key)
            try:
                rec = unpack_record(fut.result())
            except Exception as exc:
                from distributed.client import FutureCancelledError

                if isinstance(exc, FutureCancelledError):  # not run: stays pending
                    continue
                rec = _task_error_record(task, run_id, exc)
            t_last = time.perf_counter()
            fut.release()
            del fut  # drop the reference so the result leaves the worker's memory
            kind = rec["kind"]
            buf[kind].append(rec)
            ok = rec["status"] == "done"
            counts[("smooth_" if kind == "smooth" else "") + ("done" if ok else "failed")] += 1
            submit_next()
            now = time.monotonic()
            # When the last wave starts (nothing left to submit, a task per worker thread or
            # fewer in flight), write what is buffered: the write then overlaps the last tasks
            # instead of following them; each batch has a fixed cost (~45 ms), so only once.
            last_wave = exhausted[0] and len(pending) <= nthreads and not wave_flushed[0]
            if now - last >= flush_s or len(buf[kind]) >= FLUSH_N or not pending or last_wave:
                wave_flushed[0] = wave_flushed[0] or last_wave
                flush()
                last = now
            bar.set_postfix(
                done=counts["done"] + counts["smooth_done"],
                failed=counts["failed"] + counts["smooth_failed"],
                refresh=False,
            )
            bar.update(1)
            if callback is not None:
                callback(rec)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        try:
            flush()  # what was received is complete: keep it
        finally:
            bar.close()
            if pending:
                try:
                    client.cancel([f for _, f in pending.values()])
                except Exception:  # the cluster may already be gone; the store is what matters
                    pass
                pending.clear()
            counts["wall_time_s"] = time.perf_counter() - t0
            # first submission to the last result received: the task loop without the final write
            counts["last_result_s"] = t_last - t0
            counts["interrupted"] = interrupted
    return counts


def _zero_counts() -> dict:
    return {"done": 0, "failed": 0, "smooth_done": 0, "smooth_failed": 0, "wall_time_s": 0.0}


def _summary(path, run: dict, counts: dict) -> dict:
    root = open_group(path)
    status = root["status"][:]
    sstatus = root["smooth_status"][:]
    n_run = counts["done"] + counts["failed"]
    wall = counts["wall_time_s"]
    return {
        "store": str(path),
        "run_id": run["run_id"],
        "n_points": int(status.size),
        "counts": {name: int(np.sum(status == c)) for c, name in STATUS_NAMES.items()},
        "smooth_counts": {name: int(np.sum(sstatus == c)) for c, name in STATUS_NAMES.items()},
        "run_points": n_run,
        "run_done": counts["done"],
        "run_failed": counts["failed"],
        "run_smooth": counts["smooth_done"] + counts["smooth_failed"],
        "wall_time_s": wall,
        "points_per_min": 60.0 * (n_run + counts["smooth_done"] + counts["smooth_failed"]) / wall
        if wall > 0
        else float("nan"),
        "workers": run.get("workers"),
        "interrupted": counts.get("interrupted", False),
    }


def task_list(writer: StoreWriter, select_points, select_smooth) -> list[tuple]:
    """The tasks ``(kind, index, xi1, xi2, mu, delta_max, stiffness)`` of the selected rows of a
    store, smooth references first (cheap, and every point's ratio needs one).

    ``delta_max`` is the point's where it is an axis, else the store's; ``stiffness`` the point's
    where it is an axis, else None (the store's settings).  The smooth references run at
    :func:`study.store.schema.reference_delta_max` and the store's settings (with a stiffness
    axis: displacement control; a smooth sphere's F_c does not depend on either: measured at
    mu = 1, delta_max 0.5 and 2 agree to 8e-6, K = inf and 0 to 2e-4 relative).
    """
    pts = writer.points()
    axes = writer.axes
    ref_dm = reference_delta_max(writer.root)
    smu = writer.smooth_table()["mu"]
    tasks = [("smooth", int(j), 0.0, 0.0, float(smu[j]), ref_dm, None) for j in select_smooth]
    jd = axes.index("delta_max") if "delta_max" in axes else None
    jk = axes.index("stiffness") if "stiffness" in axes else None
    for i in select_points:
        row = pts[i]
        dm = ref_dm if jd is None else float(row[jd])
        k = None if jk is None else float(row[jk])
        tasks.append(("point", int(i), *map(float, row[:3]), dm, k))
    return tasks


def _run_tasks(
    path,
    select_points: np.ndarray,
    select_smooth: np.ndarray,
    *,
    workers,
    scheduler,
    client,
    progress,
    callback,
    window,
    mode: str,
    run_id: str,
    lease: _lease.Lease,
    pin_cpus: bool = False,
) -> dict:
    lease.set_run(run_id, mode)  # ripple status names the run writing now (refine: each batch)
    writer = StoreWriter(path, lease=lease)
    tasks = task_list(writer, select_points, select_smooth)
    owned = None
    if not tasks:  # nothing to do: no cluster to start
        return _summary(path, {"run_id": run_id, "workers": 0}, _zero_counts())
    if client is None:
        client, cluster = start_client(workers, scheduler, pin_cpus=pin_cpus)
        owned = (client, cluster)
    run = {
        "run_id": run_id,
        "mode": mode,
        "started": now_iso(),
        "scheduler": scheduler or ("external client" if owned is None else "LocalCluster"),
        "workers": len(client.nthreads()),
        "pin_cpus": bool(pin_cpus and owned is not None),
        "n_tasks": len(tasks),
        "settings": writer.root.attrs["settings"],
    }
    counts = _zero_counts()
    # the run is on record from its start: one that is killed (no finally runs) stays known by
    # its run id, with ``finished`` null, instead of leaving points whose run nobody knows
    writer.add_run({**run, "finished": None})
    try:
        counts = _execute(
            writer, tasks, client, run_id, progress=progress, callback=callback, window=window
        )
    finally:
        try:
            writer.update_derived()
            run.update(
                finished=now_iso(),
                done=counts["done"],
                failed=counts["failed"],
                smooth_done=counts["smooth_done"],
                smooth_failed=counts["smooth_failed"],
                interrupted=bool(counts.get("interrupted", True)),
                wall_time_s=counts["wall_time_s"],
            )
            writer.add_run(run)
        finally:
            if owned is not None:
                close_client(*owned)
    return _summary(path, run, counts)


def create_store_for(spec: SweepSpec, path: str | Path):
    """A new store for ``spec`` at ``path``, every point and smooth reference pending."""
    smu, kind = smooth_table_for(spec)
    return create_store(
        path,
        spec_json=spec.canonical_json(),
        settings=spec.settings().to_dict(),
        points=spec.points(),
        smooth_mu=smu,
        smooth_kind=kind,
        grid_axes=spec.grid_axes() if spec.is_grid else None,
        grid_index=spec.grid_index() if spec.is_grid else None,
        delta_max=spec.delta_max,
        axes=spec.point_axes,
        smooth_delta_max=_reference_delta_max(spec),
    )


def _reference_delta_max(spec: SweepSpec) -> float:
    """The smooth references' deepest approach: the study's, or its axis' smallest value."""
    if "delta_max" not in spec.axes:
        return float(spec.delta_max)
    ax = spec.axes["delta_max"]
    return float(ax.min if ax.is_sampled else np.min(ax.grid_values()))


def run_sweep(
    spec: SweepSpec | dict | str | Path,
    store_path: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    retry_failed: bool = False,
    progress: bool = True,
    callback: Callable[[dict], None] | None = None,
    window: int | None = None,
    pin_cpus: bool = False,
    wait: bool | float = False,
    log: Callable[[str], None] | None = None,
) -> dict:
    """Run (or resume) a sweep into a Zarr store.

    Parameters
    ----------
    spec : SweepSpec, dict, path or preset name
        The study (see :mod:`study.spec`).
    store_path : str or Path
        The store; created if missing.  An existing store must hold the same spec (canonical JSON),
        and then only its points not yet done run (pending; with ``retry_failed`` also failed).
    workers : int, optional
        Local worker processes (default: the cores available).  Ignored with ``scheduler``/``client``.
    scheduler : str, optional
        Address of a running Dask scheduler to use instead of a local cluster.
    client : distributed.Client, optional
        An existing client to reuse (left open).
    retry_failed : bool
        Also rerun points (and smooth references) stored as failed.
    progress : bool
        Show a tqdm bar (only on a terminal).
    callback : callable, optional
        Called with each task record after it is received (e.g. to stop a sweep from a test).
    window : int, optional
        Tasks in flight (default 3x the worker threads).
    pin_cpus : bool
        Pin the local cluster's workers to a CPU each and the client to the rest (see
        :func:`start_client`); only when this call starts the cluster.
    wait : bool or float
        If another process holds the store's writer lease (:mod:`study.store.lease`): False
        refuses at once, True waits until it is released or stale, a number waits that many
        seconds at most.
    log : callable, optional
        Receives the lease's notices (taking over a stale lease, waiting); default: stderr.

    Returns
    -------
    dict
        Counts in the store by status, this run's done/failed counts, wall time, points per minute,
        run id.

    Raises
    ------
    ValueError
        Invalid spec, or a store holding a different spec.
    study.store.lease.LeaseHeld
        Another live process writes the store (at once, or after ``wait`` seconds).
    KeyboardInterrupt
        After the store has been left consistent.
    """
    spec = as_spec(spec)
    path = Path(store_path)
    settings = spec.settings().to_dict()
    mode = "retry-failed" if retry_failed else "sweep"
    run_id = new_run_id()
    # the lease before anything is read: the points to run are chosen by its holder alone, so two
    # sweeps never compute the same point, and creating a new store is exclusive too
    with (
        _lease.held(path, run_id=run_id, command=mode, wait=wait, log=log or _stderr) as lease,
        consolidated_on_exit(path, lease),
    ):
        if path.exists():
            root = open_group(path, mode="r")
            _check_spec(root, spec, path)
            if dict(root.attrs.get("settings", {})) != settings:
                warnings.warn(
                    f"{path}: the solver settings resolved now differ from the store's; resumed "
                    "points run with the store's settings",
                    stacklevel=2,
                )
        else:
            create_store_for(spec, path)
        root = open_group(path, mode="r")
        want = [PENDING, FAILED] if retry_failed else [PENDING]
        sel = np.flatnonzero(np.isin(root["status"][:], want))
        ssel = np.flatnonzero(np.isin(root["smooth_status"][:], want))
        return _run_tasks(
            path,
            sel,
            ssel,
            workers=workers,
            scheduler=scheduler,
            client=client,
            progress=progress,
            callback=callback,
            window=window,
            mode=mode,
            run_id=run_id,
            lease=lease,
            pin_cpus=pin_cpus,
        )


def _stderr(msg: str) -> None:
    """Default sink of the lease's notices: one line on stderr."""
    sys.stderr.write(f"ripple: {msg}\n")
    sys.stderr.flush()


def _smooth_needed(table_mu: np.ndarray, kind: str, new_mu: np.ndarray) -> np.ndarray:
    """New smooth-reference mu for appended points: exact mu unless a 'table' (>= 4 entries)
    already brackets it."""
    new_mu = np.unique(new_mu)
    have = np.asarray(table_mu, float)
    covered = np.array([np.any(np.isclose(have, m, rtol=1e-12, atol=0.0)) for m in new_mu], bool)
    if kind == "table" and have.size >= 4:
        covered |= (new_mu >= have.min()) & (new_mu <= have.max())
    return new_mu[~covered]


def extend_sweep(
    store_path: str | Path,
    points: np.ndarray,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    progress: bool = False,
    callback: Callable[[dict], None] | None = None,
    pin_cpus: bool = False,
    wait: bool | float = False,
    log: Callable[[str], None] | None = None,
) -> dict:
    """Append off-grid points to an existing store and run them (plus any new smooth references).

    Parameters
    ----------
    store_path : str or Path
        An existing study store.
    points : ndarray, shape (n, len(point_axes))
        The new points' coordinates, the store's ``point_axes`` (xi1, xi2, mu, then delta_max
        and/or stiffness where the study has them as axes), validated like a
        :class:`solver.params.Scene` (and a stiffness in [0, inf]).  Points already in the store
        are not appended again.
    workers, scheduler, client, progress, callback, pin_cpus, wait, log
        As for :func:`run_sweep` (the points are appended under the store's writer lease).

    Returns
    -------
    dict
        The :func:`run_sweep` summary plus ``indices`` (store row of every input point, in input
        order) and ``n_appended``.  Also reruns points that were still pending.

    Raises
    ------
    ValueError
        ``points`` of the wrong shape or outside the scene's domain (nothing is written).
    study.store.lease.LeaseHeld
        Another live process writes the store.
    """
    from solver.params import Scene
    from study.spec import check_stiffness

    path = Path(store_path)
    root = open_group(path, mode="r")
    axes = point_axes(root)
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != len(axes):
        raise ValueError(
            f"points has shape {pts.shape}; expected (n, {len(axes)}) columns {', '.join(axes)}"
        )
    jd = axes.index("delta_max") if "delta_max" in axes else None
    jk = axes.index("stiffness") if "stiffness" in axes else None
    for i, row in enumerate(pts):
        where = ", ".join(f"{a}={v:g}" for a, v in zip(axes, row, strict=True))
        try:
            Scene(*row[:3], reference_delta_max(root) if jd is None else row[jd])
            if jk is not None:
                check_stiffness("stiffness", row[jk])
        except ValueError as exc:
            raise ValueError(f"points[{i}] ({where}): {exc}") from None
    run_id = new_run_id()
    with (
        _lease.held(path, run_id=run_id, command="extend", wait=wait, log=log or _stderr) as lease,
        consolidated_on_exit(path, lease),
    ):
        writer = StoreWriter(path, lease=lease)
        have = writer.points()
        lookup = {tuple(p): i for i, p in enumerate(have.tolist())}
        indices = np.full(len(pts), -1, dtype=np.int64)
        new_rows: list[list[float]] = []
        new_pos: dict[tuple, int] = {}
        for k, p in enumerate(pts.tolist()):
            t = tuple(p)
            if t in lookup:
                indices[k] = lookup[t]
            elif t in new_pos:
                indices[k] = -2 - new_pos[t]
            else:
                new_pos[t] = len(new_rows)
                indices[k] = -2 - new_pos[t]
                new_rows.append(p)
        if new_rows:
            rows = writer.append_points(np.array(new_rows))
            neg = indices <= -2
            indices[neg] = rows[-2 - indices[neg]]
            smu = _smooth_needed(
                writer.smooth_table()["mu"],
                root.attrs.get("smooth_kind", "exact"),
                np.array(new_rows)[:, 2],
            )  # (per mu only: see task_list)
            if smu.size:
                writer.append_smooth(smu)
        root = open_group(path, mode="r")
        sel = np.flatnonzero(root["status"][:] == PENDING)
        ssel = np.flatnonzero(root["smooth_status"][:] == PENDING)
        out = _run_tasks(
            path,
            sel,
            ssel,
            workers=workers,
            scheduler=scheduler,
            client=client,
            progress=progress,
            callback=callback,
            window=None,
            mode="extend",
            run_id=run_id,
            lease=lease,
            pin_cpus=pin_cpus,
        )
    out["indices"] = indices
    out["n_appended"] = len(new_rows)
    return out


def format_summary(s: dict) -> str:
    """Human-readable lines of a sweep summary (for the CLI)."""
    c = s["counts"]
    lines = [
        f"store {s['store']} (run {s['run_id']}, {s['workers']} workers)",
        f"  this run: {s['run_done']} done, {s['run_failed']} failed, {s['run_smooth']} smooth "
        f"references in {s['wall_time_s']:.1f} s ({s['points_per_min']:.1f} tasks/min)",
        f"  store: {s['n_points']} points: {c['done']} done, {c['failed']} failed, "
        f"{c['pending']} pending; smooth references {s['smooth_counts']}",
    ]
    if s.get("interrupted"):
        lines.append("  interrupted: rerun the same command to resume")
    if c["failed"]:
        lines.append("  failed points: see `ripple status` (rerun with --retry-failed)")
    return "\n".join(lines)


__all__ = [
    "DONE",
    "FAILED",
    "PENDING",
    "extend_sweep",
    "format_summary",
    "run_sweep",
    "smooth_table_for",
    "start_client",
]
