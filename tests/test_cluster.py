"""docs/cluster.md run for real: ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1,
``ripple sweep --scheduler`` against them.

The page's Dask config block is written to a temporary ``DASK_CONFIG``; one ``dask worker`` runs
two single-threaded worker processes (the page's thread variables in its environment).  The tiny
preset is swept from a separate ``ripple`` process; the store's records must name those worker
processes, and the workers must run with the page's environment (one thread, no
``MALLOC_TRIM_THRESHOLD_``, profiler off).  ~15 s on 2 cores.  Skipped where the dask command line
is missing.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest
from cluster_helpers import DASK, ROOT, START_TIMEOUT_S, Processes

from solver.threads import THREAD_ENV
from study.spec import load_preset
from study.store import open_store, store_summary
from study.workers import worker_info

PAGE = (ROOT / "docs" / "cluster.md").read_text()

pytestmark = [
    pytest.mark.cluster,
    pytest.mark.skipif(
        DASK is None, reason="the dask command line (dask scheduler/worker) is missing"
    ),
]


def page_config() -> str:
    """The YAML the page writes to ~/.config/dask/ripple.yaml."""
    m = re.search(r"cat > ~/.config/dask/ripple.yaml <<'EOF'\n(.*?)\nEOF\n", PAGE, re.S)
    assert m, "docs/cluster.md lost its Dask config block"
    return m.group(1) + "\n"


@pytest.fixture(scope="module")
def external_cluster(tmp_path_factory):
    """(address, worker pids): a scheduler and a two-process worker, as the page starts them."""
    from distributed import Client

    tmp = tmp_path_factory.mktemp("cluster")
    (tmp / "dask-config").mkdir()
    (tmp / "dask-config" / "ripple.yaml").write_text(page_config())
    env = {**os.environ, "DASK_CONFIG": str(tmp / "dask-config"), **THREAD_ENV}
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    procs = Processes(tmp, env)
    try:
        addr = procs.scheduler(tmp / "scheduler.json", "--host", "127.0.0.1", "--port", "0")
        cmd = "--nworkers 2 --nthreads 1 --no-dashboard --host 127.0.0.1"
        procs.start([DASK, "worker", addr, *cmd.split()], "worker")
        with Client(addr, timeout=START_TIMEOUT_S) as client:
            procs.wait("workers", lambda: len(client.nthreads()) == 2)
            pids = client.run(os.getpid)
        yield addr, pids
    finally:
        procs.stop_all()


# slow (issue 31, the default suite's time on 2 cores: 4.5 s with its cluster; CI runs -m slow too)
@pytest.mark.slow
def test_sweep_on_an_external_cluster(external_cluster, tmp_path):
    from distributed import Client

    addr, pids = external_cluster
    store = tmp_path / "ext.zarr"
    cmd = [sys.executable, "-m", "study.cli", "sweep", "--preset", "tiny", "--store", str(store)]
    proc = subprocess.run(
        [*cmd, "--scheduler", addr, "--no-progress"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "2 workers" in proc.stdout
    spec = load_preset("tiny")
    ds = open_store(store, grid=False)
    status = [str(s) for s in np.asarray(ds["status"].values).ravel()]
    assert status == ["done"] * spec.n_points
    # every point ran on one of the external worker processes (host:pid), none in the client
    ran_on = {int(str(w).rsplit(":", 1)[1]) for w in np.asarray(ds["worker"].values).ravel()}
    assert ran_on <= set(pids.values()) and ran_on
    summary = store_summary(store)
    assert summary["provenance"]["runs"][-1]["scheduler"] == addr
    assert summary["provenance"]["runs"][-1]["workers"] == 2
    # the cluster is left running, as found
    with Client(addr, timeout=30) as client:
        assert len(client.nthreads()) == 2


def test_workers_run_with_the_pages_environment(external_cluster):
    from distributed import Client

    addr, _ = external_cluster
    with Client(addr, timeout=30) as client:
        assert sorted(client.nthreads().values()) == [1, 1]  # one solver thread per process
        # (lambdas travel by value; this module is not importable on the workers)
        info = client.run(worker_info)
        trim = client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
        profile = client.run(
            lambda: __import__("dask").config.get("distributed.worker.profile.enabled")
        )
    assert len(info) == 2
    assert all(i["env"] == THREAD_ENV for i in info.values())
    assert set(trim.values()) == {None} and set(profile.values()) == {False}
