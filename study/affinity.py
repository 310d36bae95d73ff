"""CPU affinity for a local sweep: each worker process on a CPU of its own, the client on the rest.

Units contract: CPUs are the integer ids of ``os.sched_getaffinity``; nothing physical here.

Why: unpinned, a worker's solve shares every core with the client's threads (scheduler, nannies,
store writer) and moves between cores, refilling its cache (a solve's matrices are up to ~1 MB,
the size of a core's L2); pinned, it keeps one core to itself.  On a 2-core VM with one worker
the per-point overhead of the sweep fell from +4.8..+7.7 % to +0.1..+5.6 % over four runs
(``benchmarks/bench_sweep.py``, README); which of the two effects dominates was not isolated.

Opt-in (``ripple sweep --pin-cpus``, ``start_client(pin_cpus=True)``): the pinning chooses CPUs
without knowing what else runs on the machine, so two pinned sweeps side by side would share
the same cores.  Linux only (``os.sched_setaffinity`` on thread ids).
"""

from __future__ import annotations

import os
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin


def available_cpus() -> list[int]:
    """The CPUs this process may run on, sorted.

    Examples
    --------
    >>> set(available_cpus()) == os.sched_getaffinity(0)
    True
    """
    if not (hasattr(os, "sched_getaffinity") and hasattr(os, "sched_setaffinity")):
        raise ValueError("pin_cpus needs Linux (os.sched_setaffinity); leave it off here")
    return sorted(os.sched_getaffinity(0))


def plan(n_workers: int, cpus: list[int]) -> tuple[list[int], list[int]]:
    """(CPU of worker k, CPUs of the client) for ``n_workers`` local workers on ``cpus``.

    The workers take the last ``n_workers`` CPUs (one each; with more workers than CPUs they wrap
    around and share); the client keeps the CPUs left over, or all of them when none are left.

    Examples
    --------
    Two workers on four CPUs take the last two; the client keeps the first two:

    >>> plan(2, [0, 1, 2, 3])
    ([2, 3], [0, 1])
    """
    if n_workers < 1:
        raise ValueError(f"n_workers = {n_workers!r} must be >= 1")
    if not cpus:
        raise ValueError("cpus is empty: no CPU to pin to")
    k = min(n_workers, len(cpus))
    workers = [cpus[len(cpus) - k + (i % k)] for i in range(n_workers)]
    rest = cpus[: len(cpus) - k] or list(cpus)
    return workers, rest


def thread_affinities(pid: int | None = None) -> dict[int, set[int]]:
    """The affinity of every thread of process ``pid`` (default: this process).

    Examples
    --------
    >>> os.getpid() in thread_affinities()  # the main thread's id is the process id
    True
    """
    out = {}
    for task in Path(f"/proc/{pid or os.getpid()}/task").iterdir():
        try:
            out[int(task.name)] = set(os.sched_getaffinity(int(task.name)))
        except OSError:  # the thread ended meanwhile
            pass
    return out


def pin_process(pid: int | None, cpus: set[int]) -> None:
    """Restrict every thread of process ``pid`` (default: this one) to ``cpus``.

    ``sched_setaffinity`` acts on one thread; threads started later inherit it from the thread
    that starts them, so pinning all present threads covers the process from now on.

    Examples
    --------
    Pinned to the CPUs it has and given back: nothing changes.

    >>> before = thread_affinities()
    >>> pin_process(None, set(available_cpus())); restore(before)
    >>> thread_affinities()[os.getpid()] == before[os.getpid()]
    True
    """
    for tid in thread_affinities(pid):
        try:
            os.sched_setaffinity(tid, cpus)
        except OSError:  # the thread ended meanwhile
            pass


def restore(affinities: dict[int, set[int]]) -> None:
    """Give threads back the affinities recorded by :func:`thread_affinities`.

    Examples
    --------
    >>> restore({})  # nothing recorded: nothing to give back
    """
    for tid, cpus in affinities.items():
        try:
            os.sched_setaffinity(tid, cpus)
        except OSError:
            pass
    # threads started while pinned inherited the pinned set: free them to the process's old union
    union = set().union(*affinities.values()) if affinities else None
    if union:
        for tid in thread_affinities():
            if tid not in affinities:
                try:
                    os.sched_setaffinity(tid, union)
                except OSError:
                    pass


class PinWorkerCPU(WorkerPlugin):
    """Pin each local worker process to one CPU, chosen by the worker's name (0, 1, ... in a
    ``LocalCluster``).  A plugin, not a one-off call, so a worker that the nanny restarts after a
    crash is pinned again.

    Examples
    --------
    >>> PinWorkerCPU([1, 0]).worker_cpus, PinWorkerCPU.name
    ([1, 0], 'ripple-pin-cpu')
    """

    name = "ripple-pin-cpu"

    def __init__(self, worker_cpus: list[int]):
        self.worker_cpus = [int(c) for c in worker_cpus]

    def setup(self, worker) -> None:
        try:
            k = int(worker.name)
        except (TypeError, ValueError):  # not a LocalCluster name: spread by a stable hash
            k = sum(map(ord, str(worker.name)))
        pin_process(os.getpid(), {self.worker_cpus[k % len(self.worker_cpus)]})


def worker_cpu_sets() -> dict:
    """This worker's pid and each of its threads' CPUs (for tests: ``client.run``).

    Examples
    --------
    >>> worker_cpu_sets()["pid"] == os.getpid()
    True
    """
    return {"pid": os.getpid(), "threads": sorted(map(sorted, thread_affinities().values()))}
