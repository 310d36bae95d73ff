"""TEST-ONLY fault injection for the sweep's fault tests: a point that hangs, a point that kills its
worker.  Nothing here runs unless the environment variable :data:`ENV` is set.

Units contract: none (point indices).

``RIPPLE_TEST_FAULTS='{"hang": [5], "kill_worker": [17]}'`` in the environment of the Dask worker
processes (a local cluster's workers inherit the client's environment) makes:

* ``hang``: those point rows spin forever in a compiled loop that holds the GIL and never looks at
  signals (what a hung kernel does), inside the solve: only a process kill stops them (the sweep's
  ``point_timeout_s``, :mod:`study.isolation`);
* ``kill_worker``: those point rows SIGKILL the worker process that runs them, every time (what a
  crash in compiled code, or the OOM killer, does to a worker).

Indices are point rows (smooth references are never touched).  ``tests/test_faults.py`` sets it;
no spec field, flag or default path reads it.
"""

from __future__ import annotations

import json
import os
import signal

#: The environment variable (JSON ``{"hang": [...], "kill_worker": [...]}``).
ENV = "RIPPLE_TEST_FAULTS"


def _plan() -> dict:
    raw = os.environ.get(ENV)
    return json.loads(raw) if raw else {}


def _spin(x: float) -> float:
    """A compiled loop that never ends and never releases the GIL."""
    import numba

    @numba.njit(cache=False)
    def spin(v):
        while v >= 0.0:  # v only grows (to inf, and inf + 1 >= 0): never false
            v += 1.0
        return v

    return spin(x)


def before_solve(kind: str, index: int) -> None:
    """In the worker process, before the point's solve: ``kill_worker`` points SIGKILL it.

    Examples
    --------
    Inert for a row not listed, and for smooth references (their indices are another table's):

    >>> import os
    >>> from unittest import mock
    >>> from study.faults import ENV, before_solve
    >>> with mock.patch.dict(os.environ, {ENV: '{"kill_worker": [17]}'}):
    ...     before_solve("point", 3), before_solve("smooth", 17)
    (None, None)
    """
    if kind == "point" and int(index) in _plan().get("kill_worker", ()):
        os.kill(os.getpid(), signal.SIGKILL)


def in_solve(kind: str, index: int) -> None:
    """Where the solve runs (the isolated child, or the worker): ``hang`` points never return.

    Examples
    --------
    A listed row spins until its process is killed (:mod:`study.isolation`); others return.  The
    spin compiles in the child, and numba refuses a compile whose ``NUMBA_NUM_THREADS`` differs
    from the running pool's (a sweep's workers have both at 1): the example states the pool's.

    >>> import os
    >>> from unittest import mock
    >>> import numba
    >>> from study.faults import ENV, in_solve
    >>> from study.isolation import call_isolated
    >>> env = {ENV: '{"hang": [5]}', "NUMBA_NUM_THREADS": str(numba.config.NUMBA_NUM_THREADS)}
    >>> with mock.patch.dict(os.environ, env):
    ...     in_solve("point", 4), call_isolated(in_solve, ("point", 5), timeout_s=0.5).kind
    (None, 'timeout')
    """
    if kind == "point" and int(index) in _plan().get("hang", ()):
        _spin(0.0)
