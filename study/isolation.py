"""Run calls in a forked child process that the caller can kill: a time limit that holds.

Units contract: seconds (time limits and elapsed times); no physical units.

A point that never returns is usually a compiled loop (numba, LAPACK) that holds the GIL and never
looks at Python's signals, so neither a signal handler nor a watchdog thread in the same process
can stop it.  :class:`Isolated` forks the calling process once (``os.fork``: Linux, macOS); the
child serves calls of one function, one at a time, arguments and results pickled over a pair of
pipes; at a call's deadline the parent kills the child with SIGKILL (the process and whatever loop
it is in end at once) and forks a fresh one for the next call.  A child that dies (a crash in
compiled code, the OOM killer) is replaced the same way.

Why one child for many calls: the child starts as a copy of the worker with the solver's kernels
compiled and its imports done, and it keeps its own warm heap from call to call, as the worker
itself would; a fork per call paid the fork and the copy-on-write of every page the solve touched
each time (measured: ``benchmarks/bench_sweep.py --isolation``).  The child takes none of the
parent's locks (no logging, no Dask) and ends with ``os._exit`` (no atexit handlers, no flushing of
the parent's buffers).  On Linux it is killed when the thread that forked it dies
(``PR_SET_PDEATHSIG``), so a worker that is itself SIGKILLed leaves no orphan solving on.

The pickles go between a process and its own fork, as Dask moves a task's result; nothing pickled
is stored.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import struct
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: Bytes read from a pipe at a time.
READ_CHUNK = 1 << 20
#: A message on the pipes: its length (8 bytes, little-endian), then the pickle.
_HEADER = struct.Struct("<Q")
#: ``prctl`` option: the signal the kernel sends a child when its parent thread dies (Linux).
_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class Outcome:
    """How an isolated call ended.

    ``kind`` is ``"ok"`` (``value`` is the function's return value), ``"error"`` (it raised:
    ``value`` is ``"Type: message"``), ``"timeout"`` (killed at the deadline) or ``"crashed"``
    (the child died without a result: ``value`` says how, e.g. ``"killed by signal 9 (SIGKILL)"``).
    ``elapsed_s`` is the wall time of the call.

    Examples
    --------
    >>> import os
    >>> from study.isolation import call_isolated
    >>> out = call_isolated(int, ("x",), timeout_s=30)
    >>> out.kind, out.value
    ('error', "ValueError: invalid literal for int() with base 10: 'x'")
    >>> out = call_isolated(os._exit, (3,), timeout_s=30)
    >>> out.kind, out.value
    ('crashed', 'exited with status 3 without a result')
    """

    kind: str
    value: Any
    elapsed_s: float


def available() -> bool:
    """Whether this platform can fork (POSIX); elsewhere a time limit cannot be enforced.

    Examples
    --------
    >>> import os
    >>> from study.isolation import available
    >>> available() == hasattr(os, "fork")  # Linux and macOS: True
    True
    """
    return hasattr(os, "fork") and sys.platform != "win32"


def _die_with_parent(parent: int) -> None:
    """In the child: be killed when the parent thread dies (Linux); exit at once if it is gone."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: an orphan ends at its next read (EOF)
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


def _send(fd: int, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        view = view[os.write(fd, view) :]


def _read(fd: int, n: int, deadline: float | None) -> bytes | None:
    """``n`` bytes from ``fd``; None at the deadline; EOFError if the writer is gone."""
    parts, got = [], 0
    while got < n:
        left = None if deadline is None else deadline - time.monotonic()
        if left is not None and left <= 0:
            return None
        ready, _, _ = select.select([fd], [], [], left)
        if ready:
            block = os.read(fd, min(READ_CHUNK, n - got))
            if not block:
                raise EOFError
            parts.append(block)
            got += len(block)
    return b"".join(parts)


def _receive(fd: int, deadline: float | None):
    head = _read(fd, _HEADER.size, deadline)
    if head is None:
        return None, False
    body = _read(fd, _HEADER.unpack(head)[0], deadline)
    return (None, False) if body is None else (pickle.loads(body), True)


def _serve(fn: Callable, requests: int, replies: int, parent: int) -> None:
    """The child's whole life: read a call, answer it, until the parent closes the pipe."""
    code = 0
    try:
        _die_with_parent(parent)
        while True:
            try:
                (args, kwargs), _ = _receive(requests, None)
            except EOFError:  # the parent is done with this child
                break
            try:
                reply = ("ok", fn(*args, **kwargs))
            except BaseException as exc:  # reported to the parent, which decides what it means
                reply = ("error", f"{type(exc).__name__}: {exc}")
            _send(replies, reply)
    except BaseException:  # a broken pipe (parent gone) or an unpicklable value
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


class Isolated:
    """Calls of ``fn`` in a forked child process, each with its own time limit.

    The child is forked at the first call (so it inherits the caller's state as it is then, e.g.
    compiled kernels) and serves the calls after it; a call past its limit kills it, and so does
    :meth:`close`.  Use one per thread: calls on one instance must not overlap.

    Parameters
    ----------
    fn : callable
        What the child runs; its arguments and return values must pickle.

    Examples
    --------
    >>> import time
    >>> from study.isolation import Isolated
    >>> run = Isolated(time.sleep)
    >>> run((0.01,), timeout_s=30).kind, run((60,), timeout_s=0.2).kind, run((0,), timeout_s=30).kind
    ('ok', 'timeout', 'ok')
    >>> run.close()
    """

    def __init__(self, fn: Callable):
        if not available():
            raise RuntimeError("a time limit per point needs os.fork (POSIX); not on this platform")
        self.fn = fn
        self.pid: int | None = None
        self._requests = self._replies = -1

    def _start(self) -> None:
        req_r, req_w = os.pipe()
        rep_r, rep_w = os.pipe()
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:  # pragma: no cover  (the child; coverage does not follow a fork)
            os.close(req_w)
            os.close(rep_r)
            _serve(self.fn, req_r, rep_w, parent)
        os.close(req_r)
        os.close(rep_w)
        self.pid, self._requests, self._replies = pid, req_w, rep_r

    def _end(self, kill: bool) -> int:
        """Close the pipes and reap the child (killed first with ``kill``); its wait status."""
        pid, self.pid = self.pid, None
        os.close(self._requests)
        os.close(self._replies)
        if kill:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        return os.waitpid(pid, 0)[1]

    def __call__(self, args: tuple = (), kwargs: dict | None = None, *, timeout_s=None) -> Outcome:
        """``fn(*args, **kwargs)`` in the child, killed after ``timeout_s`` seconds (None: no limit;
        the call is still isolated from crashes)."""
        t0 = time.monotonic()
        deadline = None if timeout_s is None else t0 + float(timeout_s)
        fresh = self.pid is None
        if fresh:
            self._start()
        request = (args, kwargs or {})
        try:
            _send(self._requests, request)
        except BrokenPipeError:  # the idle child died (e.g. the OOM killer): a new one
            self._end(kill=True)
            if fresh:
                raise
            self._start()
            _send(self._requests, request)
        done = False
        try:
            reply, got = _receive(self._replies, deadline)
            done = True
        except EOFError:  # the child died in the call
            status = self._end(kill=False)
            return Outcome("crashed", _describe(status), time.monotonic() - t0)
        finally:
            if not done and self.pid is not None:  # interrupted: the child must not go on
                self._end(kill=True)
        if not got:
            self._end(kill=True)
            return Outcome("timeout", None, time.monotonic() - t0)
        return Outcome(reply[0], reply[1], time.monotonic() - t0)

    def close(self) -> None:
        """End the child (a no-op if there is none)."""
        if self.pid is not None:
            self._end(kill=True)

    def __del__(self):
        try:
            self.close()
        except Exception:  # at interpreter exit the os module may be half gone
            pass


def call_isolated(
    fn: Callable, args: tuple = (), kwargs: dict | None = None, *, timeout_s: float | None
) -> Outcome:
    """One call of ``fn(*args, **kwargs)`` in a forked child of its own, killed (SIGKILL) after
    ``timeout_s`` seconds (:class:`Isolated` for one call).

    Examples
    --------
    >>> from study.isolation import call_isolated
    >>> call_isolated(sum, ([1, 2, 3],), timeout_s=30).value
    6
    >>> call_isolated(__import__("time").sleep, (60,), timeout_s=0.2).kind
    'timeout'
    """
    run = Isolated(fn)
    try:
        return run(args, kwargs, timeout_s=timeout_s)
    finally:
        run.close()
