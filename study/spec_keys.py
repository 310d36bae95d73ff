"""The keys of a sweep spec and the checks of its run values: one home for the spec's vocabulary.

Units contract: as :mod:`study.spec` (axes dimensionless, ``point_timeout_s`` in seconds, the stage
stiffness K in ``3 pi R w / (c_r^2 / R)``).  The checks raise a ValueError naming the field, its
value and the allowed range.
"""

from __future__ import annotations

import math

from solver.params import RANGES, check_value
from solver.surface import MAX_OFFSET

AXES: tuple[str, ...] = ("xi1", "xi2", "mu")
#: Run parameters that may also be axes of a study (in this order after AXES in a point's columns).
EXTRA_AXES: tuple[str, ...] = ("delta_max", "stiffness", "offset_x")
#: The ``[run]`` key an extra axis stands for where it is given once under ``[run]``.
RUN_OF_AXIS: dict[str, str] = {"offset_x": "offset"}
#: ``[run] surface``: the surfaces a study may sweep (solver.surface.SURFACES less the height map,
#: which has no (xi1, xi2) to sweep); concentric, the default, is every earlier study's.
SURFACES: tuple[str, ...] = ("concentric", "waviness")
SCALES: tuple[str, ...] = ("linear", "log")
SAMPLE_METHODS: tuple[str, ...] = ("sobol", "lhs")
TOP_KEYS: tuple[str, ...] = ("description", "axes", "sample", "run", "solver")
RUN_KEYS: tuple[str, ...] = (
    "delta_max", "stiffness", "surface", "offset", "point_timeout_s", "max_worker_losses",
)  # fmt: skip
#: ``[run]`` keys that say how the sweep runs, not what it computes: they stay out of the study's
#: identity (:meth:`SweepSpec.canonical_json`), so a resume may change them (a larger time limit
#: for ``--retry-failed``); each run's provenance record keeps the values it ran with.
EXECUTION_KEYS: tuple[str, ...] = ("point_timeout_s", "max_worker_losses")
#: Default ``[run] max_worker_losses``: a point whose worker process is lost this many times is
#: stored as failed (code ``worker_lost``) instead of being rerun again.
MAX_WORKER_LOSSES = 3
SAMPLE_KEYS: tuple[str, ...] = ("method", "n", "seed")
RANGE_KEYS: tuple[str, ...] = ("min", "max", "num", "scale")
#: Largest number of points one spec may expand to (a typo guard, not a hard limit of the store).
MAX_POINTS = 200_000


def refuse_unknown(where: str, given, known) -> None:
    """A ValueError naming ``where``, the keys of ``given`` not in ``known``, and ``known``.

    >>> refuse_unknown("run", {"delta_max": 1, "dmax": 2}, ("delta_max", "stiffness"))
    Traceback (most recent call last):
    ValueError: run: unknown key(s) ['dmax']; known keys: ['delta_max', 'stiffness']
    """
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; known keys: {list(known)}")


def check_axis_value(field_name: str, axis: str, value) -> float:
    """One value of the axis ``axis`` as a float in that parameter's range (:data:`RANGES`).

    >>> check_axis_value("axes.mu[0]", "mu", 2)
    2.0
    """
    if isinstance(value, bool):  # bool is an int in Python; a typo here should not become 0/1
        raise ValueError(f"{field_name} must be a number, got {value!r}")
    if axis == "stiffness":
        return check_stiffness(field_name, value)
    if axis == "offset_x":
        return check_value(field_name, value, -MAX_OFFSET, MAX_OFFSET)
    lo, hi, lo_in, hi_in = RANGES[axis]
    return check_value(field_name, value, lo, hi, lo_in, hi_in)


def _as_float(field_name: str, value, what: str = "a number") -> float:
    """``value`` as a float, or a ValueError naming ``field_name`` and ``what`` it must be."""
    if isinstance(value, bool):  # bool is an int in Python; a typo here should not become 0/1
        raise ValueError(f"{field_name} must be {what}, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field_name} = {value!r} is not {what}") from None


def check_stiffness(field_name: str, value) -> float:
    """The stage stiffness K as a float in ``[0, inf]`` (``inf``: displacement control, ``0``: load
    control), or a ValueError naming ``field_name`` and that range.

    >>> check_stiffness("run.stiffness", "inf"), check_stiffness("run.stiffness", 0)
    (inf, 0.0)
    >>> check_stiffness("run.stiffness", -1)
    Traceback (most recent call last):
    ValueError: run.stiffness = -1 is outside [0, inf] (0: load control)
    """
    k = _as_float(field_name, value)
    if math.isnan(k) or k < 0.0:
        raise ValueError(f"{field_name} = {value!r} is outside [0, inf] (0: load control)")
    return k


def check_point_timeout(field_name: str, value) -> float | None:
    """A point's time limit in seconds: None (no limit) or a finite number > 0, else a ValueError
    naming ``field_name`` and that range.

    >>> check_point_timeout("run.point_timeout_s", 600), check_point_timeout("t", None)
    (600.0, None)
    """
    if value is None:
        return None
    t = _as_float(field_name, value, "a number of seconds")
    if not (math.isfinite(t) and t > 0.0):
        raise ValueError(
            f"{field_name} = {value!r} is outside (0, inf) seconds (leave it out: none)"
        )
    return t


def check_worker_losses(field_name: str, value) -> int:
    """How many lost workers mark a point failed: an integer >= 1, else a ValueError naming
    ``field_name`` and that range.

    >>> check_worker_losses("run.max_worker_losses", 0)
    Traceback (most recent call last):
    ValueError: run.max_worker_losses = 0 must be an integer >= 1
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{field_name} = {value!r} must be an integer >= 1")
    return int(value)


def check_surface(field_name: str, value) -> str:
    """A study's surface, one of :data:`SURFACES`, else a ValueError naming ``field_name``."""
    if value not in SURFACES:
        raise ValueError(f"{field_name} = {value!r} is not one of {', '.join(SURFACES)}")
    return str(value)


def check_offset(field_name: str, value) -> tuple[float, float]:
    """The sphere's offset ``[x, y]`` (or ``x``: ``y = 0``) in sqrt(R eps), each in
    ``[-MAX_OFFSET, MAX_OFFSET]``, else a ValueError naming ``field_name``."""
    vals = [value] if isinstance(value, (int, float)) and not isinstance(value, bool) else value
    if not isinstance(vals, (list, tuple)) or not 1 <= len(vals) <= 2:
        raise ValueError(f"{field_name} = {value!r} must be [x, y] (or x), units sqrt(R eps)")
    off = [check_axis_value(f"{field_name}[{i}]", "offset_x", v) for i, v in enumerate(vals)]
    return (off[0], off[1] if len(off) > 1 else 0.0)
