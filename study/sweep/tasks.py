"""What a sweep submits: one task per point (or smooth reference), its key, and the records the
client makes itself for a task that came back without one.

Units contract: a task is ``(kind, index, xi1, xi2, mu, delta_max, stiffness, geometry)`` with the
scene in :mod:`solver.params`' units, ``delta_max`` in c_r^2 / R, ``stiffness`` in
3 pi R w / (c_r^2 / R) (None: the store's settings) and ``geometry`` the surface and the sphere's
offset in sqrt(R eps) (None: concentric, centred); times in seconds.
"""

from __future__ import annotations

import uuid

import numpy as np

from study.store.schema import reference_delta_max, study_surface


def new_run_id() -> str:
    """Short random id of one sweep invocation (part of every task key).

    Examples
    --------
    >>> from study.sweep.tasks import new_run_id
    >>> a, b = new_run_id(), new_run_id()
    >>> len(a), int(a, 16) >= 0, a != b  # 8 hex digits, fresh each call
    (8, True, True)
    """
    return uuid.uuid4().hex[:8]


def task_key(task: tuple, run_id: str, attempt: int = 0) -> str:
    """``bem-<index>-<runid>`` (``smooth-...`` for a smooth reference), ``-<attempt>`` appended
    when a point is resubmitted after a lost worker: a fresh key per submission, so Dask never
    hands back a stale or erred result of an earlier one.

    Examples
    --------
    >>> from study.sweep.tasks import task_key
    >>> task_key(("point", 7), "ab12cd34"), task_key(("point", 7), "ab12cd34", attempt=2)
    ('bem-7-ab12cd34', 'bem-7-ab12cd34-2')
    >>> task_key(("smooth", 0), "ab12cd34")
    'smooth-0-ab12cd34'
    """
    key = f"{'bem' if task[0] == 'point' else 'smooth'}-{task[1]}-{run_id}"
    return key if attempt == 0 else f"{key}-{attempt}"


def failed_record(task: tuple, run_id: str, code: str, message: str) -> dict:
    """A failed record the client writes for a task that brought back none (code of
    :mod:`solver.status`: ``worker_lost``, ``task_error``).

    Examples
    --------
    >>> from solver.status import WORKER_LOST
    >>> from study.sweep.tasks import failed_record
    >>> rec = failed_record(("point", 7, 4.0, 0.05, 1.0), "ab12cd34", WORKER_LOST, "lost 3 workers")
    >>> rec["index"], rec["kind"], rec["status"], rec["code"], rec["converged"]
    (7, 'point', 'failed', 'worker_lost', False)
    """
    return {
        "index": task[1],
        "kind": task[0],
        "run_id": run_id,
        "status": "failed",
        "code": code,
        "message": message,
        "traceback": "",
        "converged": False,
    }


def task_list(writer, select_points, select_smooth) -> list[tuple]:
    """The tasks ``(kind, index, xi1, xi2, mu, delta_max, stiffness, geometry)`` of the selected
    rows of a store, smooth references first (cheap, and every point's ratio needs one).

    ``delta_max`` is the point's where it is an axis, else the store's; ``stiffness`` the point's
    where it is an axis, else None (the store's settings).  The smooth references run at
    :func:`study.store.schema.reference_delta_max` and the store's settings (with a stiffness
    axis: displacement control; a smooth sphere's F_c does not depend on either: measured at
    mu = 1, delta_max 0.5 and 2 agree to 8e-6, K = inf and 0 to 2e-4 relative).  ``geometry``
    is the study's surface and offset (:func:`study.store.schema.study_surface`; the point's
    ``offset_x`` where it is an axis), None for a concentric, centred study (and for the smooth
    references: a smooth sphere has neither).

    Examples
    --------
    The ``tiny`` preset's store: 2 smooth references (mu = 1, 1.5), then its 4 points:

    >>> import pathlib, tempfile
    >>> from study.spec import load_preset
    >>> from study.store.writer import StoreWriter
    >>> from study.sweep.run import create_store_for
    >>> from study.sweep.tasks import task_list
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = create_store_for(load_preset("tiny"), pathlib.Path(tmp) / "s.zarr")
    ...     tasks = task_list(StoreWriter(pathlib.Path(tmp) / "s.zarr"), [0, 3], [0, 1])
    >>> [t[:2] for t in tasks]
    [('smooth', 0), ('smooth', 1), ('point', 0), ('point', 3)]
    >>> tasks[3][2:5], tasks[3][6:]  # (xi1, xi2, mu); the store's stiffness, concentric
    ((4.0, 0.05, 1.5), (None, None))
    """
    pts = writer.points()
    axes = writer.axes
    ref_dm = reference_delta_max(writer.root)
    surface, offset = study_surface(writer.root)
    smu = writer.smooth_table()["mu"]
    tasks = [("smooth", int(j), 0.0, 0.0, float(smu[j]), ref_dm, None, None) for j in select_smooth]
    jd = axes.index("delta_max") if "delta_max" in axes else None
    jk = axes.index("stiffness") if "stiffness" in axes else None
    jo = axes.index("offset_x") if "offset_x" in axes else None
    for i in np.asarray(select_points, dtype=np.int64):
        row = pts[i]
        dm = ref_dm if jd is None else float(row[jd])
        k = None if jk is None else float(row[jk])
        off = offset if jo is None else (float(row[jo]), offset[1])
        geometry = None
        if surface != "concentric" or off != (0.0, 0.0) or jo is not None:
            geometry = {"surface": surface, "offset": list(off)}
        tasks.append(("point", int(i), *map(float, row[:3]), dm, k, geometry))
    return tasks


#: :func:`expected_seconds`' rough cost laws ``t0 (n / n0)^power``, by eye from single-core runs on
#: the 2-core AMD EPYC (default settings).  The radial cycle, ``n`` the annuli of the scene's
#: uniform fine mesh (``Resolution.uniform_edges``; the moving mesh holds fewer): ~0.1 s at 167
#: (mu = 1, d_rho = 0.12), ~200 s at 6750 ((50, 0.4), mu = 10).  The 2D cycle, ``n`` the grid's
#: unknowns: ~1.3 s at 576 (straight ripples 3.27, 0.2, mu = 1: a 48^2 grid's quarter), 14 s at
#: 4624, 55 s at 10725 (mu = 2).  Only their order matters: it sets which points start first.
RADIAL_COST = (0.1, 167, 2.0)
GRID_COST = (1.3, 576, 1.3)


def expected_seconds(task: tuple, settings: dict) -> float:
    """A rough single-core time of one point task (:data:`RADIAL_COST`, :data:`GRID_COST`) from
    the size of the mesh or grid it will run on; 0 for a scene that cannot be sized (the worker
    reports why).  What :func:`heaviest_first` orders by.

    Examples
    --------
    >>> from solver.settings import Settings
    >>> wavy = {"surface": "waviness", "offset": [0.0, 0.0]}
    >>> small = expected_seconds(("point", 0, 3.27, 0.2, 1.0, 1.0, None, wavy), Settings().to_dict())
    >>> large = expected_seconds(("point", 1, 6.06, 0.2, 2.0, 1.0, None, wavy), Settings().to_dict())
    >>> 1.0 < small < 2.0, large > 5 * small
    (True, True)
    """
    from solver.params import Scene
    from solver.run import MODEL_2D, as_scene, choose_model, grid_for
    from solver.settings import Settings

    _kind, _i, xi1, xi2, mu, dm, _k, geometry = task
    try:
        params = Scene(xi1, xi2, mu, dm).to_dict()
        if geometry is not None:
            params |= {"surface": geometry["surface"], "offset": tuple(geometry["offset"])}
        s = Settings.from_dict(settings)
        scene, scene2d = as_scene(params)
        if choose_model(scene2d, s)[0] == MODEL_2D:
            grid, mirror = grid_for(scene2d, s)
            t0, n0, power = GRID_COST
            n = grid.cells / (4 if mirror else 1)
        else:
            t0, n0, power = RADIAL_COST
            n = s.resolve(scene).uniform_edges().size - 1
    except (ValueError, TypeError, KeyError):
        return 0.0
    return t0 * (n / n0) ** power


def heaviest_first(tasks: list[tuple], settings: dict) -> list[tuple]:
    """The tasks with the smooth references first (as :func:`task_list` gives them) and the
    points by :func:`expected_seconds`, longest first (ties in their order): the longest-first
    rule keeps the last wave from waiting on one long point (the ``waviness`` preset's
    measured times, each point given in turn to the less busy of 2 workers: 445 s in index
    order, 425 s longest first).

    Examples
    --------
    >>> from solver.settings import Settings
    >>> t = [("smooth", 0, 0.0, 0.0, 1.0, 1.0, None, None),
    ...      ("point", 0, 3.0, 0.05, 1.0, 1.0, None, None),
    ...      ("point", 1, 12.0, 0.05, 10.0, 1.0, None, None)]
    >>> [(k, i) for k, i, *_ in heaviest_first(t, Settings().to_dict())]
    [('smooth', 0), ('point', 1), ('point', 0)]
    """
    smooth = [t for t in tasks if t[0] != "point"]
    points = [t for t in tasks if t[0] == "point"]
    cost = [expected_seconds(t, settings) for t in points]
    order = sorted(range(len(points)), key=lambda j: -cost[j])
    return smooth + [points[j] for j in order]
