"""Sweeps that survive (issue 30): a point that hangs, a point that kills its worker, a full disk,
workers SIGKILLed at random moments, and a cluster left without workers.

The faults are injected with the TEST-ONLY hook :mod:`study.faults` (``RIPPLE_TEST_FAULTS`` in the
workers' environment: point row :data:`HANG` spins in a compiled loop that ignores signals, row
:data:`KILLER` SIGKILLs its worker every time) on a cluster of this module's own; a full disk is
zarr's ``LocalStore`` failing a chunk write with ENOSPC (``_put``, its one file-writing function).
The undisturbed reference runs on the session's cluster, in the worker processes themselves (no
time limit), so "identical" also says the isolated child of a time-limited point computes the same
bits as the worker would.

The default suite checks the full disk and the cluster without workers alone on a few points, the
slow marker (``-m slow``) the hung point and the worker killer alone (their waits on a faulty
cluster were 35 s of the default suite) and all of them at once on 40 points with >= 10 random
kills, printing the figures the issue asks for (``RIPPLE_FAULT_FIGURES=path`` also writes them
as JSON, ``RIPPLE_FAULT_SEED`` picks the kills).
That test used to hang in about 8 of 13 runs: Dask's cluster manager closed a nanny for good when
its restarted worker was not back 15 s after the loss (``distributed.deploy.lost-worker-timeout``),
and with both nannies gone every task stayed queued; the local cluster now keeps its nannies
(:data:`study.sweep.client.KEEP_NANNIES`, tested below), and a sweep that makes no progress stops
(code ``no_progress``, tested below) instead of waiting for ever.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import threading
import time

import numpy as np
import pytest
import zarr
from store_helpers import plain_open

from solver.status import DISK_FULL, NO_PROGRESS, TIMEOUT, WORKER_LOST
from study import faults
from study.store import DONE, FAILED, PENDING, open_store, store_summary
from study.sweep import SweepStopped, close_client, run_sweep, start_client
from study.sweep.client import KEEP_NANNIES

#: Point rows the hook disturbs: HANG never returns, KILLER kills its worker every time.
HANG, KILLER = 3, 5
FAULTS = {"hang": [HANG], "kill_worker": [KILLER]}
#: A few cheap points (~0.05-0.3 s each at refine 0.5): rows 0..5 = xi2 x mu, mu fastest.
SMALL = {
    "axes": {"xi1": [4.0], "xi2": [0.0, 0.02, 0.05], "mu": [1.0, 1.5]},
    "solver": {"refine": 0.5},
    "description": "fault tests",
}
#: 40 such points for the combined run (rows HANG, KILLER are (3, 0.02, 1.5), (3, 0.05, 1.5)).
FORTY = {
    "axes": {"xi1": [3.0, 4.0, 5.0, 6.0, 8.0], "xi2": [0.0, 0.02, 0.05, 0.08], "mu": [1.0, 1.5]},
    "solver": {"refine": 0.5},
    "description": "fault injection: 40 points",
}
#: The time limit of the disturbed runs: a point here takes < 1 s even on a loaded 2-core box, so
#: only the hanging point reaches it.
LIMIT_S = 4.0
#: The arrays a point's numbers are compared on (bit for bit).
NUMBERS = ("pull_off_force", "dissipated_energy", "approach_n", "retraction_n", "n_iterations")

pytestmark = pytest.mark.cluster


@pytest.fixture(scope="module")
def faulty(dask_client):
    """(client, cluster): a 2-worker local cluster whose workers carry :data:`FAULTS`.

    Given to this cluster's nannies (``distributed.nanny.pre-spawn-environ``, which a nanny keeps
    for every restart).  Dask's nanny also leaves it in this process's environment, where any
    cluster started later would inherit a hanging point: it is removed at once, and the session's
    cluster (``dask_client``) is started before this one.
    """
    import dask

    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}) or {})
    env[faults.ENV] = json.dumps(FAULTS)
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
            client, cluster = start_client(workers=2)
    finally:
        os.environ.pop(faults.ENV, None)
    try:
        yield client, cluster
    finally:
        close_client(client, cluster)
        os.environ.pop(faults.ENV, None)


def _arrays(path, names=("status", "code", "attempts", "run_id", "wall_time_s", *NUMBERS)):
    g = zarr.open_group(str(path), mode="r")
    return {k: g[k][:] for k in names}


def _same_numbers(a: dict, b: dict, rows) -> bool:
    return all(np.array_equal(a[k][rows], b[k][rows], equal_nan=True) for k in NUMBERS)


class DiskFull:
    """zarr's LocalStore fails one chunk write with ENOSPC: the ``after``-th write once armed."""

    def __init__(self, monkeypatch, after: int = 3):
        import zarr.storage._local as local

        self.after, self.armed, self.fired, self.count = after, False, False, 0
        orig = local._put

        def put(*args, **kwargs):
            if self.armed and not self.fired:
                self.count += 1
                if self.count >= self.after:
                    self.fired = True
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            return orig(*args, **kwargs)

        monkeypatch.setattr(local, "_put", put)


# --- each fault alone (default suite; the two with waits slow) ---------------------------------


# slow (issue 31, the default suite's time): two sweeps each waiting out a 2-3 s point limit on a
# faulty cluster, 17 s on 2 cores
@pytest.mark.slow
@pytest.mark.timeout(120)
def test_a_hung_point_is_stopped_and_the_sweep_goes_on(tmp_path, faulty):
    client, _ = faulty
    spec = {**SMALL, "axes": {**SMALL["axes"], "xi2": [0.0, 0.02]}}  # rows 0..3, row 3 hangs
    pids = client.run(os.getpid)
    path = tmp_path / "hang.zarr"
    s = run_sweep(spec, path, client=client, progress=False, point_timeout_s=2.0)
    assert s["counts"] == {"pending": 0, "done": 3, "failed": 1}
    a = _arrays(path)
    assert a["status"][HANG] == FAILED and a["code"][HANG] == TIMEOUT
    # its elapsed time is stored: the limit, plus at most the kill and the reaping (generous: 1 s)
    assert 2.0 <= a["wall_time_s"][HANG] < 3.0
    # the worker was not restarted (the same processes): only the point's own process was killed
    assert client.run(os.getpid) == pids
    # --retry-failed with a larger limit reruns it under that limit
    s = run_sweep(spec, path, client=client, progress=False, retry_failed=True, point_timeout_s=3)
    b = _arrays(path)
    assert s["run_points"] == 1 and b["code"][HANG] == TIMEOUT
    assert 3.0 <= b["wall_time_s"][HANG] < 4.0
    assert store_summary(path)["failed"][0]["code"] == TIMEOUT
    runs = store_summary(path)["provenance"]["runs"]
    assert [r["point_timeout_s"] for r in runs] == [2.0, 3.0]


# slow (issue 31, the default suite's time): two worker deaths and their nanny restarts, 18 s on
# 2 cores; the default suite keeps a lost worker in test_sweep.py::test_worker_killed_mid_sweep
@pytest.mark.slow
@pytest.mark.timeout(180)
def test_a_point_that_kills_its_worker_is_stored_as_worker_lost(tmp_path, faulty):
    client, _ = faulty
    path = tmp_path / "killer.zarr"
    # (row HANG is among these points: the time limit stops it)
    opts = {"client": client, "progress": False, "point_timeout_s": LIMIT_S}
    s = run_sweep(SMALL, path, max_worker_losses=2, **opts)
    assert s["counts"] == {"pending": 0, "done": 4, "failed": 2}
    # lost once, rerun, lost again: failed (a point queued on the same worker may be charged
    # a loss too, and rerun: Dask charges every task a dying worker holds)
    assert s["resubmitted"] >= 1
    a = _arrays(path)
    assert a["code"][KILLER] == WORKER_LOST and a["status"][KILLER] == FAILED
    assert a["code"][HANG] == TIMEOUT
    failed = {f["index"]: f for f in store_summary(path)["failed"]}
    assert "lost 2 times" in failed[KILLER]["message"]
    # the other points are written once each
    assert a["attempts"].tolist() == [1] * 6
    client.wait_for_workers(2, timeout=60)


@pytest.mark.timeout(120)
def test_a_full_disk_stops_the_sweep_in_one_line_and_the_same_command_resumes(
    tmp_path, dask_client, monkeypatch, capsys
):
    from study.cli import main

    disk = DiskFull(monkeypatch)
    spec = tmp_path / "small.toml"
    spec.write_text(
        "[axes]\nxi1 = [4.0]\nxi2 = [0.0, 0.02, 0.05]\nmu = [1.0, 1.5]\n[solver]\nrefine = 0.5\n"
    )
    path = tmp_path / "full.zarr"
    # the first batch is written whole (the smooth references, and points), the disk fills in
    # the middle of a later one: its data arrays partly written, its status never
    n_written = []

    def arm(_rec):
        n_written.append(1)
        disk.armed = len(n_written) >= 3

    monkeypatch.setattr("study.sweep.loop.FLUSH_N", 1)  # a batch per record: several batches
    cmd = ["sweep", str(spec), "--store", str(path), "--no-progress"]
    cmd += ["--scheduler", dask_client.scheduler.address]
    monkeypatch.setattr("study.sweep.run.execute", _with_callback(arm))
    rc = main(cmd)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3 and disk.fired
    assert len(err) == 1, err
    assert err[0].startswith(f"ripple sweep: stopped ({DISK_FULL}): the disk is full")
    assert "points safely stored" in err[0] and "rerun the same command" in err[0]
    # consistent: every done point complete, the rest pending with no numbers
    a = _arrays(path)
    done = a["status"] == DONE
    assert 0 < done.sum() < 6 and np.all(a["status"][~done] == PENDING)
    assert np.all(np.isfinite(a["pull_off_force"][done])) and np.all(a["approach_n"][done] > 0)
    # the cut batch's (one record's) first arrays reached the disk, its status never: readers
    # mask that row (a point's, or a smooth reference's, whichever record came fourth)
    g = zarr.open_group(str(path), mode="r")
    s_pending = g["smooth_status"][:] != DONE
    half = np.isfinite(a["pull_off_force"][~done]).sum()
    half += np.isfinite(g["smooth_pull_off_force"][:][s_pending]).sum()
    assert half == 1
    assert np.all(np.isnan(open_store(path, grid=False)["pull_off_force"].values[~done]))
    stored = f"{done.sum()} of 6 points safely stored"
    assert stored in err[0]
    np.testing.assert_array_equal(plain_open(path)["status"].values, a["status"])
    assert store_summary(path)["provenance"]["runs"][-1]["stopped"] == DISK_FULL
    # the same command resumes (the disk has room again) and runs only what is not done
    monkeypatch.undo()
    assert main(cmd) == 0
    b = _arrays(path)
    assert np.all(b["status"] == DONE) and b["attempts"].tolist() == [1] * 6
    np.testing.assert_array_equal(b["run_id"][done], a["run_id"][done])


def _broken_transfer(monkeypatch):
    """The first point record's result raises what a broken transfer through the scheduler does
    (CI, 3fb5f21: ``ConnectionPool.gather`` to a just-killed scheduler, the client still
    "running"); returns the list its one hit lands in."""
    from distributed.comm.core import CommClosedError

    from study.sweep import loop

    real, hit = loop.unpack_record, []

    def unpack(payload):
        rec = real(payload)
        if rec["kind"] == "point" and not hit:
            hit.append(rec["index"])
            raise CommClosedError("in <TCP (closed) ConnectionPool.gather>: ConnectionResetError")
        return rec

    monkeypatch.setattr(loop, "unpack_record", unpack)
    return hit


@pytest.mark.timeout(120)
@pytest.mark.parametrize("scheduler_answers", [True, False])
def test_a_broken_transfer_is_the_clusters_failure_never_the_points(
    tmp_path, dask_client, monkeypatch, capsys, scheduler_answers
):
    """A comm error on a result is never stored as the point's task error: the point is rerun
    while the scheduler answers a probe, and stays pending (the sweep stops as scheduler_lost)
    when it does not."""
    from solver.status import SCHEDULER_LOST
    from study.cli import main

    hit = _broken_transfer(monkeypatch)
    if not scheduler_answers:
        monkeypatch.setattr("study.sweep.loop._scheduler_answers", lambda client: False)
    spec = tmp_path / "small.toml"
    spec.write_text("[axes]\nxi1 = [4.0]\nxi2 = [0.0, 0.05]\nmu = [1.0]\n[solver]\nrefine = 0.5\n")
    path = tmp_path / "comm.zarr"
    cmd = ["sweep", str(spec), "--store", str(path), "--no-progress"]
    rc = main([*cmd, "--scheduler", dask_client.scheduler.address])
    err = capsys.readouterr().err.strip().splitlines()
    a = _arrays(path)
    assert len(hit) == 1 and FAILED not in a["status"], (a["code"], err)
    if scheduler_answers:
        assert rc == 0 and np.all(a["status"] == DONE)
        # rerun once under a new key: one result written for each point
        assert store_summary(path)["provenance"]["runs"][-1]["resubmitted"] == 1
        assert a["attempts"].tolist() == [1, 1]
    else:
        assert rc == 3 and err[-1].startswith(f"ripple sweep: stopped ({SCHEDULER_LOST})")
        assert a["status"][hit[0]] == PENDING


@pytest.mark.timeout(120)
def test_a_local_cluster_keeps_its_nanny_while_a_lost_worker_restarts():
    """The cause of the old soak hang, on its own: Dask's cluster manager closes a nanny for good
    when no worker of its name is registered ``lost-worker-timeout`` after its worker was lost.
    At 0.2 s no restart is back (a spawned Python and Dask's imports take > 1 s), so without
    :data:`KEEP_NANNIES` the nanny is closed, the cluster has no worker and none comes back."""
    import dask
    import distributed  # noqa: F401  (its config defaults in place before one is changed)

    from study.sweep import client as client_module

    ((key, kept),) = KEEP_NANNIES.items()
    with dask.config.set({key: "0.2s"}):
        client, cluster = start_client(workers=1)
        try:
            assert dask.config.get(key) == kept  # while the cluster is open
            ((addr, pid),) = client.run(os.getpid).items()
            os.kill(pid, signal.SIGKILL)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 90:
                back = client.nthreads()
                if back and addr not in back:
                    break
                time.sleep(0.2)
            # the nanny restarted its worker (a new address), and is still the cluster's
            assert back and addr not in back, back
            time.sleep(0.5)  # past the 0.2 s look
            assert len(cluster.workers) == 1 and len(client.nthreads()) == 1
        finally:
            close_client(client, cluster)
        # given back as it was once the last of the sweep's local clusters closes (this
        # session's own cluster may still be open)
        still_open = client_module._kept["open"] > 0
        assert dask.config.get(key) == (kept if still_open else "0.2s")


# slow (issue 31, the default suite's time on 2 cores: 3.8 s; CI runs -m slow too)
@pytest.mark.slow
@pytest.mark.timeout(120)
def test_a_sweep_whose_cluster_has_no_worker_stops_as_no_progress_and_resumes(
    tmp_path, dask_client, monkeypatch, capsys
):
    """The last line of defence: tasks in flight, none on a worker, nothing received for
    ``STALL_S``: one line, exit status 3, the store consistent, and the same command resumes."""
    from distributed import LocalCluster

    from study.cli import main

    monkeypatch.setattr("study.sweep.loop.STALL_S", 3.0)
    monkeypatch.setattr("study.sweep.loop.STALL_POLL_S", 0.5)
    spec = tmp_path / "small.toml"
    spec.write_text("[axes]\nxi1 = [4.0]\nxi2 = [0.0, 0.02]\nmu = [1.0]\n[solver]\nrefine = 0.5\n")
    path = tmp_path / "stalled.zarr"
    cmd = ["sweep", str(spec), "--store", str(path), "--no-progress", "--scheduler"]
    # a scheduler without workers (as a cluster whose workers all left, or its nannies closed)
    with LocalCluster(n_workers=0, dashboard_address=":0") as empty:
        t0 = time.monotonic()
        rc = main([*cmd, empty.scheduler_address])
        waited = time.monotonic() - t0
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3 and len(err) == 1, err
    assert err[0].startswith(f"ripple sweep: stopped ({NO_PROGRESS}): no progress for ")
    assert "none of them on a worker (0 workers connected)" in err[0], err[0]
    assert "0 of 2 points safely stored" in err[0] and "rerun the same command" in err[0]
    # it waited the limit, not for ever (and not much past it: a look every 0.5 s, plus closing)
    assert 3.0 <= waited < 30.0, waited
    assert np.all(_arrays(path)["status"] == PENDING)
    assert store_summary(path)["provenance"]["runs"][-1]["stopped"] == NO_PROGRESS
    # the same command, at a cluster with workers, runs them all
    assert main([*cmd, dask_client.scheduler.address]) == 0
    a = _arrays(path)
    assert np.all(a["status"] == DONE) and a["attempts"].tolist() == [1, 1]


def _with_callback(cb):
    """``study.sweep.loop.execute`` with ``cb`` called on every record (the CLI has no callback)."""
    from study.sweep.loop import execute

    def run(*args, callback=None, **kwargs):
        return execute(*args, callback=cb, **kwargs)

    return run


# --- everything at once (slow) -------------------------------------------------------------------


#: How long the forty-point soak's record loop waits for the killer's last kills (12 kills at
#: 0.3-1.5 s, each on a worker up for 2 s: ~25 s at worst).
KILLS_WAIT_S = 30.0


class Killer(threading.Thread):
    """SIGKILLs a random worker process of ``cluster`` every 0.3-1.5 s, ``n`` times, then stops: a
    worker the scheduler knows (past its start-up, which a kill could leave its nanny unable to
    redo) and up for at least 2 s.

    The worker running the hanging row is spared: a kill there would count as a lost worker, and
    the row could end as ``worker_lost`` instead of showing the time limit at work.
    """

    def __init__(self, client, cluster, n: int, seed: int = 30):
        super().__init__(daemon=True)
        self.client, self.cluster, self.n = client, cluster, n
        self.rng = np.random.default_rng(seed)
        self.kills: list[float] = []
        #: seconds from a kill until the scheduler had every nanny's worker again (the killed
        #: address gone), seen at the next look (0.3-1.5 s later: that is the resolution)
        self.recovered: list[float] = []
        self.stop = threading.Event()

    def run(self):
        import psutil

        waiting: list[tuple[float, str]] = []  # (kill time, the killed worker's address)
        while (len(self.kills) < self.n or waiting) and not self.stop.wait(
            self.rng.uniform(0.3, 1.5)
        ):
            try:
                busy = self.client.processing()  # the registered workers and their tasks
            except Exception:
                continue
            now = time.monotonic()
            if len(busy) == len(self.cluster.workers):
                self.recovered += [now - t for t, a in waiting if a not in busy]
                waiting = [(t, a) for t, a in waiting if a in busy]
            if len(self.kills) >= self.n:
                continue
            spared = {
                a for a, keys in busy.items() if any(k.startswith(f"bem-{HANG}-") for k in keys)
            }
            nannies = list(self.cluster.workers.values())
            # registered (past its start-up, which a kill could leave the nanny unable to redo)
            up = [
                (w.pid, w.worker_address)
                for w in nannies
                if w.pid
                and w.worker_address in busy
                and w.worker_address not in spared
                and _age(psutil, w.pid) >= 2.0
            ]
            if up:
                pid, addr = up[int(self.rng.integers(len(up)))]
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    continue
                self.kills.append(time.monotonic())
                waiting.append((self.kills[-1], addr))


def _age(psutil, pid: int) -> float:
    try:
        return time.time() - psutil.Process(pid).create_time()
    except psutil.Error:
        return 0.0


@pytest.mark.slow
@pytest.mark.timeout(300)  # 80-155 s on 2 busy cores (load 5-8), 10 runs
def test_forty_points_under_random_kills_a_hang_a_killer_and_a_full_disk(
    tmp_path, faulty, dask_client, monkeypatch
):
    client, cluster = faulty
    n = 40
    # the undisturbed sweep: no faults, no time limit, in the worker processes themselves
    t = time.perf_counter()
    ref_path = tmp_path / "reference.zarr"
    run_sweep(FORTY, ref_path, client=dask_client, progress=False)
    t_ref = time.perf_counter() - t
    ref = _arrays(ref_path)
    assert np.all(ref["status"] == DONE)

    disk = DiskFull(monkeypatch)
    killer = Killer(client, cluster, n=12, seed=int(os.environ.get("RIPPLE_FAULT_SEED", "30")))
    got: list[tuple[str, int]] = []

    def watch(rec):
        got.append((rec["kind"], rec["index"]))
        # the disk fills late, once the kills have landed (or, at the latest, 4 tasks before the
        # end, so that it always fills: then a shortfall of kills fails the test below, clearly).
        # On a quiet machine the sweep may outrun the killer (7 of 12 kills by then, once): the
        # record loop waits for the rest, up to KILLS_WAIT_S, while the workers go on with the
        # queued tasks and the killer with them
        if len(got) == 30:
            t0 = time.monotonic()
            while len(killer.kills) < killer.n and time.monotonic() - t0 < KILLS_WAIT_S:
                time.sleep(0.1)
        disk.armed = len(got) >= 38 or (len(got) >= 28 and len(killer.kills) >= killer.n)

    path = tmp_path / "disturbed.zarr"
    # a stall (the old hang) stops the sweep in a minute, with its own code, instead of the test's
    # timeout: nothing here runs longer than LIMIT_S on a live worker
    opts = {"client": client, "progress": False, "point_timeout_s": LIMIT_S, "stall_s": 60.0}
    t = time.perf_counter()
    killer.start()
    with pytest.raises(SweepStopped) as stop:
        run_sweep(FORTY, path, callback=watch, max_worker_losses=3, **opts)
    t_run = time.perf_counter() - t
    killer.stop.set()
    killer.join(timeout=10)
    assert stop.value.code == DISK_FULL and disk.fired, str(stop.value)
    first = _arrays(path)
    # consistent after the stop: done rows complete, the others pending or failed with a code
    done1 = first["status"] == DONE
    assert np.all(np.isfinite(first["pull_off_force"][done1]))
    assert np.all(first["code"][first["status"] == FAILED] != "")
    assert np.all(np.isnan(open_store(path, grid=False)["pull_off_force"].values[~done1]))
    open_store(path)  # opens (the snapshot reader), and plain xarray does
    plain_open(path)
    # the same call resumes: only what is not done or failed runs, no faults but the two rows'
    t = time.perf_counter()
    monkeypatch.undo()
    s = run_sweep(FORTY, path, max_worker_losses=3, **opts)
    t_resume = time.perf_counter() - t
    final = _arrays(path)
    status, code = final["status"], final["code"]
    done = status == DONE
    lost = int(np.sum(status == PENDING))
    innocent_failed = [i for i in np.flatnonzero(~done) if i not in (HANG, KILLER)]
    figures = {
        "faults": {
            "random_kills": len(killer.kills),
            "hang": 1,
            "kill_worker": 1,
            "disk_full": int(disk.fired),
        },
        "done": int(done.sum()),
        "failed": int(np.sum(status == FAILED)),
        "lost": lost,
        "identical_to_undisturbed": int(
            sum(_same_numbers(final, ref, [i]) for i in np.flatnonzero(done))
        ),
        "codes": {str(i): str(code[i]) for i in np.flatnonzero(~done)},
        "resubmitted_first_run": stop.value.summary["resubmitted"],
        # a killed worker back (its nanny's restart registered), seconds: median and worst
        "worker_recovery_s": {
            "n": len(killer.recovered),
            "median": round(float(np.median(killer.recovered)), 1) if killer.recovered else None,
            "max": round(max(killer.recovered), 1) if killer.recovered else None,
        },
        "wall_s": {
            "undisturbed": round(t_ref, 1),
            "disturbed_run": round(t_run, 1),
            "resume": round(t_resume, 1),
        },
        "runs_in_provenance": len(store_summary(path)["provenance"]["runs"]),
    }
    print("\nfault-injection figures:", json.dumps(figures))
    (tmp_path / "figures.json").write_text(json.dumps(figures))
    if os.environ.get("RIPPLE_FAULT_FIGURES"):
        with open(os.environ["RIPPLE_FAULT_FIGURES"], "w") as fh:
            json.dump(figures, fh)
    assert len(killer.kills) >= 10
    assert lost == 0 and s["counts"]["pending"] == 0
    assert code[HANG] == TIMEOUT and code[KILLER] == WORKER_LOST
    # an innocent point may lose three workers to the random kills: then it says so
    assert all(code[i] == WORKER_LOST for i in innocent_failed)
    # every done point has the undisturbed sweep's numbers, bit for bit
    assert _same_numbers(final, ref, np.flatnonzero(done))
    # none written twice: a point's one record (the ENOSPC-cut batch never counted an attempt)
    assert np.all(final["attempts"] == 1)
    # the provenance holds every run: the disturbed one (stopped: disk_full) and the resume
    runs = store_summary(path)["provenance"]["runs"]
    assert [r["stopped"] for r in runs] == [DISK_FULL, None]
    assert set(final["run_id"].tolist()) <= {r["run_id"] for r in runs}
    assert n == status.size
