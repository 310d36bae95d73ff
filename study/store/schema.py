"""What a study store holds: its schema version, status and source codes, arrays, units, chunks.

Units contract: the units each quantity is stored in (:data:`UNITS`), the solver's own (see
:mod:`solver.result`): forces in 3 pi R w (compressive positive), approach ``delta`` in
c_r^2 / R, ``d`` in eps, contact radius in c_r, dissipated energy in 3 pi w c_r^2; the scene axes
xi1, xi2, mu dimensionless.

Layout (schema version :data:`SCHEMA_VERSION` = 3; see ``docs/store.md``): a flat ``point``
dimension with coordinate arrays ``xi1``, ``xi2``, ``mu`` (and ``delta_max``, ``stiffness`` where
the study has them as axes: attribute ``point_axes``); per-point scalars; the curves of a
branch in one array ``approach`` / ``retraction`` on ``(point, field, step)`` with lengths
``approach_n`` / ``retraction_n``; the smooth-sphere reference table on ``smooth``; group
attributes for the spec, the solver settings, units and provenance.

Standard library only (zarr is imported by :func:`open_group` when it runs): the lease and the
CLI import this package without paying for numpy or zarr.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: 3: each point's and smooth reference's code (``code``, ``smooth_code``: ``ok`` or why it failed,
#: the vocabulary of :mod:`solver.status`).  2: the curves of a branch in one array
#: ``(point, field, step)`` (one chunk per point and branch instead of one per field: a fifth of
#: the chunk writes).  1: one array per field.
SCHEMA_VERSION = 3
#: The versions this code opens: a version-2 store reads with empty codes, and its next writer
#: adds the code arrays and stamps version 3 (:func:`study.store.writer.upgrade`).
READABLE_VERSIONS = (2, 3)
#: status code -> name; the store keeps the codes (int8), readers decode them.
STATUS_NAMES: dict[int, str] = {0: "pending", 1: "done", 2: "failed"}
STATUS_CODES: dict[str, int] = {v: k for k, v in STATUS_NAMES.items()}
PENDING, DONE, FAILED = 0, 1, 2
#: source code -> name: where a point came from.
SOURCE_NAMES: dict[int, str] = {0: "spec", 1: "extend"}
#: Chunk length along ``point`` and ``smooth`` for the scalar arrays.
POINT_CHUNK = 512
SMOOTH_CHUNK = 64
#: Initial padded curve length (grown with resize when a curve is longer).
CURVE_CHUNK = 512
BRANCHES = ("approach", "retraction")
CURVE_FIELDS = ("d", "delta", "force", "contact_radius", "contact_fraction")

UNITS = {
    "xi1": "k c_r (dimensionless ripple wavenumber)",
    "xi2": "3 pi A R / (4 c_r^2) (dimensionless ripple amplitude)",
    "mu": "Tabor parameter (R w^2 / (E*^2 eps^3))^(1/3)",
    "delta_max": "c_r^2 / R",
    "stiffness": "3 pi R w / (c_r^2 / R) (stage spring K; inf: displacement control)",
    "offset_x": "sqrt(R eps) (sphere axis minus the surface's origin, along X)",
    "force": "3 pi R w, compressive positive",
    "pull_off_force": "3 pi R w (magnitude of the most tensile load on retraction)",
    "dissipated_energy": "3 pi w c_r^2 (loop integral of F dDelta)",
    "d": "eps (gap-equation approach D)",
    "delta": "c_r^2 / R (Guduru approach Delta)",
    "contact_radius": "c_r",
    "contact_fraction": "dimensionless",
    "wall_time_s": "seconds",
}

# The per-point scalar arrays by kind; the float fills are NaN so that pending and failed points
# never read as valid numbers.
POINT_FLOATS = (
    "pull_off_force",
    "dissipated_energy",
    "pull_off_smooth",
    "dissipated_energy_smooth",
    "strengthening_ratio",
    "wall_time_s",
    "max_residual",
)
#: derived from the smooth table (never written from a record; see StoreWriter.update_derived).
DERIVED = ("pull_off_smooth", "dissipated_energy_smooth", "strengthening_ratio")
POINT_INTS = ("n_iterations", "n_steps", "n_jumps", "attempts")
POINT_STRINGS = (
    "code",
    "message",
    "traceback",
    "warnings",
    "model",
    "run_id",
    "worker",
    "finished_at",
)
#: The string arrays schema 3 added (point and smooth): "" when a writer upgrades an older store,
#: and read as "" from one not yet upgraded.
ADDED_IN_3 = ("code", "smooth_code")
#: what a failed point keeps: diagnostics, never the (unconverged) physics numbers.
VALID_ONLY = ("pull_off_force", "dissipated_energy")
SMOOTH_FLOATS = ("pull_off_force", "dissipated_energy", "wall_time_s", "max_residual")
SMOOTH_INTS = ("n_iterations", "attempts")
SMOOTH_STRINGS = ("code", "message", "traceback", "run_id")
DESCRIPTIONS = {
    "xi1": "ripple wavenumber xi1 = k c_r",
    "xi2": "ripple amplitude xi2 = 3 pi A R / (4 c_r^2)",
    "mu": "Tabor parameter",
    "delta_max": "deepest approach Delta_max of the point (an axis of the study)",
    "stiffness": "stage stiffness K of the point (an axis of the study; 0: load control)",
    "offset_x": "where the sphere lands along X from the surface's origin (a crest line of "
    "waviness, the ripples' centre; an axis of the study)",
    "status": "0 pending, 1 done, 2 failed (written last)",
    "source": "0 from the spec, 1 appended by extend_sweep",
    "grid_index": "index of the point on the grid axes (point_axes); -1 off the grid",
    "pull_off_force": "pull-off force F_c (NaN unless status is done)",
    "dissipated_energy": "dissipated energy of the cycle (NaN unless done)",
    "pull_off_smooth": "smooth-sphere pull-off F_c,smooth at the same mu (from the smooth table)",
    "dissipated_energy_smooth": "smooth-sphere dissipated energy at the same mu",
    "strengthening_ratio": "F_c / F_c,smooth (> 1: the ripples strengthen)",
    "converged": "the solver converged at every step",
    "code": "ok, or why the point failed (solver.status: the solver's code, or timeout, "
    "worker_lost, crashed, raised, task_error); empty while pending",
    "attempts": "how many times a result was written for this point",
    "run_id": "the sweep run that wrote the point",
    "message": "solver message, or the error of a failed point",
    "traceback": "last lines of the traceback of a point that raised",
    "warnings": "JSON list of solver warnings, {code, message} each (solver.status)",
    "resolution": "JSON of the resolution the solver chose",
}


#: The point coordinates of a store written before a run parameter could be an axis.
CORE_AXES = ("xi1", "xi2", "mu")


def point_axes(root) -> tuple[str, ...]:
    """A store's point coordinates: ``xi1, xi2, mu`` and the run parameters that are axes of its
    study (``delta_max``, ``stiffness``; attribute ``point_axes``, absent in earlier stores).

    Examples
    --------
    >>> point_axes(type("Root", (), {"attrs": {}})())  # a store written before extra axes
    ('xi1', 'xi2', 'mu')
    """
    return tuple(root.attrs.get("point_axes", CORE_AXES))


def reference_delta_max(root) -> float:
    """The deepest approach the smooth-sphere references run at: the study's ``delta_max``, or,
    where it is an axis, the attribute ``smooth_delta_max`` (the axis' smallest value).

    Examples
    --------
    >>> reference_delta_max(type("Root", (), {"attrs": {"delta_max": None, "smooth_delta_max": 0.5}})())
    0.5
    """
    v = root.attrs.get("smooth_delta_max")
    return float(root.attrs["delta_max"] if v is None else v)


#: The surface of a store written before studies could name one (attribute ``surface``).
DEFAULT_SURFACE = "concentric"


def study_surface(root) -> tuple[str, tuple[float, float]]:
    """A store's surface (``concentric`` or ``waviness``, :mod:`solver.surface`) and the sphere's
    offset ``(x, y)`` in sqrt(R eps) (attributes ``surface`` and ``offset``; a store written
    before them is concentric and centred).  With an ``offset_x`` axis the points carry x.

    Examples
    --------
    >>> study_surface(type("Root", (), {"attrs": {}})())
    ('concentric', (0.0, 0.0))
    """
    off = root.attrs.get("offset") or (0.0, 0.0)
    return str(root.attrs.get("surface") or DEFAULT_SURFACE), (float(off[0]), float(off[1]))


def point_unit(name: str) -> str | None:
    """The unit of the per-point array ``name`` (its smooth and derived columns included).

    Examples
    --------
    >>> point_unit("pull_off_smooth") == UNITS["pull_off_force"]
    True
    """
    for key in ("pull_off", "dissipated_energy", "wall_time_s"):
        if name.startswith(key):
            return UNITS["pull_off_force" if key == "pull_off" else key]
    return UNITS.get(name)


#: What a path that is no study store is not (the same words from every command).
_NOT_A_STORE = "not a study store (the folder `ripple sweep --store PATH` writes)"


def _kind(exc: Exception) -> str:
    import zarr.errors

    if isinstance(exc, zarr.errors.ContainsArrayError):
        return "it holds one Zarr array, not the group of a store"
    return "it holds no Zarr group"


def not_ours(path: Path) -> None:
    """Raise, in the project's words, where ``path`` cannot be a store: nothing there, a regular
    file, an empty folder.  Costs a ``stat`` and a directory listing, no zarr import: commands
    call it before loading their libraries, so that a wrong path fails at once.

    Raises
    ------
    FileNotFoundError
        Nothing at ``path``.
    ValueError
        A regular file, or an empty folder, at ``path``.
    """
    if not path.exists():
        raise FileNotFoundError(f"no store at {path}")
    if not path.is_dir():
        raise ValueError(f"{path} is a file, {_NOT_A_STORE}")
    if not any(path.iterdir()):
        raise ValueError(f"{path} is an empty folder, {_NOT_A_STORE}")


def open_group(path: str | Path, mode: str = "r") -> Any:
    """Open an existing store's root group, checking it is one of ours (this schema version).

    The metadata is always read from the arrays themselves, never from the consolidated copy a
    finished sweep leaves (:func:`study.store.writer.consolidate`): the snapshot rule of the
    readers and every resize of the writer need the shapes as they are on disk now, and a
    consolidated copy is stale from the first write of the next run.

    Parameters
    ----------
    path : str or Path
        The store directory.
    mode : {"r", "r+"}
        Zarr's access mode.

    Returns
    -------
    zarr.Group

    Raises
    ------
    FileNotFoundError
        No store at ``path``.
    ValueError
        A regular file, an empty folder, a Zarr array or a group that is no study store, or a
        store of a schema version other than :data:`READABLE_VERSIONS` (each left as it is).

    Examples
    --------
    >>> open_group("no-such-store.zarr")
    Traceback (most recent call last):
    FileNotFoundError: no store at no-such-store.zarr
    """
    import zarr

    path = Path(path)
    not_ours(path)
    import zarr.errors

    try:
        root = zarr.open_group(str(path), mode=mode, use_consolidated=False)
    except (zarr.errors.GroupNotFoundError, zarr.errors.ContainsArrayError) as exc:
        # (zarr's own words name its internals: "No group found in store ... at path ''")
        raise ValueError(f"{path} is {_NOT_A_STORE}: {_kind(exc)}") from None
    ver = root.attrs.get("schema_version")
    if ver is None:
        raise ValueError(
            f"{path} is a Zarr group but {_NOT_A_STORE}: it has no schema_version (written by "
            "something other than ripple sweep); it is left as it is"
        )
    if ver not in READABLE_VERSIONS:
        hint = (
            " (one array per curve field, written by version 0.1.0 before the curves of a branch "
            "were merged); it is left as it is: rerun the sweep into a new store"
            if ver == 1
            else ""
        )
        raise ValueError(
            f"{path}: schema_version = {ver!r}; this code reads schema versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}{hint}"
        )
    return root
