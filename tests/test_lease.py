"""One writer per store: the writer lease (study.store.lease) with real processes.

A helper process holds a store's lease (``HOLDER`` below: it takes the lease, prints ``held`` and
keeps it until a line arrives on its stdin, or until it is killed), so "another writer is busy" is
a fact the test controls, not a race it hopes to win.  Waits are on events (a line printed, a
process ending, a flag set) with generous overall timeouts; nothing asserts on wall-clock time.
The ``cluster`` tests start one LocalCluster of one worker in a ``ripple sweep`` process, or use
the session's ``dask_client``; the rest need no cluster.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import zarr

from study.spec import load_preset
from study.store import DONE, PENDING, StoreWriter, open_store, store_summary
from study.store import lease as lease_mod
from study.store.lease import LeaseHeld, LeaseLost, acquire, lease_path, read_lease
from study.sweep import create_store_for, extend_sweep, run_sweep

cluster = pytest.mark.cluster
#: generous bound for a subprocess to start (python + imports on a loaded 2-core machine)
START_S = 120.0

HOLDER = """
import sys
from study.store.lease import acquire
lease = acquire(sys.argv[1], run_id=sys.argv[2], command="test-holder")
print("held", flush=True)
sys.stdin.readline()
lease.release()
print("released", flush=True)
"""


class Lines:
    """The lines a stream prints, collected by a thread; :meth:`wait_for` blocks on the next."""

    def __init__(self, stream):
        self.lines: list[str] = []
        self._q: queue.Queue = queue.Queue()
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream):
        for line in stream:
            self._q.put(line.rstrip("\n"))
        self._q.put(None)  # end of stream

    def wait_for(self, text: str, timeout: float = START_S) -> str:
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self._q.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError(
                    f"no line with {text!r} in {timeout} s: {self.lines}"
                ) from None
            if line is None:
                raise AssertionError(f"stream ended without {text!r}: {self.lines}")
            self.lines.append(line)
            if text in line:
                return line


def _holder(store: Path, run_id: str = "holder01") -> tuple[subprocess.Popen, Lines]:
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(store), run_id],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    out = Lines(proc.stdout)
    out.wait_for("held")
    return proc, out


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=60)


def _ripple(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "study.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def _tiny_store(path: Path) -> None:
    create_store_for(load_preset("tiny"), path)  # every point pending; no cluster


def _assert_every_point_computed_once(path: Path) -> dict:
    """Each point written exactly once by a run the provenance knows; returns the summary."""
    g = zarr.open_group(str(path), mode="r")
    s = store_summary(path)
    runs = s["provenance"]["runs"]
    assert np.all(g["status"][:] == DONE)
    # attempts counts the results written per point: 1 everywhere = no point computed twice
    assert np.all(g["attempts"][:] == 1) and np.all(g["smooth_attempts"][:] == 1)
    # the solver runs of all runs add up to the points and smooth references, no more
    assert sum(r["done"] + r["failed"] for r in runs) == g["status"].shape[0]
    assert sum(r["smooth_done"] + r["smooth_failed"] for r in runs) == g["smooth_status"].shape[0]
    # no run record lost: every point's run id is one the provenance lists
    assert set(g["run_id"][:].tolist()) <= {r["run_id"] for r in runs}
    return s


# --- no cluster -----------------------------------------------------------------------------------


@pytest.mark.timeout(300)
def test_second_writer_refused_at_once_naming_the_holder(tmp_path, monkeypatch):
    path = tmp_path / "s.zarr"
    holder, _ = _holder(path)
    try:
        # the CLI: exit status 2, one line naming the holder's run and process; nothing created
        p = _ripple("sweep", "--preset", "tiny", "--store", str(path), "--no-progress")
        _, err = p.communicate(timeout=START_S)
        assert p.returncode == 2, err
        assert len(err.strip().splitlines()) == 1, err
        assert err.startswith("ripple sweep: error: ") and "run holder01" in err
        assert f"pid {holder.pid}" in err and socket.gethostname() in err and "--wait" in err
        assert not path.exists()  # refused before the store was created
        # the API, on an existing store: sweep, --retry-failed, extend and refine are refused
        # before they write anything
        _tiny_store(path)
        before = zarr.open_group(str(path), mode="r")["status"].shape
        with pytest.raises(LeaseHeld, match=f"pid {holder.pid}"):
            run_sweep("tiny", path, retry_failed=True, progress=False)
        with pytest.raises(LeaseHeld, match="run holder01"):
            extend_sweep(path, np.array([[4.0, 0.07, 1.0]]))
        import study.surrogate.active

        monkeypatch.setattr(
            study.surrogate.active, "load", lambda m: SimpleNamespace(fit_options={})
        )
        with pytest.raises(LeaseHeld, match="run holder01"):
            study.surrogate.active.refine(path, "model.json", 1)
        assert zarr.open_group(str(path), mode="r")["status"].shape == before
        assert read_lease(path)["pid"] == holder.pid  # the refused writers left it alone
    finally:
        _stop(holder)


def test_lease_record_and_reentry(tmp_path):
    path = tmp_path / "s.zarr"
    with acquire(path, run_id="abc", command="sweep") as lease:
        rec = read_lease(path)
        assert lease_path(path) == path.resolve().with_name("s.zarr.lease")
        for key in ("host", "pid", "run_id", "started", "refreshed", "refresh_s", "stale_after_s"):
            assert key in rec
        assert rec["pid"] == os.getpid() and rec["run_id"] == "abc"
        # the same thread again (extend_sweep inside refine): the same lease, released by the
        # outermost holder only
        inner = acquire(str(path), run_id="def", command="extend")
        assert inner is lease
        inner.release()
        assert read_lease(path)["nonce"] == rec["nonce"]
        # another thread of this process is another writer
        err: list = []
        t = threading.Thread(target=lambda: err.append(_try_acquire(path)))
        t.start()
        t.join()
        assert isinstance(err[0], LeaseHeld) and "another thread" in str(err[0])
    assert read_lease(path) is None  # released: the file is gone


def _try_acquire(path):
    try:
        acquire(path, run_id="x", command="sweep")
    except LeaseHeld as exc:
        return exc
    return None


def test_lease_from_another_host_goes_stale_only_after_the_stated_time(tmp_path):
    path = tmp_path / "s.zarr"
    rec = {
        "host": "elsewhere.cluster",
        "pid": 12345,
        "run_id": "remote01",
        "command": "sweep",
        "refreshed_unix": time.time(),
        "stale_after_s": lease_mod.STALE_S,
        "nonce": "n1",
    }
    lease_path(path).write_text(json.dumps(rec))
    # refreshed just now on another host: live (its pid means nothing here)
    with pytest.raises(LeaseHeld, match=r"elsewhere\.cluster"):
        acquire(path, run_id="mine", command="sweep")
    rec["refreshed_unix"] = time.time() - lease_mod.STALE_S - 10
    lease_path(path).write_text(json.dumps(rec))
    said: list[str] = []
    with acquire(path, run_id="mine", command="sweep", log=said.append):
        assert read_lease(path)["run_id"] == "mine"
    assert len(said) == 1 and "taking over the stale writer lease" in said[0]
    assert "not refreshed for" in said[0] and "remote01" in said[0]


@pytest.mark.timeout(120)
def test_killed_holder_is_taken_over_with_a_message(tmp_path):
    path = tmp_path / "s.zarr"
    holder, _ = _holder(path, "killed01")
    holder.send_signal(signal.SIGKILL)  # no chance to release
    holder.wait(timeout=60)
    assert read_lease(path)["pid"] == holder.pid  # the lease outlived its process
    said: list[str] = []
    with acquire(path, run_id="next", command="sweep", log=said.append):
        assert read_lease(path)["run_id"] == "next"
    assert len(said) == 1 and f"process {holder.pid} on this host is gone" in said[0]


@pytest.mark.timeout(120)
def test_a_writer_that_lost_its_lease_stops_writing(tmp_path):
    path = tmp_path / "s.zarr"
    _tiny_store(path)
    lease = acquire(path, run_id="mine", command="sweep", refresh_s=0.05, stale_s=1.0)
    try:
        w = StoreWriter(path, lease=lease)
        # another writer took it over (as one on another host would once ours looked stale)
        rec = {**read_lease(path), "nonce": "theirs", "run_id": "theirs"}
        # published as a takeover publishes it (whole, by rename): write_text truncates the file
        # first, and a refresh that read it in between would see it removed, not replaced
        tmp = lease_path(path).with_suffix(".tmp-test")
        tmp.write_text(json.dumps(rec))
        # between two of our refreshes, not inside one: a refresh that had read our record just
        # before the rename would write it back over theirs (the test ran 0.05 s refreshes, and on
        # a loaded machine it did; a real takeover comes only after stale_s without one)
        with lease._io:
            os.replace(tmp, lease_path(path))
        deadline = time.monotonic() + 60
        while lease.lost is None and time.monotonic() < deadline:  # the next refresh sees it
            time.sleep(0.02)
        assert lease.lost and "theirs" in lease.lost
        with pytest.raises(LeaseLost, match="lost"):
            w.write_points([{"index": 0, "status": "failed", "message": "x"}])
        with pytest.raises(LeaseLost):
            w.add_run({"run_id": "mine"})
        g = zarr.open_group(str(path), mode="r")
        assert np.all(g["status"][:] == PENDING) and g.attrs["provenance"]["runs"] == []
    finally:
        lease.release()
    assert read_lease(path)["nonce"] == "theirs"  # release leaves the new holder's lease alone


def test_provenance_rewrite_keeps_records_written_since_the_writer_opened(tmp_path):
    path = tmp_path / "s.zarr"
    _tiny_store(path)
    early = StoreWriter(path)  # its group object caches the attributes of this moment
    StoreWriter(path).add_run({"run_id": "first"})
    early.add_run({"run_id": "second"})
    runs = zarr.open_group(str(path), mode="r").attrs["provenance"]["runs"]
    assert [r["run_id"] for r in runs] == ["first", "second"]


@pytest.mark.timeout(120)
def test_status_shows_the_live_writer(tmp_path, capsys):
    from study.cli import main

    path = tmp_path / "s.zarr"
    _tiny_store(path)
    assert main(["status", str(path)]) == 0  # the store as a positional argument, as before
    assert "writer: none" in capsys.readouterr().out
    holder, _ = _holder(path, "live0001")
    try:
        assert main(["status", "--store", str(path)]) == 0
        line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("writer:"))
        assert "run live0001" in line and f"pid {holder.pid}" in line and line.endswith("(live)")
        assert main(["status", "--store", str(path), "--json"]) == 0
        lease = json.loads(capsys.readouterr().out)["lease"]
        assert lease["pid"] == holder.pid and lease["stale"] is None
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=60)
        assert main(["status", str(path)]) == 0
        line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("writer:"))
        assert f"stale: process {holder.pid} on this host is gone" in line
    finally:
        _stop(holder)


#: A writer process that stops after every array write (and resizes) until told to go on: the
#: test reads the store at each of those moments.  It writes the smooth table, four points (one
#: failed), appends a point (extend_sweep's growth), updates the derived columns and the
#: provenance, all under the lease, exactly as the sweep's client does.
PAUSING_WRITER = """
import sys
import numpy as np
from study.store import lease
from study.store import StoreWriter

def _record(index, n=10, status="done", kind="point", f=0.6):
    d = np.linspace(-3.0, 1.0, n)
    br = {"d": d, "delta": 0.3 * d, "force": -f * np.tanh(d), "contact_radius": np.abs(d),
          "contact_fraction": np.ones(n)}
    rec = {"index": index, "kind": kind, "run_id": "w1", "status": status,
           "converged": status == "done", "message": "" if status == "done" else "no",
           "pull_off_force": f, "dissipated_energy": 0.1, "n_iterations": 7}
    if status == "done":
        rec["curves"] = {"approach": br, "retraction": br}
    return rec

def pause():
    print("paused", flush=True)
    sys.stdin.readline()

class Index:
    def __init__(self, ix):
        self._ix = ix
    def __getitem__(self, k):
        return self._ix[k]
    def __setitem__(self, k, v):
        self._ix[k] = v
        pause()

class Pausing:
    def __init__(self, name, arr):
        self._name, self._arr = name, arr
    def __getattr__(self, k):
        return getattr(self._arr, k)
    def __getitem__(self, k):
        return self._arr[k]
    def __setitem__(self, k, v):
        self._arr[k] = v
        pause()
    @property
    def vindex(self):
        return Index(self._arr.vindex)
    @property
    def oindex(self):
        return Index(self._arr.oindex)
    def resize(self, shape):
        self._arr.resize(shape)
        # an append resizes every array of a dimension, status last: the moments after the first
        # array and after the curves stand for all the others (the same state, more of it)
        if self._name in ("xi1", "approach", "status"):
            pause()

with lease.acquire(sys.argv[1], run_id="w1", command="test") as l:
    w = StoreWriter(sys.argv[1], lease=l)
    w._a = {k: Pausing(k, a) for k, a in w._a.items()}
    w.write_smooth([_record(0, kind="smooth", f=0.5)])
    w.write_points([_record(i, n=10 + i, f=0.6 + 0.01 * i) for i in (0, 1, 3)]
                   + [_record(2, status="failed")])
    w.append_points(np.array([[4.0, 0.07, 1.0]]))
    w.update_derived()
    w.add_run({"run_id": "w1", "done": 3, "failed": 1, "smooth_done": 1, "smooth_failed": 0})
print("finished", flush=True)
"""


def _check_snapshot(path: Path) -> dict:
    """One reader's view: every point is pending, failed or completely written, never between."""
    ds = open_store(path, grid=False)
    s = store_summary(path)
    n = ds.sizes["point"]
    # the writer is stopped, so the two readers' snapshots agree
    assert s["n_points"] == n and s["counts"]["done"] == int((ds["status"].values == "done").sum())
    assert ds.sizes["step"] >= 1 and np.all(np.isfinite(ds["xi1"].values))
    f = ds["approach_force"].values
    for i, st in enumerate(ds["status"].values):
        if st == "done":
            k = int(ds["approach_n"].values[i])
            assert k == 10 + i and ds["pull_off_force"].values[i] == pytest.approx(0.6 + 0.01 * i)
            # the curve read back exactly as written (a done row is never rewritten)
            np.testing.assert_array_equal(
                f[i, :k], -(0.6 + 0.01 * i) * np.tanh(np.linspace(-3, 1, k))
            )
            assert np.all(np.isnan(f[i, k:]))
            # the ratio at once, not only after the run's update_derived: the smooth reference
            # at mu = 1 (F = 0.5) was written before the points; the one at mu = 1.5 never is
            ratio = ds["strengthening_ratio"].values[i]
            if ds["mu"].values[i] == 1.0:
                assert ratio == (0.6 + 0.01 * i) / 0.5  # the same one division: exact
            else:
                assert np.isnan(ratio)
        else:  # pending or failed: no result, no curve, whatever is half-way on disk
            assert np.isnan(ds["pull_off_force"].values[i]) and ds["approach_n"].values[i] == 0
            assert np.all(np.isnan(f[i])) and np.isnan(ds["strengthening_ratio"].values[i])
    return {"n": n, "done": int((ds["status"].values == "done").sum())}


# slow (issue 31: the default suite's time): 47 s (42 snapshots of a paused writer); the store tests read done and pending points in the default suite
@pytest.mark.slow
@pytest.mark.timeout(300)
def test_reader_sees_a_consistent_snapshot_at_every_step_of_a_write(tmp_path):
    path = tmp_path / "s.zarr"
    _tiny_store(path)
    proc = subprocess.Popen(
        [sys.executable, "-c", PAUSING_WRITER, str(path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    out = Lines(proc.stdout)
    seen = []
    try:
        while True:
            line = out.wait_for("")  # the next line, whatever it says
            if line == "finished":
                break
            assert line == "paused", out.lines
            seen.append(_check_snapshot(path))  # the writer is stopped mid-write right now
            proc.stdin.write("\n")
            proc.stdin.flush()
        assert proc.wait(timeout=60) == 0
    finally:
        _stop(proc)
    # every array write was a moment read (42 now): the smooth record (10 arrays), the points (22),
    # the append's (3 resizes, 4 writes), the derived columns (3); in those moments the reader saw
    # 0, then 3 points done, and 4, then 5 rows
    assert len(seen) >= 30
    assert {x["done"] for x in seen} == {0, 3} and {x["n"] for x in seen} == {4, 5}
    assert seen[-1] == {"n": 5, "done": 3}
    final = _check_snapshot(path)
    assert final == {"n": 5, "done": 3}
    assert [r["run_id"] for r in store_summary(path)["provenance"]["runs"]] == ["w1"]


# --- with a cluster -------------------------------------------------------------------------------


@cluster
@pytest.mark.timeout(300)
# [wait] is slow (issue 31: 12 s): test_wait_takes_over_when_the_holder_releases keeps --wait in
# the default suite
@pytest.mark.parametrize(
    "wait", [False, pytest.param(True, marks=pytest.mark.slow)], ids=["refuse", "wait"]
)
def test_two_sweeps_started_together(tmp_path, wait):
    path = tmp_path / "s.zarr"
    args = ["sweep", "--preset", "tiny", "--store", str(path), "--workers", "1", "--no-progress"]
    args += ["--wait"] if wait else []
    procs = [_ripple(*args), _ripple(*args)]  # the same command, twice, at once
    try:
        res = [(p.pid, *p.communicate(timeout=300), p.returncode) for p in procs]
    finally:
        for p in procs:
            _stop(p)
    codes = sorted(r[3] for r in res)
    ok = [r for r in res if r[3] == 0]
    refused = [r for r in res if r[3] == 2]
    if wait:
        assert codes == [0, 0], res  # the second waited, then found nothing left to do
    else:
        # one works; the other is refused naming it, or (if it came late) finds nothing to do
        assert codes in ([0, 2], [0, 0]), res
        for _, _, err, _ in refused:
            assert len(err.strip().splitlines()) == 1 and f"pid {ok[0][0]}" in err
    s = _assert_every_point_computed_once(path)
    # exactly one run computed; a late one either was refused or wrote no run record
    assert len(s["provenance"]["runs"]) == 1 and s["lease"] is None
    assert sum("this run: 4 done" in r[1] for r in ok) == 1
    assert sum("this run: 0 done" in r[1] for r in ok) == len(ok) - 1


# slow (issue 31, the default suite's time): a holder process and a waiting sweep's cluster, 8.5 s
# on 2 cores; the default suite keeps the refusal (test_two_sweeps_started_together[refuse])
@pytest.mark.slow
@cluster
@pytest.mark.timeout(300)
def test_wait_takes_over_when_the_holder_releases(tmp_path):
    path = tmp_path / "s.zarr"
    holder, hout = _holder(path)
    try:
        p = _ripple(
            "sweep", "--preset", "tiny", "--store", str(path), "--workers", "1", "--no-progress",
            "--wait",
        )  # fmt: skip
        err = Lines(p.stderr)
        line = err.wait_for("waiting for the writer lease")
        assert f"pid {holder.pid}" in line and p.poll() is None and not path.exists()
        holder.stdin.write("\n")  # the holder finishes
        holder.stdin.flush()
        hout.wait_for("released")
        out, _ = p.communicate(timeout=300)
        assert p.returncode == 0, err.lines
        assert "this run: 4 done" in out
    finally:
        _stop(holder)
        _stop(p)
    _assert_every_point_computed_once(path)


@cluster
@pytest.mark.timeout(300)
def test_sweep_takes_over_the_lease_of_a_killed_client(tmp_path, dask_client):
    path = tmp_path / "s.zarr"
    _tiny_store(path)
    holder, _ = _holder(path, "killed02")
    holder.send_signal(signal.SIGKILL)
    holder.wait(timeout=60)
    said: list[str] = []
    s = run_sweep("tiny", path, client=dask_client, progress=False, log=said.append)
    assert s["counts"]["done"] == 4 and read_lease(path) is None
    assert len(said) == 1 and f"process {holder.pid} on this host is gone" in said[0]
    assert "killed02" in said[0]
    _assert_every_point_computed_once(path)


@cluster
# slow (issue 31: the default suite's time): 27 s; test_sweep_takes_over_the_lease_of_a_killed_client stays in the default suite
@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_killed_sweep_stays_on_record_and_its_lease_is_taken_over(tmp_path, dask_client):
    # 96 points: still running when the first batch is on disk (FLUSH_S, 5 s, after the start).
    # 24 points were too few on a faster host (CI at 1744112): the first batch was the last, and
    # the run's record was complete before the kill reached it
    n = 96
    spec = tmp_path / "s.toml"
    spec.write_text(
        "[axes]\nxi1 = { min = 4.0, max = 12.0, num = 8 }\nxi2 = [0.02, 0.05, 0.1]\n"
        "mu = [1.0, 1.5, 2.0, 2.5]\n[run]\ndelta_max = 1.0\n[solver]\nrefine = 0.5\n"
    )
    path = tmp_path / "s.zarr"
    # its own session, so that the kill below reaches its cluster's processes too
    p = _ripple(
        "sweep", str(spec), "--store", str(path), "--workers", "1", "--no-progress",
        start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + START_S
        while time.monotonic() < deadline and p.poll() is None:  # the first written batch
            try:
                if (zarr.open_group(str(path), mode="r")["status"][:] == DONE).any():
                    break
            except Exception:  # not created yet
                pass
            time.sleep(0.1)
        assert p.poll() is None, "the sweep ended before the kill"
        os.killpg(p.pid, signal.SIGKILL)  # no finally, no flush, no release
        p.wait(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    g = zarr.open_group(str(path), mode="r")
    killed = g.attrs["provenance"]["runs"]
    # the killed run is known from its start; its points name it
    assert len(killed) == 1 and killed[0]["finished"] is None
    kept = g["status"][:] == DONE
    assert set(g["run_id"][:][kept].tolist()) == {killed[0]["run_id"]}
    assert read_lease(path)["run_id"] == killed[0]["run_id"]
    said: list[str] = []
    s = run_sweep(spec, path, client=dask_client, progress=False, log=said.append)
    assert len(said) == 1 and "is gone" in said[0] and killed[0]["run_id"] in said[0]
    assert s["counts"]["done"] == n and s["run_done"] == n - kept.sum()
    g = zarr.open_group(str(path), mode="r")
    runs = g.attrs["provenance"]["runs"]
    assert len(runs) == 2 and runs[0]["run_id"] == killed[0]["run_id"]
    assert runs[0]["finished"] is None and runs[1]["done"] == n - kept.sum()
    assert np.all(g["attempts"][:] == 1)  # the points kept were not recomputed
    assert set(g["run_id"][:].tolist()) <= {r["run_id"] for r in runs}
