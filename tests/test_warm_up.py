"""The numba kernels compile once per host, not once per worker at the same time
(:func:`study.workers.warm_up`).

Each check runs fresh interpreters (a process's warm-up happens once); the cold-cache test
compiles for real into a temporary ``NUMBA_CACHE_DIR`` (~10 s of one core) and is marked slow.
"""

from __future__ import annotations

import fcntl
import json
import os
import subprocess
import sys
import time

import pytest

from study.workers import compile_lock_path

#: A worker process's first task as far as the kernels go: warm up, then report.
CHILD = """
import json, resource, sys, time
from study.workers import warm_up
first = warm_up()
second = warm_up()
ru = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"first": first, "second": second, "done_at": time.time(),
                  "cpu_s": ru.ru_utime + ru.ru_stime}))
"""


def _start(env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", CHILD],
        env={**os.environ, **(env or {})},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _result(proc: subprocess.Popen, timeout: float = 300) -> dict:
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out.strip().splitlines()[-1])


def test_warm_up_runs_once_per_process():
    res = _result(_start())
    assert res["first"] > 0.0 and res["second"] == 0.0


# slow (issue 31, the default suite's time on 2 cores: 4.1 s, two processes; CI runs -m slow too)
@pytest.mark.slow
def test_a_process_waits_while_another_holds_the_compile_lock():
    # this process plays the compiling worker: the child must not finish its warm-up before we
    # let go (it then loads the cache, warm here)
    fd = os.open(compile_lock_path(), os.O_RDONLY | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        child = _start()
        time.sleep(3.0)
        assert child.poll() is None, "the child finished while the lock was held"
        released_at = time.time()
    finally:
        os.close(fd)  # releases the lock
    res = _result(child)
    assert res["done_at"] >= released_at
    assert res["second"] == 0.0


@pytest.mark.slow
def test_cold_cache_compiles_in_one_process_only(tmp_path):
    # Two fresh processes on an empty numba cache, started together: one compiles (seconds of
    # CPU), the other waits and loads what it wrote.  Without the lock both compiled (measured:
    # 22.8 s of CPU for the tiny sweep's two workers against 16.6 s with it).
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    procs = [_start(env), _start(env)]
    cpu = sorted(_result(p)["cpu_s"] for p in procs)
    assert any((tmp_path / "numba-cache").rglob("*.nbi")), "nothing was cached"
    # the waiter pays its imports and a cache load; the compiler that plus the compilation
    assert cpu[1] > 2.0 * cpu[0], f"both processes look like they compiled: CPU {cpu} s"
