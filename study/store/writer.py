"""The one writer of a study store: creating it, writing records, growing it, upgrading it.

Units contract: records carry the solver's units (see :mod:`study.store.schema`: forces in
3 pi R w, approach in c_r^2 / R, energies in 3 pi w c_r^2, scene axes dimensionless) and are stored
as they come.

Only one process (the sweep's client, holding the store's writer lease, :mod:`study.store.lease`)
writes, and it writes a point's data first and its ``status`` last, so a point marked done is
always complete; Ctrl-C is held back during each write (:func:`study.store.signals.defer_sigint`).
When a sweep finishes or stops, :func:`~study.store.consolidated.consolidate` writes the
consolidated metadata plain ``xarray.open_zarr`` reads; the first write of the next writer
(:class:`StoreWriter`) removes it again, since it goes stale with the first resize.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from study.store.consolidated import consolidate, consolidated_on_exit, drop_consolidated
from study.store.provenance import now_iso, provenance
from study.store.schema import (
    BRANCHES,
    CURVE_CHUNK,
    CURVE_FIELDS,
    DEFAULT_SURFACE,
    DERIVED,
    DESCRIPTIONS,
    DONE,
    FAILED,
    PENDING,
    POINT_CHUNK,
    POINT_FLOATS,
    POINT_INTS,
    POINT_STRINGS,
    SCHEMA_VERSION,
    SMOOTH_CHUNK,
    SMOOTH_FLOATS,
    SMOOTH_INTS,
    SMOOTH_STRINGS,
    SOURCE_NAMES,
    STATUS_NAMES,
    UNITS,
    VALID_ONLY,
    open_group,
    point_axes,
    point_unit,
)
from study.store.signals import defer_sigint
from study.store.smooth import derived_columns

# (the consolidated metadata has its own module; its functions are importable from here as before)
__all__ = [
    "StoreWriter",
    "consolidate",
    "consolidated_on_exit",
    "create_store",
    "drop_consolidated",
    "upgrade",
]


def _arr(group, name, shape, chunks, dtype, fill, dims, attrs=None):
    attrs = dict(attrs or {})
    if name in DESCRIPTIONS:
        attrs.setdefault("description", DESCRIPTIONS[name])
    return group.create_array(
        name,
        shape=shape,
        chunks=chunks,
        dtype=dtype,
        fill_value=fill,
        dimension_names=dims,
        attributes=attrs,
    )


def create_store(
    path: str | Path,
    *,
    spec_json: str,
    settings: dict,
    points: np.ndarray,
    smooth_mu: np.ndarray,
    smooth_kind: str,
    grid_axes: dict[str, np.ndarray] | None = None,
    grid_index: np.ndarray | None = None,
    delta_max: float | None = 1.0,
    axes: Sequence[str] = ("xi1", "xi2", "mu"),
    smooth_delta_max: float | None = None,
    surface: str = DEFAULT_SURFACE,
    offset: Sequence[float] = (0.0, 0.0),
) -> Any:
    """Create a new store with every point pending; refuse if ``path`` exists.

    Parameters
    ----------
    path : str or Path
        Directory of the Zarr v3 store (must not exist).
    spec_json : str
        Canonical JSON of the :class:`study.spec.SweepSpec`.
    settings : dict
        ``Settings.to_dict()`` of the runs.
    points : ndarray, shape (n, len(axes))
        The coordinates of each point: xi1, xi2, mu and the run parameters that are axes.
    smooth_mu : ndarray
        mu of the smooth-sphere reference runs.
    smooth_kind : {"exact", "table"}
        ``exact``: the table holds every mu of the points; ``table``: a log-spaced table that is
        interpolated (:mod:`study.smooth_reference`).
    grid_axes, grid_index : optional
        The grid's axes and each point's index on them (grid specs).
    delta_max : float or None
        The runs' deepest approach (Guduru units); None where it is an axis (a column).
    axes : sequence of str
        The columns of ``points`` (``xi1, xi2, mu`` then ``delta_max`` and/or ``stiffness``),
        stored as the attribute ``point_axes``.
    smooth_delta_max : float, optional
        The deepest approach of the smooth-sphere references (default ``delta_max``; needed
        where ``delta_max`` is an axis).
    surface, offset : optional
        The study's surface (``concentric`` or ``waviness``) and the sphere's offset ``(x, y)`` in
        sqrt(R eps), stored as the attributes ``surface`` and ``offset``
        (:func:`study.store.schema.study_surface`; x is a column where ``offset_x`` is an axis).

    Returns
    -------
    zarr.Group

    Examples
    --------
    >>> import tempfile
    >>> from study.spec import load_preset
    >>> spec, ctx = load_preset("tiny"), tempfile.TemporaryDirectory()  # removed at the end
    >>> tmp = ctx.name
    >>> root = create_store(Path(tmp) / "s.zarr", spec_json=spec.canonical_json(), settings={}, points=spec.points(), smooth_mu=np.array([1.0]), smooth_kind="exact")
    >>> int(root["status"].shape[0]) == spec.n_points, set(root["status"][:].tolist()) == {PENDING}
    (True, True)
    """
    import zarr

    path = Path(path)
    if path.exists():
        raise FileExistsError(f"{path} exists; resume it with the same spec or choose a new path")
    axes = list(axes)
    points = np.asarray(points, dtype=float).reshape(-1, len(axes))
    if delta_max is None and smooth_delta_max is None:
        raise ValueError("smooth_delta_max is needed where delta_max is an axis")
    n, k_ax = len(points), len(axes)
    root = zarr.open_group(str(path), mode="w-", zarr_format=3)
    pc = (POINT_CHUNK,)
    for k, name in enumerate(axes):
        a = _arr(root, name, (n,), pc, "f8", np.nan, ["point"], {"units": UNITS[name]})
        a[:] = points[:, k]
    _arr(root, "status", (n,), pc, "i1", PENDING, ["point"], {"codes": STATUS_NAMES})
    _arr(root, "source", (n,), pc, "i1", 0, ["point"], {"codes": SOURCE_NAMES})
    gi = _arr(root, "grid_index", (n, k_ax), (POINT_CHUNK, k_ax), "i4", -1, ["point", "grid_axis"])
    gi.attrs["grid_axis"] = axes
    if grid_index is not None:
        gi[:] = grid_index
    # lets plain xarray.open_zarr attach the coordinates
    coords = {"coordinates": " ".join(axes)}
    for name in POINT_FLOATS:
        unit = point_unit(name)
        _arr(
            root,
            name,
            (n,),
            pc,
            "f8",
            np.nan,
            ["point"],
            {**coords, **({"units": unit} if unit else {})},
        )
    for name in POINT_INTS:
        _arr(root, name, (n,), pc, "i4", 0 if name == "attempts" else -1, ["point"], coords)
    _arr(root, "converged", (n,), pc, "bool", False, ["point"], coords)
    for name in (*POINT_STRINGS, "resolution"):
        _arr(root, name, (n,), pc, str, "", ["point"], coords)
    for br in BRANCHES:
        _arr(
            root,
            f"{br}_n",
            (n,),
            pc,
            "i4",
            0,
            ["point"],
            {"description": f"length of the {br} curve"},
        )
        _arr(
            root,
            br,
            (n, len(CURVE_FIELDS), CURVE_CHUNK),
            (1, len(CURVE_FIELDS), CURVE_CHUNK),
            "f8",
            np.nan,
            ["point", "field", "step"],
            {
                "fields": list(CURVE_FIELDS),
                "units": {f: UNITS[f] for f in CURVE_FIELDS},
                "description": f"{br} branch: the fields' curves, NaN-padded to step",
            },
        )
    m = len(smooth_mu)
    sc = (SMOOTH_CHUNK,)
    a = _arr(root, "smooth_mu", (m,), sc, "f8", np.nan, ["smooth"], {"units": UNITS["mu"]})
    a[:] = smooth_mu
    _arr(root, "smooth_status", (m,), sc, "i1", PENDING, ["smooth"], {"codes": STATUS_NAMES})
    for name in SMOOTH_FLOATS:
        _arr(root, f"smooth_{name}", (m,), sc, "f8", np.nan, ["smooth"])
    for name in SMOOTH_INTS:
        _arr(root, f"smooth_{name}", (m,), sc, "i4", 0 if name == "attempts" else -1, ["smooth"])
    for name in SMOOTH_STRINGS:
        _arr(root, f"smooth_{name}", (m,), sc, str, "", ["smooth"])
    prov = provenance(runs=[])
    root.attrs.update(
        {
            "schema_version": SCHEMA_VERSION,
            "package": prov["package"],
            "package_version": prov["package_version"],
            "units": UNITS,
            "status_codes": {str(k): v for k, v in STATUS_NAMES.items()},
            "spec": spec_json,
            "settings": settings,
            "delta_max": None if delta_max is None else float(delta_max),
            "point_axes": axes,
            "smooth_delta_max": float(delta_max if smooth_delta_max is None else smooth_delta_max),
            "surface": str(surface),
            "offset": [float(v) for v in offset],
            "grid": None
            if grid_axes is None
            else {"axes": {k: [float(x) for x in v] for k, v in grid_axes.items()}},
            "smooth_kind": smooth_kind,
            # the same record a model file keeps, plus when it was last written and its runs
            "provenance": {**prov, "updated": prov["created"]},
        }
    )
    return root


def _pad(values: np.ndarray, length: int) -> np.ndarray:
    out = np.full(length, np.nan)
    out[: len(values)] = values
    return out


def _batch(records: list[dict]) -> tuple[list[dict], np.ndarray, np.ndarray]:
    """Records sorted by row, their rows, and which are done."""
    records = sorted(records, key=lambda r: r["index"])
    idx = np.array([r["index"] for r in records])
    ok = np.array([r["status"] == "done" for r in records])
    return records, idx, ok


class StoreWriter:
    """The one writer of a store: appends points, writes records (data first, status last).

    Parameters
    ----------
    path : str or Path
        An existing store.
    lease : study.store.lease.Lease, optional
        The store's writer lease, held by the caller (the sweep functions take it).  Every write
        first checks it is still held and raises :class:`study.store.lease.LeaseLost` if not, so
        a writer that was overtaken never writes again.  None: no check (tests, benchmarks that
        own a store nobody else sees).

    Opening a writer removes the store's consolidated metadata (:func:`drop_consolidated`);
    :func:`consolidate` writes it again when the writing is over.

    Examples
    --------
    On a store of two points (:func:`create_store`), appending one grows every array:

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = create_store(Path(tmp) / "w.zarr", spec_json="{}", settings={}, points=np.array([[2.0, 0.1, 1.0], [4.0, 0.1, 1.0]]), smooth_mu=np.array([1.0]), smooth_kind="exact")
    ...     writer = StoreWriter(Path(tmp) / "w.zarr")
    ...     rows = writer.append_points(np.array([[8.0, 0.1, 1.0]]))
    ...     print(rows.tolist(), writer.n_points, writer.status().tolist())
    [2] 3 [0, 0, 0]
    """

    def __init__(self, path: str | Path, lease: Any = None):
        self.path = Path(path)
        self.lease = lease
        self.root = open_group(path, mode="r+")
        self._guard()
        # from here on the metadata changes (resizes, attributes): a consolidated copy left by
        # the last run would show plain xarray the old shapes, so it goes until this run ends
        drop_consolidated(self.path)
        if self.root.attrs.get("schema_version") != SCHEMA_VERSION:
            upgrade(self.root)
            self.root = open_group(path, mode="r+")
        self._a = {name: arr for name, arr in self.root.arrays()}

    def _guard(self) -> None:
        if self.lease is not None:
            self.lease.check()

    # --- sizes ----------------------------------------------------------------------------------
    @property
    def n_points(self) -> int:
        return self._a["status"].shape[0]

    @property
    def n_smooth(self) -> int:
        return self._a["smooth_status"].shape[0]

    @property
    def curve_length(self) -> int:
        return self._a["approach"].shape[2]

    def status(self) -> np.ndarray:
        return self._a["status"][:]

    def smooth_table(self) -> dict[str, np.ndarray]:
        return {
            "mu": self._a["smooth_mu"][:],
            "status": self._a["smooth_status"][:],
            "pull_off_force": self._a["smooth_pull_off_force"][:],
            "dissipated_energy": self._a["smooth_dissipated_energy"][:],
        }

    @property
    def axes(self) -> tuple[str, ...]:
        """The point coordinates (:func:`study.store.schema.point_axes`)."""
        return point_axes(self.root)

    def points(self) -> np.ndarray:
        """``(n, len(axes))``: each point's coordinates."""
        return np.stack([self._a[k][:] for k in self.axes], axis=1)

    # --- growth ---------------------------------------------------------------------------------
    def _grow(self, names: Iterable[str], n_new: int, dim0: int):
        for name in names:
            a = self._a[name]
            a.resize((dim0 + n_new, *a.shape[1:]))

    def append_points(self, points: np.ndarray) -> np.ndarray:
        """Append off-grid points (pending, source ``extend``); return their indices."""
        self._guard()
        n0, k = self.n_points, len(points)
        names = [n for n, a in self._a.items() if not n.startswith("smooth_")]
        with defer_sigint():
            # coordinates before the resize of status: a reader never sees a point without them
            self._grow([n for n in names if n != "status"], k, n0)
            for j, name in enumerate(self.axes):
                self._a[name][n0:] = points[:, j]
            self._a["source"][n0:] = 1
            self._grow(["status"], k, n0)
        return np.arange(n0, n0 + k)

    def append_smooth(self, mu: Sequence[float]) -> np.ndarray:
        """Append smooth-sphere reference entries (pending); return their indices."""
        self._guard()
        m0, k = self.n_smooth, len(mu)
        names = [n for n in self._a if n.startswith("smooth_") and n != "smooth_status"]
        with defer_sigint():
            self._grow(names, k, m0)
            self._a["smooth_mu"][m0:] = np.asarray(mu, dtype=float)
            self._grow(["smooth_status"], k, m0)
        return np.arange(m0, m0 + k)

    def _ensure_curve_length(self, length: int):
        cur = self.curve_length
        if length <= cur:
            return
        new = int(math.ceil(length / CURVE_CHUNK) * CURVE_CHUNK)
        for br in BRANCHES:
            a = self._a[br]
            a.resize((a.shape[0], a.shape[1], new))

    # --- records --------------------------------------------------------------------------------
    def write_points(self, records: list[dict]):
        """Write task records of sweep points: every data array first, ``status`` last.

        ``records`` are the dicts :func:`study.workers.solve_point` returns (``index`` is the
        point's row).  Failed records get NaN in the valid-value arrays and keep diagnostics and
        their ``code``.
        """
        self._write(records, "", POINT_FLOATS, POINT_INTS, (*POINT_STRINGS, "resolution"))

    def write_smooth(self, records: list[dict]):
        """Write smooth-reference task records (``index`` is the row of the smooth table)."""
        self._write(records, "smooth_", SMOOTH_FLOATS, SMOOTH_INTS, SMOOTH_STRINGS)

    def _write(self, records, prefix: str, floats, ints, strings) -> None:
        """One batch of records into the arrays named ``prefix + field``: data, then status."""
        if not records:
            return
        self._guard()
        records, idx, ok = _batch(records)
        a = {name[len(prefix) :]: arr for name, arr in self._a.items() if name.startswith(prefix)}
        with defer_sigint():
            old_attempts = a["attempts"].vindex[idx]  # read first, written next to status
            for name in floats:
                if name in DERIVED:
                    continue  # derived; see update_derived
                vals = np.array([float(r.get(name, np.nan)) for r in records])
                if name in VALID_ONLY:
                    vals = np.where(ok, vals, np.nan)
                a[name].vindex[idx] = vals
            for name in ints:
                if name != "attempts":
                    a[name].vindex[idx] = np.array([int(r.get(name, -1)) for r in records])
            for name in strings:
                vals = [r.get(name, "") for r in records]
                vals = [v if isinstance(v, str) else json.dumps(v) for v in vals]
                a[name].vindex[idx] = np.array(vals, dtype=object).astype(str)
            if not prefix:  # the points: convergence and curves
                a["converged"].vindex[idx] = np.array([bool(r.get("converged")) for r in records])
                self._write_curves(records, idx, ok)
            # attempts just before status (a write cut short above, e.g. by a full disk, counts
            # no attempt), status last: a row reads as done only once everything is on disk
            a["attempts"].vindex[idx] = old_attempts + 1
            a["status"].vindex[idx] = np.where(ok, DONE, FAILED).astype(np.int8)

    def _write_curves(self, records: list[dict], idx: np.ndarray, ok: np.ndarray) -> None:
        a = self._a
        lengths = {
            br: [
                len(r["curves"][br]["force"]) if ok_ and r.get("curves") else 0
                for r, ok_ in zip(records, ok, strict=True)
            ]
            for br in BRANCHES
        }
        self._ensure_curve_length(max(max(v) for v in lengths.values()))
        width = self.curve_length
        for br in BRANCHES:
            block = np.full((len(records), len(CURVE_FIELDS), width), np.nan)
            for k, (r, ok_) in enumerate(zip(records, ok, strict=True)):
                if ok_ and r.get("curves"):
                    for j, f in enumerate(CURVE_FIELDS):
                        block[k, j] = _pad(np.asarray(r["curves"][br][f], float), width)
            # whole rows: one chunk per point, so no write depends on a neighbour's
            a[br].oindex[idx, :, :] = block
            a[f"{br}_n"].vindex[idx] = np.array(lengths[br], dtype=np.int32)

    def update_derived(self):
        """Recompute ``pull_off_smooth``, ``dissipated_energy_smooth`` and ``strengthening_ratio``.

        Derived from the smooth table, so it is safe to rerun at any time (the sweep does so at
        the end of every run, interrupted or not).
        """
        self._guard()
        a = self._a
        cols = derived_columns(
            self.smooth_table(), a["mu"][:], a["pull_off_force"][:], a["status"][:] == DONE
        )
        with defer_sigint():
            for name in DERIVED:
                a[name][:] = cols[name]

    def add_run(self, run: dict):
        """Append a run record to the provenance and stamp ``updated``.

        A read-modify-write of the group's attributes: it runs under the writer lease, and reads
        the attributes afresh from disk (the group object caches the ones of its opening).
        """
        self._guard()
        self.root = open_group(self.path, mode="r+")
        prov = dict(self.root.attrs["provenance"])
        runs = [r for r in prov.get("runs", []) if r.get("run_id") != run.get("run_id")]
        prov["runs"] = [*runs, run]
        prov["updated"] = now_iso()
        with defer_sigint():
            self.root.attrs["provenance"] = prov


def upgrade(root) -> None:
    """Bring a schema-2 store to schema 3 in place: add the ``code`` and ``smooth_code`` arrays
    (every row "": the code of a row written before is unknown; its ``message`` says why it
    failed), then stamp ``schema_version``.  Run by a :class:`StoreWriter`, under the lease.

    Examples
    --------
    A store of this version has its arrays already: the upgrade only stamps the version.

    >>> import tempfile
    >>> from study.spec import load_preset
    >>> spec, ctx = load_preset("tiny"), tempfile.TemporaryDirectory()  # removed at the end
    >>> tmp = ctx.name
    >>> root = create_store(Path(tmp) / "u.zarr", spec_json=spec.canonical_json(), settings={}, points=spec.points(), smooth_mu=np.array([1.0]), smooth_kind="exact")
    >>> upgrade(root); root.attrs["schema_version"] == SCHEMA_VERSION
    True
    """
    n = root["status"].shape[0]
    m = root["smooth_status"].shape[0]
    coords = {"coordinates": " ".join(point_axes(root))}
    with defer_sigint():
        if "code" not in root:
            _arr(root, "code", (n,), (POINT_CHUNK,), str, "", ["point"], coords)
        if "smooth_code" not in root:
            _arr(root, "smooth_code", (m,), (SMOOTH_CHUNK,), str, "", ["smooth"])
        root.attrs["schema_version"] = SCHEMA_VERSION  # last: the arrays are there
