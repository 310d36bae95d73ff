"""The sweep's task loop: a sliding window of Dask tasks, each record written as it arrives.

Units contract: times in seconds; records carry the solver's units unchanged (see
:mod:`study.store`).

* About 3x the worker threads are in flight (``as_completed(...).add``); finished records are
  written in batches (every :data:`FLUSH_S` seconds, :data:`FLUSH_N` records, when nothing is left
  in flight, and once as the last wave starts), data first and status last
  (:class:`study.store.writer.StoreWriter`); each future is released once received.
* A point past ``point_timeout_s`` comes back as a failed record (code ``timeout``): the worker
  killed the process solving it (:func:`study.workers.solve_point_isolated`).
* A point whose worker process is lost (``KilledWorker``) is resubmitted under a new key until it
  has lost ``max_worker_losses`` workers; then it is stored as failed with code ``worker_lost``.
  The rest of the sweep goes on either way.  A broken transfer of a result (a comm error) is
  charged the same way while the scheduler still answers (:data:`SCHEDULER_PROBE_S`): it is the
  cluster's failure, never the point's, and is never stored as a task error.
* A full disk (ENOSPC) or a lost scheduler stops the loop with :class:`SweepStopped`: what was
  written stays written (a batch cut short by ENOSPC never reached its ``status`` write, so its
  points stay pending), nothing more is submitted, and the same command resumes.
* A sweep never waits forever: with tasks in flight, none of them on a worker and no record
  received for ``stall_s`` seconds (:data:`STALL_S`; no worker left, or tasks the scheduler never
  hands out), it stops the same way with code ``no_progress``.  A point that runs long on a live
  worker is progress (``point_timeout_s`` is the limit for that).
* The progress line (tqdm, on a terminal) shows the store's tasks settled out of all of them, the
  rate and the time left: a resume starts at what is already stored, its rate and time left are
  its own; a resume with nothing left starts no cluster.
"""

from __future__ import annotations

import errno
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from solver.status import DISK_FULL, NO_PROGRESS, SCHEDULER_LOST, TASK_ERROR, WORKER_LOST
from study.spec import MAX_WORKER_LOSSES
from study.sweep.tasks import failed_record, task_key
from study.workers import solve_point_packed, unpack_record

#: Received records are written at least this often (seconds), or once FLUSH_N are buffered: a
#: zarr write costs ~1-3 ms per array whatever its size, so batches keep the writer at a few ms per
#: point.  Ctrl-C flushes the buffer; only a hard kill of the client loses (at most) these seconds.
FLUSH_S = 5.0
FLUSH_N = 64
#: In-flight tasks per worker thread.
WINDOW_PER_THREAD = 3
#: Seconds with tasks in flight, none of them on a worker and no record received, after which the
#: sweep stops (code ``no_progress``; the same command resumes).  A local worker the
#: nanny restarts is back in ~2-20 s (a loaded 2-core box); an external cluster whose workers are
#: all gone would otherwise be waited for without end.
STALL_S = 600.0
#: How often a waiting loop asks the scheduler where its tasks are (``Client.processing``).
STALL_POLL_S = 5.0
#: errno values that mean the store's file system has no room left.
_NO_SPACE = (errno.ENOSPC, errno.EDQUOT)


@dataclass(frozen=True)
class RunOptions:
    """How the tasks of one run are run (``[run]``'s execution keys, :data:`study.spec.EXECUTION_KEYS`).

    ``point_timeout_s``: each task's time limit (None: none; then tasks run in the worker
    process itself).  ``max_worker_losses``: lost workers after which a point is stored as failed.
    ``stall_s``: seconds without progress after which the sweep stops (None: :data:`STALL_S`).

    Examples
    --------
    >>> from study.spec import MAX_WORKER_LOSSES
    >>> from study.sweep.loop import RunOptions
    >>> print(RunOptions(point_timeout_s=60.0, max_worker_losses=2))
    RunOptions(point_timeout_s=60.0, max_worker_losses=2, stall_s=None)
    >>> RunOptions().max_worker_losses == MAX_WORKER_LOSSES, RunOptions().point_timeout_s
    (True, None)
    """

    point_timeout_s: float | None = None
    max_worker_losses: int = MAX_WORKER_LOSSES
    stall_s: float | None = None


#: A run with no time limit per point and Dask's default count of lost workers.
DEFAULT_OPTIONS = RunOptions()


class SweepStopped(Exception):
    """The sweep stopped before its last task for a reason outside the points: ``code`` is
    :data:`solver.status.DISK_FULL`, :data:`solver.status.SCHEDULER_LOST` or
    :data:`solver.status.NO_PROGRESS`, the message says
    what happened; :func:`study.sweep.run.run_sweep` adds how many points are stored.

    Examples
    --------
    >>> from solver.status import DISK_FULL
    >>> from study.sweep.loop import SweepStopped
    >>> stop = SweepStopped(DISK_FULL, "no space left on the store's disk")
    >>> stop.summary = {"n_points": 4, "counts": {"done": 2, "failed": 1, "pending": 1}}
    >>> stop.code, str(stop)
    ('disk_full', "no space left on the store's disk; 3 of 4 points safely stored (2 done, 1 failed), 1 pending: rerun the same command to resume")
    """

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code
        self.summary: dict | None = None  # the store's counts after the stop (run_sweep)

    def __str__(self) -> str:
        base = self.args[0]
        s = self.summary
        if not s:
            return base
        c = s["counts"]
        stored = c["done"] + c["failed"]
        return (
            f"{base}; {stored} of {s['n_points']} points safely stored ({c['done']} done, "
            f"{c['failed']} failed), {c['pending']} pending: rerun the same command to resume"
        )


def disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` is the file system saying it has no room (ENOSPC, or a quota: EDQUOT).

    Examples
    --------
    >>> import errno
    >>> from study.sweep.loop import disk_full
    >>> disk_full(OSError(errno.ENOSPC, "No space left on device")), disk_full(OSError(errno.EACCES, "denied"))
    (True, False)
    """
    return isinstance(exc, OSError) and exc.errno in _NO_SPACE


#: Seconds a comm error's probe waits for the scheduler to answer before the sweep calls it lost.
#: The client notices a dead scheduler only when its own connection breaks: a result's transfer
#: through the scheduler can fail first (``CommClosedError`` from ``ConnectionPool.gather``, the
#: client still "running"); that point was then stored as a task error (CI, 3fb5f21).
SCHEDULER_PROBE_S = 5.0


def _comm_error(exc: BaseException) -> bool:
    """Whether ``exc`` is a broken connection (Dask's ``CommClosedError``, or an ``OSError``:
    refused, reset, timed out), not a task's own error (those come back as records)."""
    from distributed.comm.core import CommClosedError

    return isinstance(exc, (CommClosedError, OSError))


def _scheduler_answers(client, timeout_s: float = SCHEDULER_PROBE_S) -> bool:
    try:
        client.sync(client.scheduler.identity, callback_timeout=timeout_s)
    except Exception:
        return False
    return True


def _scheduler_gone(client, exc: BaseException) -> bool:
    """Whether ``exc`` (raised by a future's result) means the scheduler is gone: the client
    says so, or the error is a comm error and the scheduler does not answer a probe."""
    if client.status != "running" or "scheduler-connection-lost" in str(exc):
        return True
    return _comm_error(exc) and not _scheduler_answers(client)


def _lost(counts: dict, detail: str) -> SweepStopped:
    counts["stopped"] = SCHEDULER_LOST
    return SweepStopped(SCHEDULER_LOST, f"lost the Dask scheduler ({detail})")


class _Stall:
    """The loop's watchdog: whether the tasks in flight have made progress within ``limit_s``.

    Progress is a record received (:meth:`progress`) or, at a look every ``poll_s`` seconds, one
    of the tasks in flight assigned to a worker (``Client.processing``: running, or about to).
    """

    def __init__(self, client, limit_s: float, poll_s: float | None = None):
        self.client, self.limit_s = client, float(limit_s)
        self.poll_s = float(STALL_POLL_S if poll_s is None else poll_s)
        self.since = self.next_look = 0.0
        self.progress()

    def progress(self) -> None:
        now = time.monotonic()
        self.since, self.next_look = now, now + min(self.poll_s, self.limit_s)

    def look(self, in_flight) -> SweepStopped | None:
        """None, or the stop to raise: nothing in flight has run for ``limit_s`` seconds."""
        now = time.monotonic()
        if now < self.next_look:
            return None
        self.next_look = now + min(self.poll_s, self.limit_s)
        try:
            where = self.client.processing()  # {worker address: [keys]}
        except Exception:  # the scheduler's own trouble is the loop's to report
            return None
        if any(k in in_flight for keys in where.values() for k in keys):
            self.since = now
            return None
        if now - self.since < self.limit_s:
            return None
        return SweepStopped(
            NO_PROGRESS,
            f"no progress for {now - self.since:.0f} s: {len(in_flight)} tasks in flight, none "
            f"of them on a worker ({len(where)} workers connected); is the cluster running?",
        )


def _arrivals(ac, stall: _Stall, in_flight):
    """The futures of ``ac`` as they finish; raises the stall's :class:`SweepStopped` if none
    finishes and nothing in flight runs for its limit."""
    while not ac.is_empty():
        if ac.has_ready():
            stall.progress()
            yield next(ac)
            continue
        with ac.thread_condition:  # what ``next(ac)`` waits on, 0.1 s at a time
            ac.thread_condition.wait(timeout=0.1)
        stop = stall.look(in_flight) if not ac.has_ready() else None
        if stop is not None:
            raise stop


def _progress_bar(writer, n_tasks: int, *, enabled: bool, file=None):
    """The sweep's progress line (tqdm, on stderr, only on a terminal): the store's tasks (points
    and smooth references) settled out of all, the rate and the time left, counted from what this
    run has left (``n_tasks``), so a resume starts at what is already stored, and the rate and time
    left are this run's."""
    from tqdm.auto import tqdm

    total = writer.root["status"].shape[0] + writer.root["smooth_status"].shape[0]
    return tqdm(
        total=total,
        initial=total - n_tasks,
        unit="task",
        desc="sweep",
        file=file,
        disable=None if enabled else True,
    )


def zero_counts() -> dict:
    """The counts of a run before its first record.

    Examples
    --------
    >>> from study.sweep.loop import zero_counts
    >>> zero_counts()["done"], zero_counts() is not zero_counts()  # a fresh dict each call
    (0, True)
    """
    return {
        "done": 0,
        "failed": 0,
        "smooth_done": 0,
        "smooth_failed": 0,
        "resubmitted": 0,
        "wall_time_s": 0.0,
    }


def execute(
    writer,
    tasks: list[tuple],
    client,
    run_id: str,
    *,
    progress: bool,
    callback: Callable[[dict], None] | None,
    window: int | None,
    options: RunOptions = DEFAULT_OPTIONS,
    losses_per_error: int = 1,
    counts: dict | None = None,
    flush_s: float = FLUSH_S,
) -> dict:
    """Submit ``tasks`` (:func:`study.sweep.tasks.task_list`) with a sliding window and write
    their records.

    Parameters
    ----------
    writer : study.store.writer.StoreWriter
    tasks : list of tuple
    client : distributed.Client
    run_id : str
    progress, callback, window
        As for :func:`study.sweep.run.run_sweep`.
    options : RunOptions
    losses_per_error : int
        Lost workers one ``KilledWorker`` stands for (:func:`study.sweep.client.losses_per_error`).
    counts : dict, optional
        Filled in as records arrive (so a caller sees them also when this raises).

    Returns
    -------
    dict
        ``counts``: done / failed per kind, ``resubmitted`` (tasks rerun after a lost worker),
        ``wall_time_s``, ``last_result_s``, ``interrupted``, ``stopped`` (None or the code).

    Raises
    ------
    SweepStopped
        The disk is full or the scheduler is gone (after writing what could be written).
    KeyboardInterrupt

    Notes
    -----
    No example: it needs a Dask client and workers; see ``tests/test_sweep.py``.
        After writing what was received.
    """
    from distributed import as_completed
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    settings = dict(writer.root.attrs["settings"])
    nthreads = sum(client.nthreads().values()) or 1
    window = window or max(2, WINDOW_PER_THREAD * nthreads)
    todo = iter(tasks)
    again: deque[tuple[tuple, int]] = deque()  # (task, attempt) resubmitted after a lost worker
    losses: dict[tuple[str, int], int] = {}
    pending: dict[str, tuple[tuple, int, object]] = {}  # key -> (task, attempt, future) in flight
    ac = as_completed()
    counts = zero_counts() if counts is None else counts
    counts.update(zero_counts(), stopped=None, interrupted=False)
    extra = {} if options.point_timeout_s is None else {"timeout_s": options.point_timeout_s}
    exhausted = [False]
    wave_flushed = [False]

    def submit_next() -> bool:
        if again:
            task, attempt = again.popleft()
        else:
            task, attempt = next(todo, None), 0
            if task is None:
                exhausted[0] = True
                return False
        kind, index, x1, x2, mu, delta_max, k, geometry = task
        key = task_key(task, run_id, attempt)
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
            geometry,
            key=key,
            pure=False,
            retries=1,  # infrastructure hiccups only: solver failures come back as records
            **extra,
        )
        pending[key] = (task, attempt, fut)
        ac.add(fut)
        return True

    buf: dict[str, list] = {"point": [], "smooth": []}
    last = time.monotonic()
    no_room = [False]

    def flush():
        if no_room[0]:  # the disk was full: nothing more is written by this run
            return
        try:
            writer.write_smooth(buf["smooth"])
            writer.write_points(buf["point"])
        except OSError as exc:
            if not disk_full(exc):
                raise
            no_room[0] = True
            counts["stopped"] = DISK_FULL
            raise SweepStopped(
                DISK_FULL, f"the disk is full: writing {writer.path} failed ({exc.strerror})"
            ) from exc
        finally:
            buf["point"].clear()
            buf["smooth"].clear()

    bar = _progress_bar(writer, len(tasks), enabled=progress)
    t0 = t_last = time.perf_counter()
    try:
        # the smooth references (first, a few, cheap) ride on top of the window: the points in
        # flight are then more than twice the worker threads from the start, so the scheduler
        # queues them (a one-thread worker holds one: a dying worker is charged that one only)
        for _ in range(window + sum(t[0] == "smooth" for t in tasks)):
            if not submit_next():
                break
        stall = _Stall(client, STALL_S if options.stall_s is None else options.stall_s)
        for fut in _arrivals(ac, stall, pending):
            task, attempt, _ = pending.pop(fut.key)
            try:
                rec = unpack_record(fut.result())
            except FutureCancelledError as exc:
                if _scheduler_gone(client, exc):
                    raise _lost(counts, client.scheduler.address) from None
                continue  # cancelled, not run: stays pending
            except Exception as exc:
                killed = isinstance(exc, KilledWorker)
                if not killed and _scheduler_gone(client, exc):
                    raise _lost(counts, f"{type(exc).__name__}: {exc}") from exc
                if not (killed or _comm_error(exc)):
                    rec = failed_record(
                        task, run_id, TASK_ERROR, f"task error: {type(exc).__name__}: {exc}"
                    )
                else:  # the cluster lost the task or its result: charged as a lost worker
                    fut.release()
                    n = losses[task[:2]] = losses.get(task[:2], 0) + (
                        losses_per_error if killed else 1
                    )
                    if n < options.max_worker_losses:
                        counts["resubmitted"] += 1
                        again.append((task, attempt + 1))
                        submit_next()
                        continue
                    rec = failed_record(
                        task,
                        run_id,
                        WORKER_LOST,
                        f"its worker process was lost {n} times while it ran "
                        f"(max_worker_losses = {options.max_worker_losses}); not rerun",
                    )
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
        counts["interrupted"] = True
        raise
    except SweepStopped as stop:
        counts["stopped"] = counts["stopped"] or stop.code
        raise
    finally:
        try:
            flush()  # what was received is complete: keep it
        finally:
            bar.close()
            # a lost scheduler cannot be asked to cancel (the call would wait for it)
            if pending and counts["stopped"] != SCHEDULER_LOST:
                try:
                    client.cancel([f for _, _, f in pending.values()])
                except Exception:  # the cluster may already be gone; the store is what matters
                    pass
            pending.clear()
            counts["wall_time_s"] = time.perf_counter() - t0
            # first submission to the last result received: the task loop without the final write
            counts["last_result_s"] = t_last - t0
    return counts
