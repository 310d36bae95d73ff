"""Whether a model file is the fit of a store as it is now: one digest of the store's points and the
fit's settings, kept in the model file (``fit_options["fit_digest"]``).

No units: a hex digest of the numbers as stored.

The digest hashes every per-point and smooth-reference column of the store's point view
(:func:`study.store.open_store` with ``grid=False``: coordinates, status, results, messages; not
the curves, which the fit does not read), the store's spec and solver settings, the arguments of
the fit (``where``, ``prior``, ``n_restarts``...), the versions of the package and of the
libraries the fit runs on, and the model file's format version.  A point that
finishes, fails, is appended or is rerun changes it; so does another fit setting or another
release of the code.  The whole store is hashed even where ``where`` fits a part of it: a change
outside that part costs a refit, never a stale model.  ``ripple demo`` refits only when the model
file's digest differs from the store's (:func:`model_is_current`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["fit_digest", "fit_settings", "model_is_current", "stored_digest"]


def _column_bytes(values: np.ndarray) -> bytes:
    """A column's bytes: numbers as little-endian float64 (NaN as one pattern), text as UTF-8."""
    a = np.asarray(values)
    if a.dtype.kind in "biuf":
        f = a.astype("<f8")
        f[np.isnan(f)] = np.nan  # one NaN pattern whatever produced it
        return f.tobytes()
    return "\0".join(map(str, a.ravel().tolist())).encode("utf-8")


def fit_digest(ds, settings: Mapping[str, Any]) -> str:
    """The digest of a store's point view ``ds`` fitted with ``settings``.

    Parameters
    ----------
    ds : xarray.Dataset
        :func:`study.store.open_store` ``(path, grid=False)``, before any selection.
    settings : mapping
        The fit's arguments (JSON-able: ``where``, ``prior``, ``n_restarts``, ...).

    Returns
    -------
    str
        64 hex digits.

    Examples
    --------
    >>> import xarray as xr
    >>> ds = xr.Dataset({"pull_off_force": ("point", [0.5, 0.6])}, coords={"xi1": ("point", [3.0, 5.0])})
    >>> a = fit_digest(ds, {"prior": "auto"})
    >>> a == fit_digest(ds, {"prior": "auto"}), a == fit_digest(ds, {"prior": None})
    (True, False)
    >>> a == fit_digest(ds.assign(pull_off_force=("point", [0.5, 0.61])), {"prior": "auto"})
    False
    """
    from study.store.provenance import versions

    h = hashlib.sha256()
    names = sorted(
        str(n)
        for n in (*ds.coords, *ds.data_vars)
        if ds[n].ndim == 1 and ds[n].dims[0] in ("point", "smooth")
    )
    for name in names:
        col = ds[name].values
        h.update(f"{name}:{col.dtype.kind}:{col.shape}\n".encode())
        h.update(_column_bytes(col))
    attrs = {k: ds.attrs.get(k) for k in ("spec", "settings")}
    from study.surrogate.eval_check import SCHEMA_VERSION

    v = versions()  # (a new release of the package or of the GP's libraries refits)
    code = {k: v.get(k) for k in ("solver", "scikit-learn", "numpy", "scipy")}
    # a new model-file format refits too: its fit is another model (format 6: the flattening
    # factor), even where the package's version number has not moved yet
    code["model_format"] = SCHEMA_VERSION
    h.update(json.dumps([attrs, dict(settings), code], sort_keys=True, default=str).encode())
    return h.hexdigest()


def fit_settings(where: Mapping[str, float] | None, prior, kwargs: Mapping[str, Any]) -> dict:
    """The settings of one :func:`study.surrogate.fit_store` call as the digest takes them:
    ``where`` and ``prior`` always (their defaults where not given), the other keywords as given."""
    return {"where": dict(where or {}), "prior": prior, **kwargs}


def stored_digest(model_path: str | Path) -> str | None:
    """The ``fit_digest`` a model file records (None: none, or no readable model file).

    Reads the JSON only (no scikit-learn): a rerun knows in a moment whether to refit.
    """
    try:
        obj = json.loads(Path(model_path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return (obj.get("fit_options") or {}).get("fit_digest") if isinstance(obj, dict) else None


def model_is_current(
    model_path: str | Path, store_path: str | Path, *, prior, where=None, **settings
) -> bool:
    """Whether ``model_path`` is the fit of the store at ``store_path`` as it is now, by
    :func:`study.surrogate.fit_store` with ``prior``, ``where`` and ``settings`` (its other
    keyword arguments, as given).  ``prior`` is named, not defaulted: this module does not load
    the fit's (scikit-learn) to learn its default, so a rerun decides in a second."""
    from study.store import open_store

    have = stored_digest(model_path)
    if have is None:
        return False
    ds = open_store(str(store_path), grid=False)
    return have == fit_digest(ds, fit_settings(where, prior, settings))
