"""The writer lease as a reader sees it: where it lives, its record, whether its holder lives.

For readers (``ripple status``, :func:`study.store.store_summary`) and for the writer side
(:mod:`study.store.lease`, which re-exports these names): nothing here takes, changes or waits
for a lease.  The record's fields and the staleness rule are :mod:`study.store.lease`'s docstring.

No units (times are seconds and UTC ISO strings).  Standard library only.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path

__all__ = ["STALE_S", "describe", "is_stale", "lease_path", "read_lease", "read_lease_file"]

#: A lease from another host not refreshed for this long is stale (8 missed refreshes: survives a
#: loaded node or a slow filesystem, and a killed client blocks a shared store for 2 min at most).
STALE_S = 120.0


def lease_path(store: str | Path) -> Path:
    """Where the lease of ``store`` lives: ``<store>.lease`` beside the store directory.

    The store path is resolved first (symlinks included), so two names of one store share a lease.

    Examples
    --------
    >>> lease_path("/data/s.zarr").name
    's.zarr.lease'
    """
    p = Path(store).expanduser().resolve()
    return p.with_name(p.name + ".lease")


def proc_start(pid: int) -> int | None:
    """Start time of process ``pid`` in clock ticks since boot (Linux), or None."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return None
    # field 2 (the command) may contain spaces and parentheses: split after its closing one
    fields = stat[stat.rfind(b")") + 2 :].split()
    try:
        return int(fields[19])  # field 22 of stat(5), counted from field 3
    except (IndexError, ValueError):
        return None


def pid_alive(pid: int, start: int | None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        pass
    if start is not None:
        now = proc_start(pid)
        if now is not None and now != start:  # the id was reused by a newer process
            return False
    return True


def read_lease(store: str | Path) -> dict | None:
    """The lease record of ``store``, or None when nobody holds it (or it cannot be read).

    For readers (``ripple status``): never takes, changes or waits for anything.

    Examples
    --------
    >>> read_lease("/no/such/store.zarr") is None  # nobody writes it
    True
    """
    try:
        text = lease_path(store).read_text()
    except (FileNotFoundError, NotADirectoryError):
        return None
    try:
        rec = json.loads(text)
    except ValueError:
        return None  # the O_EXCL fallback between create and write: nobody complete yet
    return rec if isinstance(rec, dict) else None


def is_stale(rec: dict, now: float | None = None) -> str | None:
    """Why the lease ``rec`` is stale (a phrase for the message), or None while it is live.

    Same host: stale when its process is gone.  Another host: stale when not refreshed for
    ``stale_after_s`` (default :data:`STALE_S`) seconds by this host's clock.

    Examples
    --------
    A lease of another host not refreshed for longer than its limit:

    >>> is_stale({"host": "elsewhere", "refreshed_unix": 0.0, "stale_after_s": 60}, now=600.0)
    'not refreshed for 600 s (stale after 60 s)'
    """
    now = time.time() if now is None else now
    host, pid = rec.get("host"), rec.get("pid")
    if host == socket.gethostname() and isinstance(pid, int):
        if not pid_alive(pid, rec.get("pid_start")):
            return f"process {pid} on this host is gone"
        return None
    limit = float(rec.get("stale_after_s") or STALE_S)
    age = now - float(rec.get("refreshed_unix") or 0.0)
    if age > limit:
        return f"not refreshed for {age:.0f} s (stale after {limit:.0f} s)"
    return None


def describe(rec: dict, now: float | None = None) -> str:
    """One phrase naming a lease's holder: run, command, host, process, start and refresh times.

    Examples
    --------
    >>> describe({"run_id": "r1", "command": "sweep", "user": "ann", "host": "h", "pid": 7, "started": "t0", "refreshed_unix": 90.0}, now=100.0)
    'run r1 (sweep) by user ann on host h, pid 7, started t0, refreshed 10 s ago'
    """
    now = time.time() if now is None else now
    age = now - float(rec.get("refreshed_unix") or now)
    return (
        f"run {rec.get('run_id')} ({rec.get('command')}) by user {rec.get('user')} on host "
        f"{rec.get('host')}, pid {rec.get('pid')}, started {rec.get('started')}, "
        f"refreshed {age:.0f} s ago"
    )


def read_lease_file(path: Path) -> dict | None:
    """The record at a lease path (see :func:`read_lease`, which takes the store's path)."""
    try:
        rec = json.loads(path.read_text())
    except (FileNotFoundError, ValueError):
        return None
    return rec if isinstance(rec, dict) else None
