"""The consolidated metadata of a study store: written when a sweep ends, removed when a writer opens.

Units contract: none (metadata only; the arrays are left as they are).

Plain ``xarray.open_zarr`` reads a store at rest through its consolidated metadata; it goes stale
with the first resize, so the next :class:`study.store.writer.StoreWriter` removes it
(:func:`drop_consolidated`) and :func:`consolidate` writes it again when the writing is over.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from study.store.schema import open_group
from study.store.signals import defer_sigint

#: zarr warns on every consolidation that v3 consolidated metadata is not in the Zarr spec yet
#: (zarr-python and xarray read it; other implementations may ignore it and read the arrays).
_NOT_IN_SPEC = "Consolidated metadata is currently not part"


def consolidate(path: str | Path, lease: Any = None) -> None:
    """Write the store's consolidated metadata, so that plain ``xarray.open_zarr`` opens it as it
    is now, without the warning about a store that has none.

    Run when a sweep finishes or stops (:func:`consolidated_on_exit`).  The copy is valid until
    the next writer opens the store (:class:`StoreWriter` removes it).

    Parameters
    ----------
    path : str or Path
        The store.
    lease : study.store.lease.Lease, optional
        The writer lease held by the caller; checked first (a lost lease writes nothing).

    Raises
    ------
    study.store.lease.LeaseLost
        The lease was taken over.
    ValueError
        Not a store of this schema version (left as it is).

    Examples
    --------
    >>> consolidate("no-such-store.zarr")
    Traceback (most recent call last):
    FileNotFoundError: no store at no-such-store.zarr
    """
    import zarr

    if lease is not None:
        lease.check()
    open_group(path)  # ours, of this schema: another store is left alone
    with defer_sigint(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_NOT_IN_SPEC, category=UserWarning)
        zarr.consolidate_metadata(str(path))


def drop_consolidated(path: str | Path) -> None:
    """Remove the consolidated metadata from the root's ``zarr.json`` (a no-op if there is none).

    Edited directly, as the file it is (a temporary file renamed into place, so a reader sees the
    old or the new document, never half of one): zarr-python has no call that removes it, and
    rewriting the group's attributes drops it only as a side effect of how zarr 3.1 serialises.

    Examples
    --------
    A store at rest carries its consolidated metadata; a writer's first act drops it:

    >>> import tempfile
    >>> import zarr
    >>> tmp = tempfile.TemporaryDirectory()  # removed when the example ends
    >>> path = Path(tmp.name) / "g.zarr"
    >>> _ = zarr.open_group(str(path), mode="w", zarr_format=3)
    >>> _ = zarr.consolidate_metadata(str(path))
    >>> drop_consolidated(path); "consolidated_metadata" in json.loads((path / "zarr.json").read_text())
    False
    """
    meta = Path(path) / "zarr.json"
    doc = json.loads(meta.read_text(encoding="utf-8"))
    if doc.get("consolidated_metadata") is None:
        return
    doc.pop("consolidated_metadata")
    tmp = meta.with_name(f".zarr.json.{os.getpid()}.tmp")
    with defer_sigint():
        tmp.write_text(json.dumps(doc, indent=2), encoding="utf-8")
        os.replace(tmp, meta)


@contextlib.contextmanager
def consolidated_on_exit(path: str | Path, lease: Any = None) -> Iterator[None]:
    """Consolidate the store's metadata when the block ends, however it ends.

    On a clean end a failure to consolidate raises.  While an exception (Ctrl-C, a failed run, a
    lost lease, a full disk) is on its way out it is not replaced: a lost lease writes nothing, a
    store that is not one of ours (another schema version, refused) is left alone, a full disk
    stays quiet (the sweep's stop says so) and any other failure to consolidate only warns.  A
    store that does not exist (yet) is skipped.

    Examples
    --------
    A path with no store yet is skipped:

    >>> with consolidated_on_exit("no-such-store.zarr"):
    ...     pass
    """
    try:
        yield
    except BaseException:
        if Path(path).exists() and (lease is None or not lease.lost):
            try:
                consolidate(path, lease)
            except ValueError:  # not a store of this schema: the refusal is the message
                pass
            except Exception as exc:  # the original error is the one to see
                full = isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)
                if not full:  # (a full disk: the sweep's stop already says so)
                    warnings.warn(
                        f"{path}: consolidated metadata not written ({exc})", RuntimeWarning, 2
                    )
        raise
    else:
        if Path(path).exists():
            consolidate(path, lease)
