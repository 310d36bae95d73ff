"""The Zarr v3 store of a parameter study: one module per job.

* :mod:`study.store.schema`: schema version, status and source codes, arrays, units, chunks;
  :func:`open_group` (a store of ours, this version).
* :mod:`study.store.provenance`: the provenance record (time stamps, host, versions), built once
  for stores and model files alike.
* :mod:`study.store.signals`: Ctrl-C held back during a write.
* :mod:`study.store.writer`: :func:`create_store`, :class:`StoreWriter` (the one writer: data
  first, status last), :func:`upgrade` (a schema-2 store to schema 3).
* :mod:`study.store.consolidated`: :func:`consolidate` (the consolidated metadata written when a
  sweep ends), :func:`drop_consolidated`, :func:`consolidated_on_exit`.
* :mod:`study.store.smooth`: the smooth-sphere columns at each point's mu and the ratio.
* :mod:`study.store.reader`: :func:`open_store` (the xarray view of a status snapshot),
  :func:`store_summary`.
* :mod:`study.store.lease`: the writer lease (one writer per store); :mod:`study.store.lease_record`,
  the lease as a reader sees it (its path, record, staleness).

Units contract: the solver's units throughout (see :mod:`study.store.schema`).

The names below are exported lazily: ``from study.store.lease import LeaseError`` (the CLI's
start) and ``from study.store.schema import DONE`` import no numpy, zarr or xarray.
"""

from __future__ import annotations

from study._lazy import lazy_exports

#: public name -> the module that defines it
_EXPORTS = {
    **dict.fromkeys(
        (
            "ADDED_IN_3",
            "BRANCHES",
            "CORE_AXES",
            "CURVE_CHUNK",
            "CURVE_FIELDS",
            "DERIVED",
            "DEFAULT_SURFACE",
            "DESCRIPTIONS",
            "DONE",
            "FAILED",
            "PENDING",
            "POINT_CHUNK",
            "POINT_FLOATS",
            "POINT_INTS",
            "POINT_STRINGS",
            "READABLE_VERSIONS",
            "SCHEMA_VERSION",
            "SMOOTH_CHUNK",
            "SMOOTH_FLOATS",
            "SMOOTH_INTS",
            "SMOOTH_STRINGS",
            "SOURCE_NAMES",
            "STATUS_CODES",
            "STATUS_NAMES",
            "UNITS",
            "VALID_ONLY",
            "open_group",
            "point_axes",
            "reference_delta_max",
            "study_surface",
        ),
        "schema",
    ),
    **dict.fromkeys(("now_iso", "provenance", "versions"), "provenance"),
    "defer_sigint": "signals",
    **dict.fromkeys(("StoreWriter", "create_store", "upgrade"), "writer"),
    **dict.fromkeys(("consolidate", "consolidated_on_exit", "drop_consolidated"), "consolidated"),
    **dict.fromkeys(("derived_columns", "smooth_interpolate"), "smooth"),
    **dict.fromkeys(("is_pure_grid", "open_store", "store_summary"), "reader"),
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
