"""The Dask client of a sweep: a local process cluster of its own, or a running scheduler (TLS too).

Units contract: seconds (Dask's clocks); no physical units.

A local cluster runs single-threaded worker processes with the solver's thread pins, without dask's
``MALLOC_TRIM_THRESHOLD_``, with the profiler off and the housekeeping clocks slowed
(:data:`QUIET_CLOCKS`); its scheduler counts every lost worker (:data:`LOCAL_SCHEDULER`), so the
sweep's own count of a point's lost workers is exact; its nannies restart their workers for as
long as it is open, however often they die (:data:`KEEP_NANNIES`).  An external scheduler (``tcp://`` or
``tls://``) is used as it is; :func:`security` builds the TLS settings (CA, certificate, key) from
arguments or from Dask's configuration (``distributed.comm.tls.*``).
"""

from __future__ import annotations

import os
import threading
from contextlib import contextmanager
from typing import Any

from solver.threads import THREAD_ENV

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
#: The local scheduler's failure accounting.  ``allowed-failures = 0``: a task whose worker dies
#: errs at once (``KilledWorker``) and the sweep, which counts each point's losses itself against
#: ``[run] max_worker_losses``, resubmits it; Dask's default (3) would hide the first three losses.
#: ``worker-saturation = 1.0``: while the scheduler queues the sweep's tasks (it does once a run has
#: more than twice the worker threads of one kind in flight, as the window of 3x soon has), a
#: one-thread worker holds one task, the one it runs, so a worker's death is charged to that task
#: alone (Dask charges every task assigned to the dying worker).
LOCAL_SCHEDULER = {
    "distributed.scheduler.allowed-failures": 0,
    "distributed.scheduler.worker-saturation": 1.0,
}


#: Dask's cluster manager (``SpecCluster``) closes a nanny for good when, ``lost-worker-timeout``
#: (15 s) after its worker process was lost, no worker of that name is registered: a one-off look
#: that a nanny's own restart (~5-10 s on a loaded 2-core box) loses whenever the restarted worker
#: is killed again or is still starting.  Under repeated worker deaths the local cluster so lost
#: its nannies one by one, and with the last one every task in flight stayed queued for good
#: (issue 30: the fault soak test hung in 8 of 13 runs).  A nanny restarts its worker itself, so
#: while a local cluster of the sweep is open this look is put off for a year (the key is read
#: when a worker is lost, in this process).
KEEP_NANNIES = {"distributed.deploy.lost-worker-timeout": "365d"}
_KEEP_LOCK = threading.Lock()
_kept: dict = {"open": 0, "saved": None}  # local clusters open, the value they replaced


def _keep_nannies() -> None:
    """Set :data:`KEEP_NANNIES` in this process's Dask config (as each local cluster opens)."""
    import dask

    ((key, value),) = KEEP_NANNIES.items()
    with _KEEP_LOCK:
        if _kept["open"] == 0:
            _kept["saved"] = dask.config.get(key)
        if dask.config.get(key) != value:  # also if changed since an earlier cluster opened
            dask.config.set({key: value})
        _kept["open"] += 1


def _release_nannies() -> None:
    """Undo :func:`_keep_nannies` when the last local cluster closes (unless changed since)."""
    import dask

    ((key, value),) = KEEP_NANNIES.items()
    with _KEEP_LOCK:
        _kept["open"] = max(0, _kept["open"] - 1)
        if _kept["open"] == 0 and dask.config.get(key) == value:
            dask.config.set({key: _kept["saved"]})


class SchedulerUnreachable(ConnectionError):
    """No connection to the scheduler at the address given (down, or it refused this client:
    a ``tls://`` cluster refuses a client without a certificate signed by its CA).

    Examples
    --------
    >>> from study.sweep.client import SchedulerUnreachable
    >>> issubclass(SchedulerUnreachable, ConnectionError)  # caught like any refused connection
    True
    """


def security(
    ca_file: str | None = None, cert: str | None = None, key: str | None = None
) -> Any | None:
    """Dask TLS settings for a client: the CA that signed the cluster's certificates, this client's
    certificate and its key (PEM files); None when none is given (Dask's configuration applies).

    Parameters
    ----------
    ca_file, cert, key : str, optional
        As ``dask scheduler --tls-ca-file --tls-cert --tls-key``.  Given one, give all three:
        a cluster that requires client certificates (docs/cluster.md) refuses a client without.

    Returns
    -------
    distributed.Security or None

    Raises
    ------
    ValueError
        Some but not all three given, or a file missing.

    Examples
    --------
    >>> from study.sweep.client import security
    >>> security() is None
    True
    """
    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    if not any(given.values()):
        return None
    missing = [k for k, v in given.items() if not v]
    if missing:
        raise ValueError(
            f"TLS needs the CA file, a client certificate and its key: {', '.join(missing)} "
            "missing (or leave all three out and set distributed.comm.tls.* in Dask's config)"
        )
    for flag, path in given.items():
        if not os.path.isfile(path):
            raise ValueError(f"{flag} {path}: no such file")
    from distributed import Security

    return Security(
        tls_ca_file=ca_file, tls_client_cert=cert, tls_client_key=key, require_encryption=True
    )


def _check_tls(scheduler: str, sec: Any | None) -> None:
    """A ``tls://`` address needs a CA and a client certificate, from arguments or Dask's config."""
    if not scheduler.startswith("tls://") or sec is not None:
        return
    import dask

    ca = dask.config.get("distributed.comm.tls.ca-file", None)
    cert = (dask.config.get("distributed.comm.tls.client", {}) or {}).get("cert")
    if not ca or not cert:
        raise ValueError(
            f"--scheduler {scheduler}: a tls:// scheduler needs --tls-ca-file, --tls-cert and "
            "--tls-key (or distributed.comm.tls.ca-file and distributed.comm.tls.client.cert/key "
            "in Dask's configuration)"
        )


def start_client(
    workers: int | None = None,
    scheduler: str | None = None,
    *,
    pin_cpus: bool = False,
    security: Any | None = None,
) -> tuple[Any, Any]:
    """A Dask client: connect to ``scheduler`` or start a local process cluster.

    Without ``scheduler``: ``LocalCluster(n_workers=workers or cores, threads_per_worker=1,
    processes=True)`` with OMP/OpenBLAS/MKL/NUMBA threads pinned to 1 in each worker's environment
    (``distributed.nanny.pre-spawn-environ``; dask sets the first three itself but not numba's),
    dask's ``MALLOC_TRIM_THRESHOLD_`` left out, the workers' profiler off, dask's housekeeping
    clocks slowed (:data:`QUIET_CLOCKS`; all three cost solver time, see the comments), every
    lost worker counted (:data:`LOCAL_SCHEDULER`) and, until :func:`close_client`, Dask's hard
    close of a nanny whose worker is slow to come back put off (:data:`KEEP_NANNIES`: this
    process's Dask config, given back when the last such cluster closes).
    With ``pin_cpus``: each local worker process is pinned to a CPU of its own and this process
    (client, scheduler, nannies, writer) to the CPUs left over, until :func:`close_client`
    (:mod:`study.affinity`: a solve then keeps its core and cache; Linux only).
    With ``scheduler``: ``Client(scheduler, security=security)``, and nothing on that cluster is
    changed; a ``tls://`` address takes its TLS settings from ``security`` (:func:`security`) or
    Dask's configuration.

    Returns
    -------
    (client, cluster)
        ``cluster`` is None for an external scheduler; close both when done (:func:`close_client`).

    Raises
    ------
    SchedulerUnreachable
        The scheduler cannot be reached or refused the connection (within Dask's
        ``distributed.comm.timeouts.connect``, 30 s by default).
    ValueError
        Bad arguments (``workers``, ``pin_cpus`` or TLS settings with a scheduler they do not
        apply to, a ``tls://`` address without a CA and certificate).

    Examples
    --------
    A working call starts a Dask cluster or connects to one (see ``tests/test_sweep.py``); bad
    arguments are refused before anything starts:

    >>> from study.sweep.client import start_client
    >>> start_client(workers=0)
    Traceback (most recent call last):
    ValueError: workers = 0 must be an integer >= 1
    >>> start_client(scheduler="tcp://127.0.0.1:8786", pin_cpus=True)
    Traceback (most recent call last):
    ValueError: pin_cpus applies to a local cluster only: an external cluster is left as it is (pin its workers where they start, e.g. with the batch system's CPU binding)
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        if pin_cpus:
            raise ValueError(
                "pin_cpus applies to a local cluster only: an external cluster is left as it is "
                "(pin its workers where they start, e.g. with the batch system's CPU binding)"
            )
        _check_tls(scheduler, security)
        try:
            return Client(scheduler, security=security), None
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachable(
                f"--scheduler {scheduler}: no connection ({type(exc).__name__}: {exc}); is the "
                "scheduler running, and for tls:// are the CA, certificate and key the cluster's?"
            ) from None
    if security is not None:
        raise ValueError("TLS settings apply to an external scheduler (--scheduler tls://...)")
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
        **LOCAL_SCHEDULER,
    }
    _keep_nannies()  # before the first worker can be lost; undone by close_client
    try:
        with dask.config.set(cfg):
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # a free port: other clusters may hold 8787
            )
    except BaseException:
        _release_nannies()
        raise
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


#: Dask's loggers that report, with a traceback, the reconnection a closing client gives up on.
_RECONNECT_LOGGERS = ("distributed.client", "distributed.utils")
#: Dask's loggers that chat (INFO) about a comm that closed: a lost scheduler printed "Batched Comm
#: Closed" above the sweep's one-line stop (CI, 3fb5f21).  Their warnings still show.
COMM_LOGGERS = ("distributed.batched",)


@contextmanager
def quiet_logs(names, level: int | None = None):
    """Dask's loggers ``names`` disabled (``level`` None) or raised to ``level`` inside the block,
    then given back as they were.

    Examples
    --------
    >>> import logging
    >>> from study.sweep.client import quiet_logs
    >>> log = logging.getLogger("distributed.batched")
    >>> before = log.level
    >>> with quiet_logs(["distributed.batched"], logging.WARNING):
    ...     log.isEnabledFor(logging.INFO)
    False
    >>> log.level == before
    True
    """
    import logging

    logs = [logging.getLogger(n) for n in names]
    was = [(log.disabled, log.level) for log in logs]
    for log in logs:
        if level is None:
            log.disabled = True
        else:
            log.setLevel(max(level, log.getEffectiveLevel()))
    try:
        yield
    finally:
        for log, (disabled, lvl) in zip(logs, was, strict=True):
            log.disabled, log.level = disabled, lvl


def close_client(client, cluster, *, scheduler_lost: bool = False) -> None:
    """Close what :func:`start_client` opened (and give this process its CPUs back).

    With ``scheduler_lost`` the client's attempts to reconnect are abandoned quietly: the sweep
    has said in one line what happened, and Dask would add the traceback of the cancelled
    reconnection.

    Examples
    --------
    No cluster here (:func:`start_client` starts one, see ``tests/test_sweep.py``): a stand-in
    client shows what is closed, and that Dask's loggers are given back as they were:

    >>> import logging
    >>> from study.sweep.client import close_client
    >>> class Client:
    ...     def close(self):
    ...         print("client closed")
    >>> close_client(Client(), None, scheduler_lost=True)
    client closed
    >>> logging.getLogger("distributed.client").disabled
    False
    """
    try:
        with quiet_logs(_RECONNECT_LOGGERS if scheduler_lost else ()):
            client.close()
    finally:
        if cluster is not None:
            try:
                cluster.close()
            finally:
                _release_nannies()
                saved = getattr(cluster, "_ripple_affinity", None)
                if saved:
                    from study.affinity import restore

                    restore(saved)


def losses_per_error(client) -> int:
    """How many lost workers one ``KilledWorker`` error stands for: the scheduler's
    ``allowed-failures`` + 1 (1 on a local cluster of :func:`start_client`: :data:`LOCAL_SCHEDULER`).

    The scheduler is asked (read only); if it cannot be, Dask's configured value here is assumed.

    Examples
    --------
    A scheduler that cannot be asked (a stand-in client here; a cluster: ``tests/test_sweep.py``):

    >>> import dask
    >>> import distributed  # noqa: F401  (its defaults join Dask's config when it is imported)
    >>> from study.sweep.client import losses_per_error
    >>> class Offline:
    ...     def run_on_scheduler(self, fn):
    ...         raise OSError("no scheduler")
    >>> losses_per_error(Offline()) == dask.config.get("distributed.scheduler.allowed-failures") + 1
    True
    """
    import dask

    try:  # a lambda travels by value: the scheduler need not have this package installed
        allowed = client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures)
    except Exception:
        allowed = dask.config.get("distributed.scheduler.allowed-failures")
    return int(allowed) + 1
