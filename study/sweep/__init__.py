"""Run a parameter study on Dask: one task per point, the client the only writer of the store.

Units contract: points are (xi1, xi2, mu) as in :mod:`solver.params`, with ``delta_max`` (c_r^2 / R)
and the stage ``stiffness`` (3 pi R w / (c_r^2 / R)) where the study has them as axes; the stored
results keep the solver's units (forces in 3 pi R w, approach in c_r^2 / R, energies in
3 pi w c_r^2; see :mod:`study.store`); times in seconds.

One module per job:

* :mod:`study.sweep.client`: the Dask client (a local process cluster, or a running scheduler,
  ``tcp://`` or ``tls://``).
* :mod:`study.sweep.tasks`: what is submitted (one task per point, its key) and the records the
  client writes itself for a task that brought none back.
* :mod:`study.sweep.loop`: the task loop (sliding window, batched writes, lost workers, a full
  disk, a lost scheduler).
* :mod:`study.sweep.run`: :func:`run_sweep`, :func:`extend_sweep` (the writer lease, which points
  run, the run's provenance record).
* :mod:`study.sweep.summary`: what a run reports.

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
* With ``point_timeout_s`` each point runs in a forked child of its worker, killed at the limit
  (:mod:`study.isolation`): stored as failed with code ``timeout`` and its elapsed time.
* A worker process that dies costs only its task, which is resubmitted until the point has lost
  ``max_worker_losses`` workers; then the point is stored as failed with code ``worker_lost``.
  A solve that raises or does not converge comes back as a failed record and is stored as such,
  with its code (:mod:`solver.status`).
* A full disk, a lost scheduler or a cluster that makes no progress (tasks in flight, none on a
  worker, nothing received for :data:`study.sweep.loop.STALL_S`) stops the sweep with one line
  (:class:`study.sweep.loop.SweepStopped`: the cause and the points safely stored); the store is
  consistent (a point is done only once all its data is on disk) and the same command resumes.
  A local cluster keeps its nannies however often their workers die
  (:data:`study.sweep.client.KEEP_NANNIES`).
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

from study.store.schema import DONE, FAILED, PENDING
from study.sweep.client import QUIET_CLOCKS, close_client, security, start_client
from study.sweep.loop import FLUSH_N, FLUSH_S, WINDOW_PER_THREAD, RunOptions, SweepStopped, execute
from study.sweep.run import (
    N_SMOOTH_TABLE,
    create_store_for,
    extend_sweep,
    run_sweep,
    smooth_table_for,
)
from study.sweep.summary import format_summary
from study.sweep.tasks import new_run_id, task_list

__all__ = [
    "DONE",
    "FAILED",
    "FLUSH_N",
    "FLUSH_S",
    "N_SMOOTH_TABLE",
    "PENDING",
    "QUIET_CLOCKS",
    "WINDOW_PER_THREAD",
    "RunOptions",
    "SweepStopped",
    "close_client",
    "create_store_for",
    "execute",
    "extend_sweep",
    "format_summary",
    "new_run_id",
    "run_sweep",
    "security",
    "smooth_table_for",
    "start_client",
    "task_list",
]
