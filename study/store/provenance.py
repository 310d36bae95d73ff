"""Provenance, built in one place: time stamps, the host, and the versions that shape the numbers.

A store's ``provenance`` attribute (:func:`study.store.writer.create_store`) and a surrogate
model file's ``provenance`` record are both made by :func:`provenance`, so they name the same
things the same way.

Units contract: times are UTC ISO 8601 strings at seconds resolution; no physical units.
Standard library only.
"""

from __future__ import annotations

import datetime as _dt
import functools
import platform
import socket
import sys
import time

PACKAGE = "ripple-adhesion"

#: Key in :func:`versions` -> installed distribution it reports.
_DISTRIBUTIONS = {
    "solver": PACKAGE,
    "numpy": "numpy",
    "scipy": "scipy",
    "numba": "numba",
    "zarr": "zarr",
    "dask": "dask",
    "distributed": "distributed",
    "xarray": "xarray",
    "scikit-learn": "scikit-learn",
}


def now_iso(t: float | None = None) -> str:
    """UTC time stamp, seconds resolution, of ``t`` (seconds since the epoch; default now).

    Examples
    --------
    >>> now_iso(0.0)
    '1970-01-01T00:00:00+00:00'
    """
    t = time.time() if t is None else t
    return _dt.datetime.fromtimestamp(t, _dt.UTC).isoformat(timespec="seconds")


def versions() -> dict[str, str]:
    """Versions of the package and of the libraries that shape the numbers or the store.

    Read from the installed distributions' metadata: importing the libraries only to ask them cost
    ~0.9 s per sweep in the client (xarray, distributed), time during which no task runs.  A
    library that is not installed reads ``"n/a"``.

    Returns
    -------
    dict
        ``python``, ``platform`` and one entry per key of the distributions above (``solver`` is
        this package).

    Examples
    --------
    >>> {"python", "numpy", "zarr"} <= set(versions())
    True
    """
    return dict(_versions())


@functools.cache
def _versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for key, dist in _DISTRIBUTIONS.items():
        try:
            out[key] = metadata.version(dist)
        except Exception:  # an optional library missing must not stop a sweep or a fit
            out[key] = "n/a"
    return out


def package_version() -> str:
    """This package's version: the installed distribution's, else the source tree's.

    Examples
    --------
    >>> package_version() == versions()["solver"] or package_version() != "n/a"
    True
    """
    v = versions()["solver"]
    if v != "n/a":
        return v
    import solver  # not installed (a bare checkout): the version the source states

    return solver.__version__


def provenance(**fields) -> dict:
    """The provenance record: package, version, creation time, host and library versions.

    Parameters
    ----------
    **fields
        Added to the record (e.g. ``store=`` for a model fitted to a store; ``runs=`` for a
        store's run records); they override the defaults of the same name.

    Returns
    -------
    dict
        JSON-ready: ``package``, ``package_version``, ``created`` (UTC), ``host``, ``versions``
        (:func:`versions`) and ``fields``.

    Examples
    --------
    >>> rec = provenance(store="s.zarr")
    >>> rec["store"], rec["package"]
    ('s.zarr', 'ripple-adhesion')
    """
    return {
        "package": PACKAGE,
        "package_version": package_version(),
        "created": now_iso(),
        "host": socket.gethostname(),
        "versions": versions(),
        **fields,
    }
