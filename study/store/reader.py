"""Readers of a study store: the xarray view (:func:`open_store`) and the summary (:func:`store_summary`).

Units contract: values as stored, in the solver's units (see :mod:`study.store.schema`: forces in
3 pi R w, approach in c_r^2 / R, energies in 3 pi w c_r^2, scene axes dimensionless).

Readers take no lease.  They read ``status`` first: that is the snapshot.  The writer writes a
point's data before its status and never rewrites a done point, so every point done in the
snapshot is complete in all that is read after it; what is not done there reads as not done
(results masked), whatever arrives later; rows appended after it are cut off.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from study.store.schema import (
    ADDED_IN_3,
    BRANCHES,
    CURVE_FIELDS,
    DERIVED,
    DONE,
    FAILED,
    STATUS_NAMES,
    VALID_ONLY,
    open_group,
    point_axes,
)
from study.store.smooth import derived_columns

if TYPE_CHECKING:
    import xarray as xr


def _decode_status(codes) -> np.ndarray:
    names = np.array([STATUS_NAMES[k] for k in sorted(STATUS_NAMES)], dtype=object)
    return names[np.asarray(codes, dtype=np.int64)].astype(str)


def is_pure_grid(root) -> bool:
    """True when the store is a grid spec with no appended points.

    Examples
    --------
    >>> import tempfile
    >>> from study.spec import load_preset
    >>> from study.store import create_store
    >>> spec = load_preset("tiny")
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     root = create_store(Path(tmp) / "g.zarr", spec_json="{}", settings={}, points=spec.points(), smooth_mu=np.array([1.0]), smooth_kind="exact", grid_axes=spec.grid_axes(), grid_index=spec.grid_index())
    ...     print(is_pure_grid(root))
    True
    """
    if root.attrs.get("grid") is None:
        return False
    return not bool(np.any(root["source"][:] != 0))


def open_store(path: str | Path, grid: bool | None = None) -> xr.Dataset:
    """Open a study store as an :class:`xarray.Dataset`.

    Parameters
    ----------
    path : str or Path
        The Zarr store.
    grid : bool, optional
        ``False``: dimension ``point`` with coordinates xi1, xi2, mu (and ``delta_max``,
        ``stiffness`` where the study has them as axes: :func:`study.store.schema.point_axes`).
        ``True``: the point variables unstacked onto dimensions (xi1, xi2, mu[, delta_max][,
        stiffness]) (only for a pure grid store).  Default: True for a pure grid store (grid
        spec, nothing appended), else False.

    Returns
    -------
    xarray.Dataset
        Per-point scalars and curves (``approach_force`` etc. on ``(point, step)``; unstacked on
        ``(xi1, xi2, mu, step)``), ``status`` decoded to 'pending'/'done'/'failed' (the codes are in
        ``status_code``), the smooth table on dimension ``smooth`` (coordinate ``smooth_mu``), and
        the store's attributes (``spec`` as canonical JSON).  Scalars are loaded; curves are lazy
        dask arrays.

    Examples
    --------
    >>> import tempfile
    >>> from study.spec import load_preset
    >>> from study.store import create_store
    >>> spec, ctx = load_preset("tiny"), tempfile.TemporaryDirectory()
    >>> path = Path(ctx.name) / "s.zarr"
    >>> _ = create_store(path, spec_json=spec.canonical_json(), settings={}, points=spec.points(), smooth_mu=np.array([1.0]), smooth_kind="exact", grid_axes=spec.grid_axes(), grid_index=spec.grid_index())
    >>> ds = open_store(path, grid=False)
    >>> ds.sizes["point"] == spec.n_points, str(ds["status"].values[0])
    (True, 'pending')
    """
    import xarray as xr

    root = open_group(path)
    pure = is_pure_grid(root)
    if grid is None:
        grid = pure
    if grid and not pure:
        raise ValueError(
            f"{path}: grid=True needs a pure grid store (grid spec, no appended points); "
            "use grid=False"
        )
    # The snapshot: status first.  The writer writes a point's data before its status and never
    # rewrites a done point, so every point done here is complete in all that is read after it;
    # what is not done here is shown as not done (its results masked), whatever arrives later.
    codes = root["status"][:]
    scodes = root["smooth_status"][:]
    lengths = {"point": codes.size, "smooth": scodes.size}
    ds = _snapshot_dataset(root, lengths)
    for name in ADDED_IN_3:  # a schema-2 store: codes unknown (its messages say why)
        if name not in ds:
            dim = "smooth" if name.startswith("smooth_") else "point"
            ds[name] = (dim, np.full(lengths[dim], "", dtype=object).astype(str))
    axes = point_axes(root)
    ds = ds.set_coords([*axes, "smooth_mu"])
    # scalars are small: load them; curves stay lazy (dask) until asked for
    ds = ds[sorted(ds.data_vars)]
    for v in [*ds.data_vars, *ds.coords]:
        if "step" not in ds[v].dims:
            ds[v] = ds[v].load()
    # a branch's curves as one variable per field (lazy): approach_force etc. on (point, step)
    for br in BRANCHES:
        fields = list(root[br].attrs["fields"])
        units = dict(root[br].attrs["units"])
        for j, f in enumerate(fields):
            da = ds[br].isel(field=j, drop=True)
            da.attrs = {"units": units[f], "description": f"{br} branch {f}, NaN-padded to step"}
            ds[f"{br}_{f}"] = da
        ds = ds.drop_vars(br)
    ds = ds[sorted(ds.data_vars)]
    ds["status_code"] = ("point", codes, ds["status"].attrs)
    ds["status"] = ("point", _decode_status(codes))
    ds["smooth_status_code"] = ("smooth", scodes, ds["smooth_status"].attrs)
    ds["smooth_status"] = ("smooth", _decode_status(scodes))
    _snapshot_results(ds, codes == DONE, scodes)
    ds.attrs = dict(root.attrs)
    if not grid:
        return ds
    grid_axes = root.attrs["grid"]["axes"]
    axes = {k: np.asarray(grid_axes[k]) for k in axes}  # in the points' column order
    shape = tuple(len(v) for v in axes.values())
    gi = ds["grid_index"].values
    if not np.array_equal(np.ravel_multi_index(gi.T, shape), np.arange(len(gi))):
        raise ValueError(f"{path}: grid_index is not in C order; open with grid=False")
    point_vars = [v for v in ds.data_vars if ds[v].dims[:1] == ("point",) and v != "grid_index"]
    out = xr.Dataset(coords={k: (k, v) for k, v in axes.items()}, attrs=ds.attrs)
    for v in point_vars:
        da = ds[v]
        data = da.data.reshape(shape + da.shape[1:])  # lazy for dask-backed curves
        out[v] = ((*axes, *da.dims[1:]), data, da.attrs)
    for v in ds.data_vars:
        if ds[v].dims[:1] == ("smooth",):
            out[v] = ds[v]
    return out.set_coords("smooth_mu")


def _snapshot_dataset(root, lengths: dict[str, int]) -> xr.Dataset:
    """The store's arrays as a Dataset, cut to the snapshot's ``point`` and ``smooth`` lengths.

    What ``xarray.open_zarr`` gives (the same variables, dimensions, attributes and values), but
    each array is opened after ``status`` was read and cut to its length: an ``extend_sweep``
    resizes ``status`` last, so every array is at least that long, and rows appended after the
    snapshot are left out instead of making the lengths of ``point`` disagree (which
    ``open_zarr`` refuses).  Curves (arrays on ``step``) stay lazy dask arrays.
    """
    import dask.array as dsa
    import xarray as xr

    variables = {}
    for name, arr in root.arrays():  # metadata read now, after the status snapshot
        dims = tuple(arr.metadata.dimension_names)
        cut = tuple(slice(0, lengths[d]) if d in lengths else slice(None) for d in dims)
        data = dsa.from_zarr(arr)[cut] if "step" in dims else arr[cut]
        variables[name] = xr.Variable(dims, data, dict(arr.attrs))
    return xr.Dataset(variables)


def _snapshot_results(ds: xr.Dataset, done: np.ndarray, scodes: np.ndarray) -> None:
    """Mask the results of rows not done in the snapshot; derive the smooth columns from it.

    A row that is pending or failed in the snapshot may be in the middle of a (re)write: its
    results read as NaN (curves too, lengths 0), as a pending or failed point's always do.  The
    derived columns are computed from the snapshot's smooth table by the writer's own steps
    (:func:`study.store.smooth.derived_columns`), so a point done mid-run has its ratio before
    that run ends, and a store at rest reads the values it stores.
    """
    import xarray as xr

    d = xr.DataArray(done, dims="point")
    sd = xr.DataArray(scodes == DONE, dims="smooth")

    def masked(name, mask, other=np.nan):
        return ds[name].where(mask, other).assign_attrs(ds[name].attrs)

    for name in VALID_ONLY:
        ds[name] = masked(name, d)
        ds[f"smooth_{name}"] = masked(f"smooth_{name}", sd)
    for br in BRANCHES:
        ds[f"{br}_n"] = masked(f"{br}_n", d, 0)
        for f in CURVE_FIELDS:
            ds[f"{br}_{f}"] = masked(f"{br}_{f}", d)  # lazy: a where on the dask array
    table = {
        "mu": ds["smooth_mu"].values,
        "status": scodes,
        "pull_off_force": ds["smooth_pull_off_force"].values,
        "dissipated_energy": ds["smooth_dissipated_energy"].values,
    }
    cols = derived_columns(table, ds["mu"].values, ds["pull_off_force"].values, done)
    for name in DERIVED:
        ds[name] = ("point", cols[name], ds[name].attrs)


def store_summary(path: str | Path) -> dict:
    """Counts by status, the failed points with their codes and messages, spec, provenance and
    the writer lease if one is held (JSON-ready).

    A reader: it never takes the lease.  Counts come from one read of ``status`` (the snapshot);
    ``lease`` is the lease record (:mod:`study.store.lease`) with ``stale``, why it is stale (or null
    while its writer lives), or None when no process writes the store.

    Examples
    --------
    A new store of two points, nothing run yet and nobody writing:

    >>> import tempfile
    >>> from study.store import create_store
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = create_store(Path(tmp) / "s.zarr", spec_json="{}", settings={}, points=np.array([[2.0, 0.1, 1.0], [4.0, 0.1, 1.0]]), smooth_mu=np.array([1.0]), smooth_kind="exact")
    ...     summary = store_summary(Path(tmp) / "s.zarr")
    >>> summary["counts"], summary["failed"], summary["lease"]
    ({'pending': 2, 'done': 0, 'failed': 0}, [], None)
    """
    from study.store.lease import is_stale, read_lease

    lease = read_lease(path)
    if lease is not None:
        lease = {**lease, "stale": is_stale(lease)}
    root = open_group(path)
    status = root["status"][:]
    sstatus = root["smooth_status"][:]
    counts = {name: int(np.sum(status == code)) for code, name in STATUS_NAMES.items()}
    scounts = {name: int(np.sum(sstatus == code)) for code, name in STATUS_NAMES.items()}
    failed = []
    fi = np.flatnonzero(status == FAILED)
    if fi.size:
        msgs = root["message"].vindex[fi]
        fcodes = root["code"].vindex[fi] if "code" in root else [""] * fi.size
        names = point_axes(root)
        xs = [root[k].vindex[fi] for k in names]
        for k, i in enumerate(fi):
            failed.append(
                {
                    "index": int(i),
                    **{a: float(x[k]) for a, x in zip(names, xs, strict=True)},
                    "code": str(fcodes[k]),
                    "message": str(msgs[k]),
                }
            )
    sfailed = []
    sf = np.flatnonzero(sstatus == FAILED)
    if sf.size:
        scodes = root["smooth_code"].vindex[sf] if "smooth_code" in root else [""] * sf.size
        for i, m, c, msg in zip(
            sf,
            root["smooth_mu"].vindex[sf],
            scodes,
            root["smooth_message"].vindex[sf],
            strict=True,
        ):
            sfailed.append({"index": int(i), "mu": float(m), "code": str(c), "message": str(msg)})
    attrs = dict(root.attrs)
    return {
        "path": str(path),
        "n_points": int(status.size),
        "counts": counts,
        "n_appended": int(np.sum(root["source"][: status.size] != 0)),
        "smooth": {"n": int(sstatus.size), "counts": scounts, "kind": attrs.get("smooth_kind")},
        "failed": failed,
        "smooth_failed": sfailed,
        "spec": json.loads(attrs["spec"]),
        "settings": attrs.get("settings"),
        "provenance": attrs.get("provenance"),
        "schema_version": attrs.get("schema_version"),
        "lease": lease,
    }
