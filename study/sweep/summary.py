"""What a sweep reports when it ends: the store's counts and this run's, as a dict and as lines.

Units contract: times in seconds, rates in tasks per minute; counts of points.
"""

from __future__ import annotations

import numpy as np

from study.store.schema import STATUS_NAMES, open_group


def store_counts(path) -> dict:
    """The store's points and smooth references by status (one read of each ``status``).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from study.spec import load_preset
    >>> from study.sweep.run import create_store_for
    >>> from study.sweep.summary import store_counts
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = create_store_for(load_preset("tiny"), Path(tmp) / "s.zarr")
    ...     c = store_counts(Path(tmp) / "s.zarr")
    >>> c["n_points"], c["counts"]["pending"], c["smooth_counts"]["pending"], c["counts"]["done"]
    (4, 4, 2, 0)
    """
    root = open_group(path)
    status = root["status"][:]
    sstatus = root["smooth_status"][:]
    return {
        "n_points": int(status.size),
        "counts": {name: int(np.sum(status == c)) for c, name in STATUS_NAMES.items()},
        "smooth_counts": {name: int(np.sum(sstatus == c)) for c, name in STATUS_NAMES.items()},
    }


def summary(path, run: dict, counts: dict) -> dict:
    """The summary of one run: the store's counts and what this run did.

    Returns
    -------
    dict
        ``store``, ``run_id``, ``n_points``, ``counts``, ``smooth_counts``, ``run_points``,
        ``run_done``, ``run_failed``, ``run_smooth``, ``resubmitted``, ``wall_time_s``,
        ``points_per_min``, ``workers``, ``n_tasks`` (this run's tasks: 0 when nothing was left
        to run), ``interrupted``, ``stopped``.

    Examples
    --------
    A run that settled 3 points and 1 smooth reference in 30 s: 8 tasks per minute.

    >>> import tempfile
    >>> from pathlib import Path
    >>> from study.spec import load_preset
    >>> from study.sweep.loop import zero_counts
    >>> from study.sweep.run import create_store_for
    >>> from study.sweep.summary import summary
    >>> counts = zero_counts() | {"done": 2, "failed": 1, "smooth_done": 1, "wall_time_s": 30.0}
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = create_store_for(load_preset("tiny"), Path(tmp) / "s.zarr")
    ...     s = summary(Path(tmp) / "s.zarr", {"run_id": "ab12cd34", "workers": 2}, counts)
    >>> s["run_points"], s["run_smooth"], s["points_per_min"], s["counts"]["pending"]
    (3, 1, 8.0, 4)
    """
    n_run = counts["done"] + counts["failed"]
    n_smooth = counts["smooth_done"] + counts["smooth_failed"]
    wall = counts["wall_time_s"]
    return {
        "store": str(path),
        "run_id": run["run_id"],
        **store_counts(path),
        "run_points": n_run,
        "run_done": counts["done"],
        "run_failed": counts["failed"],
        "run_smooth": n_smooth,
        "resubmitted": counts.get("resubmitted", 0),
        "wall_time_s": wall,
        "points_per_min": 60.0 * (n_run + n_smooth) / wall if wall > 0 else float("nan"),
        "workers": run.get("workers"),
        "n_tasks": run.get("n_tasks", 0),
        "interrupted": counts.get("interrupted", False),
        "stopped": counts.get("stopped"),
    }


def format_summary(s: dict) -> str:
    """Human-readable lines of a sweep summary (for the CLI).

    Examples
    --------
    >>> from study.sweep.summary import format_summary
    >>> s = {"store": "s.zarr", "run_id": "ab12cd34", "workers": 2, "run_done": 3, "run_failed": 1,
    ...      "run_smooth": 2, "wall_time_s": 6.0, "points_per_min": 60.0, "n_points": 4,
    ...      "counts": {"done": 3, "failed": 1, "pending": 0},
    ...      "smooth_counts": {"done": 2, "failed": 0, "pending": 0}}
    >>> print(format_summary(s).splitlines()[1])
      this run: 3 done, 1 failed, 2 smooth references in 6.0 s (60.0 tasks/min)
    >>> s.update(n_tasks=0, run_done=0, run_failed=0, run_smooth=0, wall_time_s=0.0, workers=0)
    >>> print(format_summary(s).splitlines()[0])
    store s.zarr (run ab12cd34, no cluster started: nothing left to run)
    """
    c = s["counts"]
    if s.get("n_tasks") == 0:  # nothing was left to run: no cluster started, no rate
        lines = [
            f"store {s['store']} (run {s['run_id']}, no cluster started: nothing left to run)",
            "  this run: 0 done, 0 failed, 0 smooth references",
        ]
    else:
        lines = [
            f"store {s['store']} (run {s['run_id']}, {s['workers']} workers)",
            f"  this run: {s['run_done']} done, {s['run_failed']} failed, {s['run_smooth']} "
            f"smooth references in {s['wall_time_s']:.1f} s ({s['points_per_min']:.1f} tasks/min)",
        ]
    lines += [
        f"  store: {s['n_points']} points: {c['done']} done, {c['failed']} failed, "
        f"{c['pending']} pending; smooth references {s['smooth_counts']}",
    ]
    if s.get("resubmitted"):
        lines.append(f"  {s['resubmitted']} tasks rerun after a lost worker")
    if s.get("interrupted"):
        lines.append("  interrupted: rerun the same command to resume")
    if c["failed"]:
        lines.append("  failed points: see `ripple status` (rerun with --retry-failed)")
    return "\n".join(lines)
