"""Run, resume or extend a sweep into its store: the writer lease, the points to run, the run's
record in the provenance.

Units contract: points are (xi1, xi2, mu) as in :mod:`solver.params`, with ``delta_max``
(c_r^2 / R) and the stage ``stiffness`` (3 pi R w / (c_r^2 / R)) where the study has them as axes;
the stored results keep the solver's units (see :mod:`study.store`); times in seconds.

:func:`run_sweep` and :func:`extend_sweep` take the store's writer lease (:mod:`study.store.lease`)
before they read which points to run and keep it until the run's provenance record is written and
the store's metadata consolidated; :func:`_run_tasks` starts (or reuses) the client and runs the
loop of :mod:`study.sweep.loop`.
"""

from __future__ import annotations

import contextlib
import json
import logging
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from solver.status import DISK_FULL, SCHEDULER_LOST
from study.spec import SweepSpec, as_spec
from study.store import lease as _lease
from study.store.provenance import now_iso
from study.store.schema import FAILED, PENDING, open_group, point_axes, reference_delta_max
from study.store.writer import StoreWriter, consolidated_on_exit, create_store
from study.sweep.client import (
    COMM_LOGGERS,
    close_client,
    losses_per_error,
    quiet_logs,
    start_client,
)
from study.sweep.loop import (
    DEFAULT_OPTIONS,
    RunOptions,
    SweepStopped,
    disk_full,
    execute,
    zero_counts,
)
from study.sweep.summary import summary
from study.sweep.tasks import heaviest_first, new_run_id, task_list

#: Smooth-reference table size when mu is sampled (log-spaced over the spec's mu range).
N_SMOOTH_TABLE = 10


def smooth_table_for(spec: SweepSpec) -> tuple[np.ndarray, str]:
    """The mu values of the smooth-sphere references a spec needs, and the table's kind.

    ``exact`` when mu takes a finite set of values (a grid, or mu given as a list in a sampled spec);
    ``table`` (``N_SMOOTH_TABLE`` log-spaced values over the bounds, interpolated by the rule of
    :mod:`study.smooth_reference`)
    when mu itself is sampled.

    Examples
    --------
    >>> from study.spec import SweepSpec, load_preset
    >>> from study.sweep.run import smooth_table_for
    >>> mu, kind = smooth_table_for(load_preset("tiny"))  # mu = [1.0, 1.5]
    >>> mu.tolist(), kind
    ([1.0, 1.5], 'exact')
    >>> spec = SweepSpec.from_dict({"axes": {"xi1": [4.0], "xi2": [0.05], "mu": {"min": 1.0, "max": 4.0}}, "sample": {"method": "sobol", "n": 4}})
    >>> mu, kind = smooth_table_for(spec)
    >>> kind, mu.size == N_SMOOTH_TABLE, mu[[0, -1]].tolist()
    ('table', True, [1.0, 4.0])
    """
    mu, finite = spec.mu_values()
    if finite:
        return np.unique(mu), "exact"
    return np.geomspace(mu[0], mu[1], N_SMOOTH_TABLE), "table"


def _check_spec(root, spec: SweepSpec, path) -> None:
    stored = root.attrs.get("spec")
    given = spec.canonical_json()
    a, b = json.loads(stored), json.loads(given)
    # the description is prose, not part of the study: editing it must not block a resume
    a.pop("description", None)
    b.pop("description", None)
    if a == b:
        return
    diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    raise ValueError(
        f"{path} holds a different sweep (sections differ: {diff}); refusing to merge. "
        f"Stored spec: {stored} -- given spec: {given}. Use the stored spec to resume "
        "(see `ripple status`), or a new --store path."
    )


def _run_tasks(
    path,
    select_points: np.ndarray,
    select_smooth: np.ndarray,
    *,
    mode: str,
    run_id: str,
    lease: _lease.Lease,
    workers=None,
    scheduler=None,
    client=None,
    progress=True,
    callback=None,
    window=None,
    pin_cpus: bool = False,
    security: Any | None = None,
    options: RunOptions = DEFAULT_OPTIONS,
) -> dict:
    lease.set_run(run_id, mode)  # ripple status names the run writing now (refine: each batch)
    writer = StoreWriter(path, lease=lease)
    tasks = heaviest_first(
        task_list(writer, select_points, select_smooth), dict(writer.root.attrs["settings"])
    )
    owned = None
    if not tasks:  # nothing to do: no cluster to start
        return summary(path, {"run_id": run_id, "workers": 0}, zero_counts())
    if client is None:
        client, cluster = start_client(workers, scheduler, pin_cpus=pin_cpus, security=security)
        owned = (client, cluster)
    run = {
        "run_id": run_id,
        "mode": mode,
        "started": now_iso(),
        "scheduler": scheduler or ("external client" if owned is None else "LocalCluster"),
        "workers": len(client.nthreads()),
        "pin_cpus": bool(pin_cpus and owned is not None),
        "n_tasks": len(tasks),
        "settings": writer.root.attrs["settings"],
        "point_timeout_s": options.point_timeout_s,
        "max_worker_losses": options.max_worker_losses,
    }
    counts = zero_counts()
    # the run is on record from its start: one that is killed (no finally runs) stays known by
    # its run id, with ``finished`` null, instead of leaving points whose run nobody knows
    writer.add_run({**run, "finished": None})
    per_error = losses_per_error(client)
    try:
        try:
            # the sweep says in one line what stopped it: Dask's INFO on a closed comm is noise
            with quiet_logs(COMM_LOGGERS, logging.WARNING):
                execute(
                    writer,
                    tasks,
                    client,
                    run_id,
                    progress=progress,
                    callback=callback,
                    window=window,
                    options=options,
                    losses_per_error=per_error,
                    counts=counts,
                )
        finally:
            try:
                _close_run(writer, run, counts)
            finally:
                if owned is not None:
                    close_client(*owned, scheduler_lost=counts.get("stopped") == SCHEDULER_LOST)
    except SweepStopped as stop:
        stop.summary = summary(path, run, counts)  # the store as the stop left it
        raise
    return summary(path, run, counts)


def _close_run(writer: StoreWriter, run: dict, counts: dict) -> None:
    """The derived columns and the run's finished record; a full disk here stops the sweep too."""
    try:
        writer.update_derived()
        run.update(
            finished=now_iso(),
            done=counts["done"],
            failed=counts["failed"],
            smooth_done=counts["smooth_done"],
            smooth_failed=counts["smooth_failed"],
            resubmitted=counts.get("resubmitted", 0),
            interrupted=bool(counts.get("interrupted", True)),
            stopped=counts.get("stopped"),
            wall_time_s=counts["wall_time_s"],
        )
        writer.add_run(run)
    except OSError as exc:
        if not disk_full(exc):
            raise
        counts["stopped"] = counts.get("stopped") or DISK_FULL
        raise SweepStopped(
            DISK_FULL,
            f"the disk is full: the run's record in {writer.path} was not completed "
            f"({exc.strerror}; `ripple status` shows it as not finished)",
        ) from exc


@contextlib.contextmanager
def _writing(path: Path, run_id: str, command: str, wait, log) -> Iterator[_lease.Lease]:
    """The store's writer lease for the block, and its metadata consolidated when the block ends:
    the points to run are chosen by the lease's holder alone, so two sweeps never compute the
    same point, and creating a new store is exclusive too."""
    with (
        _lease.held(path, run_id=run_id, command=command, wait=wait, log=log or _stderr) as lease,
        consolidated_on_exit(path, lease),
    ):
        yield lease


def _run_status(path, want: list[int], **run) -> dict:
    """Run the store's points and smooth references whose status is in ``want``."""
    root = open_group(path, mode="r")
    sel = np.flatnonzero(np.isin(root["status"][:], want))
    ssel = np.flatnonzero(np.isin(root["smooth_status"][:], want))
    return _run_tasks(path, sel, ssel, **run)


def create_store_for(spec: SweepSpec, path: str | Path):
    """A new store for ``spec`` at ``path``, every point and smooth reference pending.

    Examples
    --------
    >>> import tempfile
    >>> from study.spec import load_preset
    >>> from study.store.schema import PENDING
    >>> from study.sweep.run import create_store_for
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     root = create_store_for(load_preset("tiny"), Path(tmp) / "s.zarr")
    ...     status, smooth = root["status"][:], root["smooth_status"][:]
    >>> status.size, smooth.size, bool((status == PENDING).all() and (smooth == PENDING).all())
    (4, 2, True)
    """
    smu, kind = smooth_table_for(spec)
    return create_store(
        path,
        spec_json=spec.canonical_json(),
        settings=spec.settings().to_dict(),
        points=spec.points(),
        smooth_mu=smu,
        smooth_kind=kind,
        grid_axes=spec.grid_axes() if spec.is_grid else None,
        grid_index=spec.grid_index() if spec.is_grid else None,
        delta_max=spec.delta_max,
        axes=spec.point_axes,
        smooth_delta_max=_reference_delta_max(spec),
        surface=spec.geometry[0],
        offset=spec.geometry[1],
    )


def _reference_delta_max(spec: SweepSpec) -> float:
    """The smooth references' deepest approach: the study's, or its axis' smallest value."""
    if "delta_max" not in spec.axes:
        return float(spec.delta_max)
    ax = spec.axes["delta_max"]
    return float(ax.min if ax.is_sampled else np.min(ax.grid_values()))


def run_sweep(
    spec: SweepSpec | dict | str | Path,
    store_path: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    retry_failed: bool = False,
    progress: bool = True,
    callback: Callable[[dict], None] | None = None,
    window: int | None = None,
    pin_cpus: bool = False,
    wait: bool | float = False,
    log: Callable[[str], None] | None = None,
    point_timeout_s: float | None = None,
    max_worker_losses: int | None = None,
    security: Any | None = None,
    stall_s: float | None = None,
) -> dict:
    """Run (or resume) a sweep into a Zarr store.

    Parameters
    ----------
    spec : SweepSpec, dict, path or preset name
        The study (see :mod:`study.spec`).
    store_path : str or Path
        The store; created if missing.  An existing store must hold the same spec (canonical JSON),
        and then only its points not yet done run (pending; with ``retry_failed`` also failed).
    workers : int, optional
        Local worker processes (default: the cores available).  Ignored with ``scheduler``/``client``.
    scheduler : str, optional
        Address of a running Dask scheduler to use instead of a local cluster.
    client : distributed.Client, optional
        An existing client to reuse (left open).
    retry_failed : bool
        Also rerun points (and smooth references) stored as failed.
    progress : bool
        Show a tqdm bar (only on a terminal).
    callback : callable, optional
        Called with each task record after it is received (e.g. to stop a sweep from a test).
    window : int, optional
        Tasks in flight (default 3x the worker threads).
    pin_cpus : bool
        Pin the local cluster's workers to a CPU each and the client to the rest (see
        :func:`start_client`); only when this call starts the cluster.
    wait : bool or float
        If another process holds the store's writer lease (:mod:`study.store.lease`): False
        refuses at once, True waits until it is released or stale, a number waits that many
        seconds at most.
    log : callable, optional
        Receives the lease's notices (taking over a stale lease, waiting); default: stderr.
    point_timeout_s : float, optional
        Each point's time limit in seconds (default: the spec's ``[run] point_timeout_s``, else
        none).  A point past it is stopped (its process killed) and stored as failed with code
        ``timeout``; with ``retry_failed`` a larger limit reruns it.
    max_worker_losses : int, optional
        Lost worker processes after which a point is stored as failed with code ``worker_lost``
        (default: the spec's ``[run] max_worker_losses``, 3).
    security : distributed.Security, optional
        TLS settings for a ``tls://`` scheduler (:func:`study.sweep.client.security`); default:
        Dask's configuration.
    stall_s : float, optional
        Seconds with tasks in flight, none of them on a worker and no record received, after
        which the sweep stops (code ``no_progress``; default :data:`study.sweep.loop.STALL_S`).

    Returns
    -------
    dict
        Counts in the store by status, this run's done/failed counts, wall time, points per minute,
        run id (:func:`study.sweep.summary.summary`).

    Raises
    ------
    ValueError
        Invalid spec or option, or a store holding a different spec.
    study.store.lease.LeaseHeld
        Another live process writes the store (at once, or after ``wait`` seconds).
    study.sweep.loop.SweepStopped
        The disk filled up, the scheduler was lost or the cluster made no progress for
        ``stall_s``: what was written is kept, the message says how many points are stored, and
        the same call resumes.
    KeyboardInterrupt
        After the store has been left consistent.

    Examples
    --------
    A whole run starts a Dask cluster (see ``tests/test_sweep.py``); a bad option is refused
    before the store is even created:

    >>> import tempfile
    >>> from study.sweep.run import run_sweep
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     run_sweep("tiny", Path(tmp) / "s.zarr", point_timeout_s=-1)
    Traceback (most recent call last):
    ValueError: point_timeout_s = -1 is outside (0, inf) seconds (leave it out: none)
    """
    from study.spec import check_point_timeout, check_worker_losses

    spec = as_spec(spec)
    path = Path(store_path)
    settings = spec.settings().to_dict()
    options = RunOptions(
        point_timeout_s=check_point_timeout(
            "point_timeout_s",
            spec.point_timeout_s if point_timeout_s is None else point_timeout_s,
        ),
        max_worker_losses=check_worker_losses(
            "max_worker_losses",
            spec.max_worker_losses if max_worker_losses is None else max_worker_losses,
        ),
        stall_s=check_point_timeout("stall_s", stall_s),  # the same range: (0, inf) seconds
    )
    mode = "retry-failed" if retry_failed else "sweep"
    run_id = new_run_id()
    with _writing(path, run_id, mode, wait, log) as lease:
        if path.exists():
            root = open_group(path, mode="r")
            _check_spec(root, spec, path)
            if dict(root.attrs.get("settings", {})) != settings:
                warnings.warn(
                    f"{path}: the solver settings resolved now differ from the store's; resumed "
                    "points run with the store's settings",
                    stacklevel=2,
                )
        else:
            create_store_for(spec, path)
        return _run_status(
            path,
            [PENDING, FAILED] if retry_failed else [PENDING],
            workers=workers,
            scheduler=scheduler,
            client=client,
            progress=progress,
            callback=callback,
            window=window,
            mode=mode,
            run_id=run_id,
            lease=lease,
            pin_cpus=pin_cpus,
            security=security,
            options=options,
        )


def _stderr(msg: str) -> None:
    """Default sink of the lease's notices: one line on stderr."""
    sys.stderr.write(f"ripple: {msg}\n")
    sys.stderr.flush()


def _smooth_needed(table_mu: np.ndarray, kind: str, new_mu: np.ndarray) -> np.ndarray:
    """New smooth-reference mu for appended points: exact mu unless a 'table' (>= 4 entries)
    already brackets it."""
    new_mu = np.unique(new_mu)
    have = np.asarray(table_mu, float)
    covered = np.array([np.any(np.isclose(have, m, rtol=1e-12, atol=0.0)) for m in new_mu], bool)
    if kind == "table" and have.size >= 4:
        covered |= (new_mu >= have.min()) & (new_mu <= have.max())
    return new_mu[~covered]


def extend_sweep(
    store_path: str | Path,
    points: np.ndarray,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    progress: bool = False,
    callback: Callable[[dict], None] | None = None,
    pin_cpus: bool = False,
    wait: bool | float = False,
    log: Callable[[str], None] | None = None,
    options: RunOptions = DEFAULT_OPTIONS,
    security: Any | None = None,
) -> dict:
    """Append off-grid points to an existing store and run them (plus any new smooth references).

    Parameters
    ----------
    store_path : str or Path
        An existing study store.
    points : ndarray, shape (n, len(point_axes))
        The new points' coordinates, the store's ``point_axes`` (xi1, xi2, mu, then delta_max
        and/or stiffness where the study has them as axes), validated like a
        :class:`solver.params.Scene` (and a stiffness in [0, inf]).  Points already in the store
        are not appended again.
    workers, scheduler, client, progress, callback, pin_cpus, wait, log, security
        As for :func:`run_sweep` (the points are appended under the store's writer lease).
    options : study.sweep.loop.RunOptions
        The time limit per point and the lost workers allowed (default: none, 3).

    Returns
    -------
    dict
        The :func:`run_sweep` summary plus ``indices`` (store row of every input point, in input
        order) and ``n_appended``.  Also reruns points that were still pending.

    Raises
    ------
    ValueError
        ``points`` of the wrong shape or outside the scene's domain (nothing is written).
    study.store.lease.LeaseHeld
        Another live process writes the store.

    Examples
    --------
    A whole run starts a Dask cluster (see ``tests/test_sweep.py``); a point outside the scene's
    domain is refused and nothing is appended:

    >>> import tempfile
    >>> from study.spec import load_preset
    >>> from study.sweep.run import create_store_for, extend_sweep
    >>> from study.sweep.summary import store_counts
    >>> tmp = tempfile.TemporaryDirectory()  # removed when the example ends
    >>> _ = create_store_for(load_preset("tiny"), Path(tmp.name) / "s.zarr")
    >>> extend_sweep(Path(tmp.name) / "s.zarr", np.array([[4.0, 0.05, -1.0]]))
    Traceback (most recent call last):
    ValueError: points[0] (xi1=4, xi2=0.05, mu=-1): mu = -1 is outside the allowed range (0, 20]
    >>> store_counts(Path(tmp.name) / "s.zarr")["n_points"]  # the tiny preset's 4, unchanged
    4
    >>> tmp.cleanup()
    """
    from solver.params import Scene
    from study.spec import check_stiffness
    from study.spec_keys import check_axis_value

    path = Path(store_path)
    root = open_group(path, mode="r")
    axes = point_axes(root)
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != len(axes):
        raise ValueError(
            f"points has shape {pts.shape}; expected (n, {len(axes)}) columns {', '.join(axes)}"
        )
    jd = axes.index("delta_max") if "delta_max" in axes else None
    jk = axes.index("stiffness") if "stiffness" in axes else None
    for i, row in enumerate(pts):
        where = ", ".join(f"{a}={v:g}" for a, v in zip(axes, row, strict=True))
        try:
            Scene(*row[:3], reference_delta_max(root) if jd is None else row[jd])
            if jk is not None:
                check_stiffness("stiffness", row[jk])
            if "offset_x" in axes:
                check_axis_value("offset_x", "offset_x", row[axes.index("offset_x")])
        except ValueError as exc:
            raise ValueError(f"points[{i}] ({where}): {exc}") from None
    run_id = new_run_id()
    with _writing(path, run_id, "extend", wait, log) as lease:
        writer = StoreWriter(path, lease=lease)
        have = writer.points()
        lookup = {tuple(p): i for i, p in enumerate(have.tolist())}
        indices = np.full(len(pts), -1, dtype=np.int64)
        new_rows: list[list[float]] = []
        new_pos: dict[tuple, int] = {}
        for k, p in enumerate(pts.tolist()):
            t = tuple(p)
            if t in lookup:
                indices[k] = lookup[t]
            elif t in new_pos:
                indices[k] = -2 - new_pos[t]
            else:
                new_pos[t] = len(new_rows)
                indices[k] = -2 - new_pos[t]
                new_rows.append(p)
        if new_rows:
            rows = writer.append_points(np.array(new_rows))
            neg = indices <= -2
            indices[neg] = rows[-2 - indices[neg]]
            smu = _smooth_needed(
                writer.smooth_table()["mu"],
                root.attrs.get("smooth_kind", "exact"),
                np.array(new_rows)[:, 2],
            )  # (per mu only: see task_list)
            if smu.size:
                writer.append_smooth(smu)
        out = _run_status(
            path,
            [PENDING],
            workers=workers,
            scheduler=scheduler,
            client=client,
            progress=progress,
            callback=callback,
            mode="extend",
            run_id=run_id,
            lease=lease,
            pin_cpus=pin_cpus,
            security=security,
            options=options,
        )
    out["indices"] = indices
    out["n_appended"] = len(new_rows)
    return out
