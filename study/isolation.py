"""Run one call in a forked child process that the caller can kill: a time limit that holds.

Units contract: seconds (time limits and elapsed times); no physical units.

A point that never returns is usually a compiled loop (numba, LAPACK) that holds the GIL and never
looks at Python's signals, so neither a signal handler nor a watchdog thread in the same process
can stop it.  :func:`call_isolated` forks the calling process (Linux/macOS: ``os.fork``), runs the
function in the child, reads its pickled return value from a pipe and, at the deadline, kills the
child with SIGKILL: the process and whatever loop it is in end at once, and the caller (a Dask
worker) goes on with its next task.

Why fork: the child starts as a copy of the worker with the solver's kernels already compiled and
its imports done, so a call costs the fork and the copy-on-write of the pages the solve touches
(measured in ``benchmarks/bench_sweep.py isolation``), not a fresh interpreter (~2 s to import
and load numba's cache).  The child only computes and writes to its pipe: it takes none of the
parent's locks (no logging, no Dask), and it ends with ``os._exit`` (no atexit handlers, no
flushing of the parent's buffers).  On Linux the child is also killed when the thread that forked
it dies (``PR_SET_PDEATHSIG``), so a worker that is itself SIGKILLed leaves no orphan solving on.

The pickled value goes from the child to its parent over a pipe, as Dask moves a task's result;
nothing pickled is stored.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: Bytes read from the child's pipe at a time.
READ_CHUNK = 1 << 20
#: ``prctl`` option: the signal the kernel sends a child when its parent thread dies (Linux).
_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class Outcome:
    """How an isolated call ended.

    ``kind`` is ``"ok"`` (``value`` is the function's return value), ``"error"`` (it raised:
    ``value`` is ``"Type: message"``), ``"timeout"`` (killed at the deadline) or ``"crashed"``
    (the child died without a result: ``value`` says how, e.g. ``"killed by signal 9 (SIGKILL)"``).
    ``elapsed_s`` is the wall time from the fork to the end.
    """

    kind: str
    value: Any
    elapsed_s: float


def available() -> bool:
    """Whether this platform can fork (POSIX); elsewhere a time limit cannot be enforced."""
    return hasattr(os, "fork") and sys.platform != "win32"


def _die_with_parent(parent: int) -> None:
    """In the child: be killed when the parent thread dies (Linux); exit at once if it is gone."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: an orphan then finishes its call and exits
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


def _child(fn: Callable, args: tuple, kwargs: dict, fd: int, parent: int) -> None:
    """The child's whole life: call, pickle the outcome into the pipe, ``os._exit``."""
    code = 0
    try:
        _die_with_parent(parent)
        try:
            payload = pickle.dumps(("ok", fn(*args, **kwargs)), protocol=pickle.HIGHEST_PROTOCOL)
        except BaseException as exc:  # reported to the parent, which decides what it means
            payload = pickle.dumps(("error", f"{type(exc).__name__}: {exc}"))
        view = memoryview(payload)
        while view:
            view = view[os.write(fd, view) :]
    except BaseException:  # a broken pipe (parent gone) or an unpicklable value: no result
        code = 1
    finally:
        os._exit(code)


def _describe(status: int) -> str:
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = "?"
        return f"killed by signal {sig} ({name})"
    return f"exited with status {os.waitstatus_to_exitcode(status)} without a result"


def call_isolated(
    fn: Callable, args: tuple = (), kwargs: dict | None = None, *, timeout_s: float | None
) -> Outcome:
    """``fn(*args, **kwargs)`` in a forked child, killed (SIGKILL) after ``timeout_s`` seconds.

    Parameters
    ----------
    fn : callable
        Runs in the child; its return value must pickle.
    args, kwargs
        Its arguments (inherited by the fork: they are not pickled).
    timeout_s : float or None
        The time limit from the fork (None: no limit, the call is still isolated from crashes).

    Returns
    -------
    Outcome

    Raises
    ------
    RuntimeError
        This platform cannot fork (see :func:`available`).

    Examples
    --------
    >>> from study.isolation import call_isolated
    >>> call_isolated(sum, ([1, 2, 3],), timeout_s=30).value
    6
    >>> call_isolated(__import__("time").sleep, (60,), timeout_s=0.2).kind
    'timeout'
    """
    if not available():
        raise RuntimeError("a time limit per point needs os.fork (POSIX); not on this platform")
    parent = os.getpid()
    r, w = os.pipe()
    t0 = time.monotonic()
    pid = os.fork()
    if pid == 0:  # pragma: no cover  (the child; coverage does not follow a fork)
        os.close(r)
        _child(fn, args, kwargs or {}, w, parent)
    os.close(w)
    chunks: list[bytes] = []
    reaped = False
    try:
        deadline = None if timeout_s is None else t0 + float(timeout_s)
        while True:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                reaped = True
                return Outcome("timeout", None, time.monotonic() - t0)
            ready, _, _ = select.select([r], [], [], left)
            if ready:
                block = os.read(r, READ_CHUNK)
                if not block:  # the child closed its end: it has written all it will
                    break
                chunks.append(block)
        _, status = os.waitpid(pid, 0)
        reaped = True
        elapsed = time.monotonic() - t0
        if os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0 and chunks:
            kind, value = pickle.loads(b"".join(chunks))
            return Outcome(kind, value, elapsed)
        return Outcome("crashed", _describe(status), elapsed)
    finally:
        os.close(r)
        if not reaped:  # the caller was interrupted: the child must not outlive the call
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
