"""The writer lease of a study store: one process writes a store at a time.

Every command and API call that writes a store (``run_sweep`` with or without ``retry_failed``,
``extend_sweep``, ``refine``) first takes the lease with :func:`acquire`; readers never need it.

The lease is a small JSON file **beside** the store, ``<store>.lease`` (e.g. ``s.zarr.lease``
next to ``s.zarr``): outside the Zarr hierarchy, so zarr and xarray never list it, and it can be
taken before the store exists (two sweeps racing to create a new store).  Its fields:

``format``, ``store``, ``host``, ``pid``, ``pid_start`` (the process's start time in clock ticks
since boot, from ``/proc``, to tell a reused process id from the holder; null off Linux), ``user``,
``run_id``, ``command``, ``started``, ``refreshed`` (UTC ISO), ``refreshed_unix`` (seconds),
``refresh_s``, ``stale_after_s`` and ``nonce`` (random, names this one tenure of the lease).

Primitive: the record is written to a private temporary file and published with ``os.link`` to
the lease name, which fails if the name exists.  That is the creation the NFS client guarantees
atomic (exclusive ``open(O_CREAT | O_EXCL)`` is atomic on NFSv3+ only; ``link`` on every
version), and the record is whole the moment it appears, so a reader never sees a half-written
lease.  A lost reply to ``link`` on NFS is recognised by the temporary file's link count.  Where
hard links are not supported (some FUSE or SMB mounts) the fallback is ``O_CREAT | O_EXCL``.
No ``flock``/``fcntl`` lock is involved: on NFS those depend on the lock daemon (NFSv3) or on
leases the server may revoke, are invisible to ``ripple status`` on another host, and hold no
record of who holds them.

Liveness: a thread of the holder rewrites the record every :data:`REFRESH_S` seconds (temporary
file, then ``os.replace``), after checking that the lease is still its own.  A lease is **stale**

* on the same host (its ``host`` is this host's name): when its process is gone (or the process id
  now belongs to a process started at another time); a live process on this host is never
  overtaken, however late its refresh;
* from another host (a shared filesystem): when it has not been refreshed for
  :data:`STALE_S` seconds by this host's clock (clocks must agree to well within that; NTP does).

A stale lease is taken over with a message: it is renamed away (only one contender's rename can
succeed) and the record that was renamed is compared with the one judged stale; a fresh lease
moved by mistake is put back.  A holder that finds its lease gone or replaced (it was paused for
longer than :data:`STALE_S`, e.g. a suspended job on another host) marks it lost, and its next
store write raises :class:`LeaseLost` instead of writing.

No units (times are seconds and UTC ISO strings).  Standard library only: the CLI imports
:class:`LeaseError` at its start.
"""

from __future__ import annotations

import contextlib
import errno
import getpass
import json
import os
import socket
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from study.store.lease_record import (
    STALE_S,
    describe,
    is_stale,
    lease_path,
    proc_start,
    read_lease,
    read_lease_file,
)
from study.store.provenance import now_iso

#: Seconds between refreshes of a held lease.
REFRESH_S = 15.0
#: Seconds between looks at the lease while waiting for it (``wait=True``).
POLL_S = 1.0
FORMAT = "ripple-lease/1"

__all__ = [
    "POLL_S",
    "REFRESH_S",
    "STALE_S",
    "Lease",
    "LeaseError",
    "LeaseHeld",
    "LeaseLost",
    "acquire",
    "describe",
    "is_stale",
    "lease_path",
    "read_lease",
]


class LeaseError(RuntimeError):
    """Base of the lease errors (the CLI ends with exit status 2 and one line).

    Examples
    --------
    >>> issubclass(LeaseHeld, LeaseError), issubclass(LeaseLost, LeaseError)
    (True, True)
    """


class LeaseHeld(LeaseError):
    """Another live process holds the store's writer lease."""


class LeaseLost(LeaseError):
    """This process's lease was taken over; it must not write the store any more."""


def _fsync_write(path: Path, data: bytes, flags: int) -> None:
    fd = os.open(path, flags, 0o644)
    try:
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)


def _tmp_name(path: Path, tag: str) -> Path:
    return path.with_name(
        f".{path.name}.{tag}.{socket.gethostname()}.{os.getpid()}.{uuid.uuid4().hex[:8]}"
    )


def _publish(path: Path, data: bytes) -> bool:
    """Create ``path`` holding ``data`` if it does not exist; False if it does (atomic)."""
    tmp = _tmp_name(path, "new")
    _fsync_write(tmp, data, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
    try:
        try:
            os.link(tmp, path)
            return True
        except FileExistsError:
            return False
        except OSError as exc:
            if exc.errno in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
                return _publish_excl(path, data)  # no hard links here
            # NFS: the link may have been made and only the reply lost
            if os.stat(tmp).st_nlink == 2:
                return True
            raise
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _publish_excl(path: Path, data: bytes) -> bool:
    try:
        _fsync_write(path, data, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
    except FileExistsError:
        return False
    return True


def _replace(path: Path, data: bytes) -> None:
    tmp = _tmp_name(path, "refresh")
    _fsync_write(tmp, data, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
    os.replace(tmp, path)


def _break(path: Path, judged: dict) -> None:
    """Remove the stale lease ``judged`` unless someone replaced it meanwhile."""
    aside = _tmp_name(path, "stale")
    try:
        os.rename(path, aside)  # of several contenders, one rename succeeds
    except FileNotFoundError:
        return  # another contender broke it first
    try:
        try:
            moved = json.loads(aside.read_text())
        except ValueError:
            moved = {}
        if moved.get("nonce") != judged.get("nonce"):
            # between our look and our rename a new holder took the lease: give it back
            with contextlib.suppress(FileExistsError):
                os.link(aside, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(aside)


#: Leases held by this process: resolved lease path -> Lease (reentrant for the owning thread).
_HELD: dict[Path, Lease] = {}
_HELD_LOCK = threading.Lock()


class Lease:
    """A held writer lease: refreshed by a thread until :meth:`release`.

    Use :func:`acquire` to get one; ``with acquire(...) as lease:`` releases it at the end.

    Examples
    --------
    Taken by :func:`acquire` (or :func:`held`); refreshed and checked while the writer works:

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp, held(Path(tmp) / "s.zarr", run_id="r1", command="sweep") as lease:
    ...     lease.check(); lease.run_id
    'r1'
    """

    def __init__(self, path: Path, record: dict, refresh_s: float):
        self.path = path
        self.record = record
        self.refresh_s = refresh_s
        self.lost: str | None = None
        self._depth = 1
        self._owner = threading.get_ident()
        self._stop = threading.Event()
        self._io = threading.Lock()
        self._thread = threading.Thread(target=self._beat, name=f"lease-{path.name}", daemon=True)
        self._thread.start()

    # --- liveness ------------------------------------------------------------------------------
    def _beat(self) -> None:
        while not self._stop.wait(self.refresh_s):
            try:
                self.refresh()
            except OSError:  # a filesystem hiccup: try again next period (the lease has slack)
                pass
            if self.lost:
                return

    def refresh(self, **fields: Any) -> None:
        """Rewrite the record with a new refresh time (and ``fields``), if it is still ours."""
        with self._io:
            if self.lost:
                return
            cur = read_lease_file(self.path)
            if cur is None or cur.get("nonce") != self.record["nonce"]:
                self.lost = (
                    "the lease file was removed"
                    if cur is None
                    else f"it was taken over by {describe(cur)}"
                )
                return
            t = time.time()
            self.record.update(fields, refreshed=now_iso(t), refreshed_unix=t)
            _replace(self.path, json.dumps(self.record, indent=1).encode())

    def check(self) -> None:
        """Raise :class:`LeaseLost` if the lease is no longer this process's (no I/O)."""
        if self.lost:
            raise LeaseLost(
                f"the writer lease {self.path} was lost ({self.lost}); this run stops writing. "
                "Resume with the same command once the other writer is done."
            )

    @property
    def run_id(self) -> str:
        return str(self.record.get("run_id"))

    def set_run(self, run_id: str, command: str | None = None) -> None:
        """Name the run now writing under this lease (shown by ``ripple status``)."""
        self.refresh(run_id=run_id, **({"command": command} if command else {}))
        self.check()

    # --- end -----------------------------------------------------------------------------------
    def release(self) -> None:
        """Give the lease up (nested holders: the outermost release does)."""
        with _HELD_LOCK:
            self._depth -= 1
            if self._depth > 0:
                return
            _HELD.pop(self.path, None)
        self._stop.set()
        self._thread.join(timeout=5)
        with self._io:
            cur = read_lease_file(self.path)
            if cur is not None and cur.get("nonce") == self.record["nonce"]:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self.path)

    def __enter__(self) -> Lease:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def _record(store: Path, run_id: str, command: str, refresh_s: float, stale_s: float) -> dict:
    t = time.time()
    try:
        user = getpass.getuser()
    except Exception:  # no name for this uid (containers)
        user = str(os.getuid())
    return {
        "format": FORMAT,
        "store": str(store),
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "pid_start": proc_start(os.getpid()),
        "user": user,
        "run_id": run_id,
        "command": command,
        "started": now_iso(t),
        "refreshed": now_iso(t),
        "refreshed_unix": t,
        "refresh_s": refresh_s,
        "stale_after_s": stale_s,
        "nonce": uuid.uuid4().hex,
    }


def acquire(
    store: str | Path,
    *,
    run_id: str,
    command: str,
    wait: bool | float = False,
    log: Callable[[str], None] | None = None,
    refresh_s: float = REFRESH_S,
    stale_s: float = STALE_S,
    poll_s: float = POLL_S,
) -> Lease:
    """Take the writer lease of ``store`` (which need not exist yet).

    Parameters
    ----------
    store : str or Path
        The store directory; the lease is ``<store>.lease`` beside it (:func:`lease_path`).
    run_id : str
        The run that will write (recorded, shown to a refused writer and by ``ripple status``).
    command : str
        What writes (``sweep``, ``retry-failed``, ``extend``, ``refine``).
    wait : bool or float
        False: refuse at once if a live writer holds the lease.  True: wait until it is released
        or goes stale.  A number: wait at most that many seconds.
    log : callable, optional
        Receives one line when a stale lease is taken over and when waiting starts.
    refresh_s, stale_s : float
        Refresh period of this lease and the staleness time it announces to other hosts.
    poll_s : float
        Seconds between looks while waiting.

    Returns
    -------
    Lease
        Held and refreshed until :meth:`Lease.release`.  If this thread already holds the lease
        of ``store``, the same lease (released by the outermost holder).

    Raises
    ------
    LeaseHeld
        A live writer holds the lease (at once, or after ``wait`` seconds).
    ValueError
        ``wait`` negative, ``refresh_s`` or ``stale_s`` not positive, or ``stale_s`` not above
        ``refresh_s``.

    Examples
    --------
    >>> import tempfile
    >>> tmp = tempfile.TemporaryDirectory()
    >>> store = Path(tmp.name) / "s.zarr"
    >>> lease = acquire(store, run_id="r1", command="sweep")
    >>> read_lease(store)["run_id"], lease.release(), read_lease(store)
    ('r1', None, None)
    """
    if isinstance(wait, bool):
        timeout = float("inf") if wait else 0.0
    else:
        timeout = float(wait)
        if not timeout >= 0:
            raise ValueError(f"wait = {wait!r} must be True, False or seconds >= 0")
    if not (refresh_s > 0 and stale_s > refresh_s):
        raise ValueError(
            f"refresh_s = {refresh_s!r}, stale_s = {stale_s!r}: need 0 < refresh_s < stale_s"
        )
    store = Path(store)
    path = lease_path(store)
    with _HELD_LOCK:
        held = _HELD.get(path)
        if held is not None and held._owner == threading.get_ident() and not held.lost:
            held._depth += 1
            return held
    path.parent.mkdir(parents=True, exist_ok=True)
    deadline = time.monotonic() + timeout
    said_wait = False
    unreadable_since: float | None = None
    while True:
        rec = _record(store, run_id, command, refresh_s, stale_s)
        if _publish(path, json.dumps(rec, indent=1).encode()):
            lease = Lease(path, rec, refresh_s)
            with _HELD_LOCK:
                _HELD[path] = lease
            return lease
        holder = read_lease_file(path)
        if holder is None:
            # gone since our try (released: try again), or an O_EXCL create not yet written;
            # a file that stays unreadable past the staleness time is debris of a crash
            if path.exists():
                unreadable_since = unreadable_since or time.monotonic()
                if time.monotonic() - unreadable_since > stale_s:
                    _break(path, {})
                    continue
                time.sleep(min(poll_s, 0.1))
            continue
        unreadable_since = None
        if holder.get("pid") == os.getpid() and holder.get("host") == socket.gethostname():
            with _HELD_LOCK:
                mine = _HELD.get(path)
            if mine is not None and mine.record.get("nonce") == holder.get("nonce"):
                why = "by another thread of this process"
            else:
                why = None
            stale = None if why else "left by this process and no longer held"
        else:
            why = None
            stale = is_stale(holder)
        if stale:
            if log:
                log(f"taking over the stale writer lease of {store} ({stale}): {describe(holder)}")
            _break(path, holder)
            continue
        if time.monotonic() >= deadline:
            msg = f"{store} is being written by {describe(holder)}" + (f" {why}" if why else "")
            if timeout > 0:
                msg += f"; gave up after waiting {timeout:.0f} s"
            else:
                msg += "; rerun with --wait to wait for it"
            raise LeaseHeld(msg)
        if not said_wait and log:
            log(f"waiting for the writer lease of {store}: held by {describe(holder)}")
            said_wait = True
        time.sleep(max(0.0, min(poll_s, deadline - time.monotonic())))


@contextlib.contextmanager
def held(store: str | Path, *, run_id: str, command: str, **kwargs: Any) -> Iterator[Lease]:
    """``with held(store, run_id=..., command=...) as lease:``: :func:`acquire`, then release.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp, held(Path(tmp) / "s.zarr", run_id="r2", command="extend") as lease:
    ...     lease.lost is None  # (a lost lease says why here)
    True
    """
    lease = acquire(store, run_id=run_id, command=command, **kwargs)
    try:
        yield lease
    finally:
        lease.release()
