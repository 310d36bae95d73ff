"""CPU pinning of a local sweep cluster (``start_client(pin_cpus=True)``, ``--pin-cpus``)."""

from __future__ import annotations

import os
import signal
import sys
import time

import pytest

from study import affinity
from study.sweep import close_client, start_client
from study.workers import solve_point

cluster = pytest.mark.cluster
linux_2cpu = pytest.mark.skipif(
    not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2,
    reason="pinning a worker beside the client needs Linux and >= 2 CPUs",
)


@pytest.mark.parametrize("ncpu", [1, 2, 3, 8])
@pytest.mark.parametrize("nworkers", [1, 2, 3, 8, 9])
def test_plan_gives_each_worker_its_own_cpu_while_cpus_last(ncpu, nworkers):
    cpus = list(range(10, 10 + ncpu))  # ids need not start at 0
    workers, client = affinity.plan(nworkers, cpus)
    assert len(workers) == nworkers and set(workers) <= set(cpus) and set(client) <= set(cpus)
    # one worker per CPU as long as there are CPUs; beyond that they share evenly
    counts = [workers.count(c) for c in set(workers)]
    assert max(counts) - min(counts) <= 1
    if nworkers <= ncpu:
        assert len(set(workers)) == nworkers
    if nworkers < ncpu:  # the client keeps exactly the CPUs no worker has
        assert set(client) == set(cpus) - set(workers)
    else:  # no CPU left over: the client is not confined to a worker's CPU alone
        assert set(client) == set(cpus)


def test_plan_rejects_bad_input():
    with pytest.raises(ValueError, match="n_workers"):
        affinity.plan(0, [0, 1])
    with pytest.raises(ValueError, match="cpus"):
        affinity.plan(1, [])


def test_pin_cpus_refused_for_an_external_scheduler():
    with pytest.raises(ValueError, match="local cluster only"):
        start_client(scheduler="tcp://127.0.0.1:1", pin_cpus=True)


def test_pin_cpus_refused_without_affinity_support_before_any_process_starts(monkeypatch):
    import distributed

    started = []
    monkeypatch.setattr(distributed, "LocalCluster", lambda *a, **k: started.append(1))
    monkeypatch.delattr(os, "sched_setaffinity", raising=False)
    with pytest.raises(ValueError, match="needs Linux"):
        start_client(1, pin_cpus=True)
    assert not started  # refused up front: no cluster was started and torn down


def test_cli_refuses_pin_cpus_with_scheduler(tmp_path, capsys):
    from study.cli import main

    rc = main(
        [
            "sweep",
            "--preset",
            "tiny",
            "--store",
            str(tmp_path / "s.zarr"),
            "--scheduler",
            "tcp://127.0.0.1:1",
            "--pin-cpus",
        ]
    )
    assert rc == 2 and "--pin-cpus applies to a local cluster only" in capsys.readouterr().err
    assert not (tmp_path / "s.zarr").exists()


@linux_2cpu
def test_pin_and_restore_this_process():
    before = affinity.thread_affinities()
    cpu = sorted(os.sched_getaffinity(0))[-1]
    try:
        affinity.pin_process(None, {cpu})
        assert all(c == {cpu} for c in affinity.thread_affinities().values())
    finally:
        affinity.restore(before)
    after = affinity.thread_affinities()
    assert all(after[t] == before[t] for t in before if t in after)


# slow (issue 31, the default suite's time on 2 cores: 2.4 s; CI runs -m slow too)
@pytest.mark.slow
@cluster
@linux_2cpu
@pytest.mark.timeout(120)
def test_pinned_local_cluster_keeps_workers_on_their_cpu():
    cpus = affinity.available_cpus()
    worker_cpus, client_cpus = affinity.plan(1, cpus)
    before = affinity.thread_affinities(os.getpid())
    client, cl = start_client(1, pin_cpus=True)
    try:
        # a task first: the worker's executor thread starts with it and must inherit the pinning
        rec = client.submit(solve_point, -1, 0.0, 0.0, 1.0, 1.0, {}, "pin", pure=False).result()
        assert rec["status"] == "done", rec["message"]
        (info,) = client.run(affinity.worker_cpu_sets).values()
        assert info["threads"] and all(t == [worker_cpus[0]] for t in info["threads"])
        # the client process (scheduler, nanny, writer) stays off the worker's CPU
        mine = affinity.thread_affinities()
        assert all(c == set(client_cpus) for c in mine.values())
        # a worker killed and restarted by its nanny is pinned again (the plugin, not a one-off)
        os.kill(info["pid"], signal.SIGKILL)
        client.wait_for_workers(1, timeout=60)
        # Wait for the event (the new worker process answers), not a fixed window: the restarted
        # worker registers before its plugin runs; pytest-timeout (test body only) bounds a hang.
        infos = []
        while not (infos and infos[0]["pid"] != info["pid"]):
            try:
                infos = list(client.run(affinity.worker_cpu_sets).values())
            except OSError:  # the dead worker may still be listed for a moment
                infos = []
            time.sleep(0.2)
        (again,) = infos
        assert again["pid"] != info["pid"]
        assert all(t == [worker_cpus[0]] for t in again["threads"])
    finally:
        close_client(client, cl)
    # close_client hands this process its CPUs back
    after = affinity.thread_affinities()
    assert all(after[t] == before[t] for t in before if t in after)
    union = set().union(*before.values())
    assert all(c == union or c == before.get(t) for t, c in after.items())


@pytest.mark.skipif(sys.platform != "linux", reason="affinity ids come from /proc")
def test_worker_cpu_sets_reports_this_process():
    info = affinity.worker_cpu_sets()
    assert info["pid"] == os.getpid() and info["threads"]
    assert all(set(t) <= set(os.sched_getaffinity(0)) for t in info["threads"])
