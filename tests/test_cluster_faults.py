"""Real ``dask scheduler`` / ``dask worker`` processes on 127.0.0.1 (issue 30): a cluster that lets in
only clients with a certificate of its CA (TLS, docs/cluster.md), and a scheduler that dies
mid-sweep.

The certificates are made here with the ``openssl`` command line (a CA, one certificate for the
cluster's processes, one for the client, and a rogue CA's client certificate).  Skipped where the
dask or openssl command lines are missing.
"""

from __future__ import annotations

import os
import signal
import socket
import ssl
import subprocess
import sys
import time

import numpy as np
import pytest
import zarr
from cluster_helpers import DASK, OPENSSL, ROOT, Processes, free_port, make_certificates, stop

from solver.status import SCHEDULER_LOST
from solver.threads import THREAD_ENV
from study.spec import load_preset
from study.store import DONE, PENDING, open_store, store_summary

pytestmark = [
    pytest.mark.cluster,
    pytest.mark.skipif(DASK is None, reason="the dask command line is missing"),
]
#: Dask's connect timeout for the refused clients: a refused TLS handshake is retried until it
#: runs out (30 s by default), and a refusal needs no more than a few tries on loopback.
REFUSED_CONNECT = "5s"


def _env(**extra) -> dict:
    env = {**os.environ, **THREAD_ENV, **extra}
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    return env


def _ripple(args: list[str], env: dict, timeout: float = 300) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "study.cli", *args, "--no-progress"]
    return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def tls_cluster(tmp_path_factory):
    """(address, certificate paths): a TLS scheduler and one worker, as docs/cluster.md starts them."""
    if OPENSSL is None:
        pytest.skip("the openssl command line is missing (it makes the test certificates)")
    tmp = tmp_path_factory.mktemp("tls")
    certs = make_certificates(tmp)
    tls = ["--tls-ca-file", str(certs["ca"]), "--tls-cert", str(certs["node_cert"])]
    tls += ["--tls-key", str(certs["node_key"])]
    procs = Processes(tmp, _env())
    try:
        addr = procs.scheduler(
            tmp / "scheduler.json", "--protocol", "tls", "--host", "127.0.0.1", "--port", "0", *tls
        )
        assert addr.startswith("tls://127.0.0.1:")
        procs.start(
            [DASK, "worker", addr, "--nworkers", "1", "--nthreads", "1", "--no-dashboard", *tls],
            "worker",
        )
        from distributed import Client

        from study.sweep import security

        sec = security(str(certs["ca"]), str(certs["client_cert"]), str(certs["client_key"]))
        with Client(addr, security=sec, timeout=60) as client:
            procs.wait("worker", lambda: len(client.nthreads()) == 1)
        yield addr, certs
    finally:
        procs.stop_all()


# slow (issue 31, the default suite's time): a TLS cluster started and swept, 22 s on 2 cores
@pytest.mark.slow
@pytest.mark.timeout(300)
def test_tls_cluster_runs_a_sweep_for_its_client_and_refuses_others(tls_cluster, tmp_path):
    addr, c = tls_cluster
    store = tmp_path / "tls.zarr"
    base = ["sweep", "--preset", "tiny", "--store", str(store), "--scheduler", addr]
    good = ["--tls-ca-file", str(c["ca"]), "--tls-cert", str(c["client_cert"])]
    good += ["--tls-key", str(c["client_key"])]
    ok = _ripple([*base, *good], _env())
    assert ok.returncode == 0, ok.stderr[-3000:]
    n = load_preset("tiny").n_points
    assert [str(s) for s in open_store(store, grid=False)["status"].values] == ["done"] * n
    assert store_summary(store)["provenance"]["runs"][-1]["scheduler"] == addr

    refused = _env(DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=REFUSED_CONNECT)
    # a certificate the cluster's CA did not sign: the scheduler refuses the handshake
    rogue = ["--tls-ca-file", str(c["ca"]), "--tls-cert", str(c["rogue_cert"])]
    rogue += ["--tls-key", str(c["rogue_key"])]
    for args in (rogue,):
        bad = _ripple(["sweep", "--preset", "tiny", "--store", str(tmp_path / "no.zarr"),
                       "--scheduler", addr, *args], refused)  # fmt: skip
        assert bad.returncode == 2, bad.stderr[-2000:]
        line = bad.stderr.strip().splitlines()[-1]
        assert line.startswith(f"ripple sweep: error: --scheduler {addr}: no connection"), line
        # nothing ran: the store (made before the client connects) holds every point pending
        assert store_summary(tmp_path / "no.zarr")["counts"]["pending"] == n
    # no certificate at all: refused before connecting, naming the flags
    bare = _ripple(["sweep", "--preset", "tiny", "--store", str(tmp_path / "x.zarr"),
                    "--scheduler", addr], refused)  # fmt: skip
    assert bare.returncode == 2 and "--tls-ca-file, --tls-cert and --tls-key" in bare.stderr
    # and the scheduler itself refuses a TLS client that shows no certificate (Dask's own
    # Security cannot even be built that way: a raw TLS socket that trusts the CA and sends none)
    host, port = addr.removeprefix("tls://").rsplit(":", 1)
    ctx = ssl.create_default_context(cafile=str(c["ca"]))
    ctx.check_hostname = False  # as Dask's TLS: the CA is the check, not the host name
    with socket.create_connection((host, int(port)), timeout=10) as raw:
        try:
            with ctx.wrap_socket(raw) as conn:
                conn.sendall(b"\0" * 8)
                reply = conn.recv(1)  # TLS 1.3: the server's refusal arrives as an alert here
        except (ssl.SSLError, ConnectionResetError) as exc:
            reply = exc
    assert reply == b"" or isinstance(reply, OSError), reply


# slow (issue 31, the default suite's time on 2 cores: 4.7 s with its TLS cluster; CI runs -m slow too)
@pytest.mark.slow
@pytest.mark.timeout(300)
def test_tls_settings_from_dasks_configuration(tls_cluster, tmp_path):
    """The same sweep with the client's TLS files in a Dask config file instead of flags."""
    addr, c = tls_cluster
    conf = tmp_path / "dask-config"
    conf.mkdir()
    (conf / "tls.yaml").write_text(
        "distributed:\n  comm:\n    require-encryption: true\n    tls:\n"
        f"      ca-file: {c['ca']}\n      client:\n        cert: {c['client_cert']}\n"
        f"        key: {c['client_key']}\n"
    )
    store = tmp_path / "conf.zarr"
    res = _ripple(["sweep", "--preset", "tiny", "--store", str(store), "--scheduler", addr],
                  _env(DASK_CONFIG=str(conf)))  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    assert store_summary(store)["counts"]["pending"] == 0


# slow (issue 31: the default suite's time): 45 s; the TLS cluster tests of this file and the full-disk stop of test_faults.py stay in the default suite
@pytest.mark.slow
@pytest.mark.timeout(420)
def test_a_lost_scheduler_stops_the_sweep_in_one_line_and_the_same_command_resumes(tmp_path):
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    # 160 points of ~0.1-0.2 s on one worker: the first batch is written after 5 s (FLUSH_S),
    # the kill follows it, and seconds of the sweep are still to go (80 points left only 6 of
    # them on a faster host, 2026-12-24: too close to the end)
    n = 160
    spec = tmp_path / "eighty.toml"
    spec.write_text(
        "[axes]\nxi1 = { min = 3.0, max = 8.0, num = 20 }\nxi2 = [0.0, 0.02, 0.05, 0.08]\n"
        "mu = [1.0, 1.5]\n[solver]\nrefine = 0.5\n"
    )
    store = tmp_path / "lost.zarr"
    cmd = ["sweep", str(spec), "--store", str(store), "--scheduler", addr]
    procs = Processes(tmp_path, _env())

    def cluster():
        procs.scheduler(tmp_path / "s.json", "--host", "127.0.0.1", "--port", str(port))
        s = procs.procs[-1]
        w = procs.start([DASK, "worker", addr, "--nworkers", "1", "--nthreads", "1",
                         "--no-dashboard"], "worker")  # fmt: skip
        from distributed import Client

        with Client(addr, timeout=60) as client:
            procs.wait("worker", lambda: len(client.nthreads()) == 1)
        return s, w

    try:
        sched, worker = cluster()
        run = subprocess.Popen(
            [sys.executable, "-m", "study.cli", *cmd, "--no-progress"],
            cwd=ROOT,
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        try:
            # wait until some points are on disk, then kill the scheduler
            t0 = time.monotonic()
            while time.monotonic() - t0 < 240:
                try:
                    if np.sum(zarr.open_group(str(store), mode="r")["status"][:] == DONE) >= 4:
                        break
                except Exception:  # the store is still being created
                    pass
                assert run.poll() is None, run.stderr.read()[-3000:]
                time.sleep(0.2)
            stop(sched, signal.SIGKILL)
            t_kill = time.monotonic()
            _out, err = run.communicate(timeout=120)
            t_exit = time.monotonic() - t_kill
        finally:
            stop(run)
        last = err.strip().splitlines()[-1]
        assert run.returncode == 3, err[-3000:]
        assert last.startswith(f"ripple sweep: stopped ({SCHEDULER_LOST}): lost the Dask scheduler")
        status = zarr.open_group(str(store), mode="r")["status"][:]
        done = status == DONE
        assert f"{done.sum()} of {n} points safely stored" in last
        assert "rerun the same command" in last
        assert 0 < done.sum() < n and np.all(status[~done] == PENDING)
        # and it is the one line: Dask's own reconnect traceback is not shown
        assert len(err.strip().splitlines()) == 1, err[-3000:]
        runs = store_summary(store)["provenance"]["runs"]
        assert runs[-1]["stopped"] == SCHEDULER_LOST
        before = zarr.open_group(str(store), mode="r")["run_id"][:]
        print(f"\nscheduler lost: the client stopped {t_exit:.1f} s after the kill, "
              f"{done.sum()} of {n} points stored")  # fmt: skip
        # the same command against the scheduler restarted at the same address
        stop(worker)
        cluster()
        res = _ripple(cmd, _env())
        assert res.returncode == 0, res.stderr[-3000:]
        after = zarr.open_group(str(store), mode="r")
        assert np.all(after["status"][:] == DONE) and after["attempts"][:].tolist() == [1] * n
        np.testing.assert_array_equal(after["run_id"][:][done], before[done])
    finally:
        procs.stop_all()
