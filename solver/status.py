"""One vocabulary for what went wrong or deserves a warning: a code and a message.

Units contract: none (codes and text).

From the numba kernels (integer codes, below: numba needs plain ints) through the linear solves,
Newton and the path follower up to :attr:`solver.result.Result.warnings`, every failure or flag
carries one of the string codes of this module; tests and analysis match codes, people read
messages.  A :class:`Flag` is a ``str`` (its message) with a ``.code``, so printing a warning
shows its text and JSON records carry both (``{"code": ..., "message": ...}``).
"""

from __future__ import annotations

# --- integer codes of the numba kernels (solver.system.reduced_kernels) -----------------------------
#: Kernel status codes, returned by ``newton_core`` and ``pcg``.
K_OK, K_REFACTOR, K_INDEFINITE, K_GAP_CLOSED, K_MAX_ITER, K_STALLED = 0, 1, 2, 3, 4, 5

# --- codes ------------------------------------------------------------------------------------
#: A solve or step that succeeded.
OK = "ok"
#: Preconditioned CG needs a fresh factor (too many inner iterations with the old one).
SLOW = "slow"
REFACTOR = "refactor"
#: A direction of non-positive curvature: no stable state near the iterate.
INDEFINITE = "indefinite"
#: A gap closed (H <= 0): the iterate crossed the repulsive wall.
GAP_CLOSED = "gap_closed"
#: The iteration limit was reached.
MAX_ITER = "max_iterations"
#: An inner solve or a line search made no progress.
STALLED = "stalled"
#: Newton converged to a state that is not a minimum.
UNSTABLE = "unstable"
#: Newton was bound to end farther from the continuation's prediction than its branch allows (the
#: path follower's branch test, decided before the iteration ends).
OFF_BRANCH = "off_branch"
#: The tangent's linear solve failed.
TANGENT_FAILED = "tangent_failed"
#: The run did not converge (the result's failure; its message says where and why).
NOT_CONVERGED = "not_converged"
#: The run was refused before it started (the mesh or grid exceeds its cap).
TOO_LARGE = "too_large"

# warnings of a converged run
#: The element (cell) spacing exceeds a third of the cohesive zone: lattice trapping.
UNDER_RESOLVED_ZONE = "under_resolved_zone"
#: Fewer than 8 elements (cells) per ripple (surface) wavelength.
UNDER_RESOLVED_RIPPLE = "under_resolved_ripple"
#: The smallest displacement step is much coarser than the automatic one.
COARSE_STEP = "coarse_step"
#: The domain is smaller than the automatic one: the interaction zone may be cut off.
SMALL_DOMAIN = "small_domain"
#: The 2D grid was capped at max_grid_n.
GRID_CAPPED = "grid_capped"
#: The height map does not cover the grid (flat outside).
MAP_SMALL = "map_small"
#: The contact edge snapped over elements at many steps (mesh artefacts).
MESH_ARTEFACTS = "mesh_artefacts"
#: Not detached at the schedule's start: the retraction was extended.
NOT_DETACHED = "not_detached"
#: Load control: the sphere detached and does not come back, so the cycle has no loop (W_d null).
NO_LOOP = "no_loop"
#: The whole equilibrium curve ran on a fixed mesh where the path would have moved one.
FIXED_MESH = "fixed_mesh"
#: The whole equilibrium curve could not be traced (the stable path is unaffected).
CURVE_FAILED = "curve_failed"

#: The kernels' integer codes in this vocabulary.
FROM_KERNEL = {
    K_OK: OK,
    K_REFACTOR: REFACTOR,
    K_INDEFINITE: INDEFINITE,
    K_GAP_CLOSED: GAP_CLOSED,
    K_MAX_ITER: MAX_ITER,
    K_STALLED: STALLED,
}


class Flag(str):
    """A message (the string itself) with its :attr:`code`.

    Equal to its message as a string, so ``print`` and text matching keep working; match codes.

    Examples
    --------
    >>> f = Flag(COARSE_STEP, "coarse displacement control")
    >>> f == "coarse displacement control", f.code, f.to_dict()["code"]
    (True, 'coarse_step', 'coarse_step')
    """

    code: str

    def __new__(cls, code: str, message: str) -> Flag:
        obj = super().__new__(cls, message)
        obj.code = code
        return obj

    def __getnewargs__(self) -> tuple[str, str]:  # pickling (Dask moves results between processes)
        return (self.code, str(self))

    @property
    def message(self) -> str:
        return str(self)

    def __repr__(self) -> str:
        return f"Flag({self.code!r}, {str(self)!r})"

    def to_dict(self) -> dict:
        return {"code": self.code, "message": str(self)}

    @classmethod
    def from_any(cls, value) -> Flag:
        """A flag from a record: a ``{"code", "message"}`` mapping, a Flag, or the plain message
        of older records (code ``""``)."""
        if isinstance(value, Flag):
            return value
        if isinstance(value, dict):
            return cls(str(value.get("code", "")), str(value.get("message", "")))
        return cls("", str(value))


def codes(flags) -> list[str]:
    """The codes of a list of flags (plain strings count as code ``""``).

    Examples
    --------
    >>> codes([Flag(COARSE_STEP, "coarse"), "an old plain message"])
    ['coarse_step', '']
    """
    return [getattr(f, "code", "") for f in flags]


class NotConverged(Exception):
    """No stable equilibrium was reached; ``code`` says why (one of this module's codes).

    Examples
    --------
    >>> e = NotConverged(MAX_ITER, "no convergence in 30 iterations")
    >>> e.code, e.flag.code
    ('max_iterations', 'max_iterations')
    """

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code

    @property
    def flag(self) -> Flag:
        return Flag(self.code, str(self))


# --- the study's codes (study.sweep, study.store): a point's failure outside the solver, and why a
# sweep stopped.  A failed point's code is stored with it (the store's ``code`` array); the solver's
# own failures keep the codes above.
#: A point's record: the solve raised an exception (its message and traceback are kept).
RAISED = "raised"
#: A point ran past the sweep's ``point_timeout_s`` and was stopped (its process killed).
TIMEOUT = "timeout"
#: The worker process running a point was lost ``max_worker_losses`` times; the point is not rerun.
WORKER_LOST = "worker_lost"
#: The isolated process solving a point died (a signal: a crash in compiled code, the OOM killer).
CRASHED = "crashed"
#: Dask reported an error of the task itself (not of the solve), e.g. a result it could not move.
TASK_ERROR = "task_error"
#: A sweep stopped: the store's disk is full (ENOSPC); what was written before is kept.
DISK_FULL = "disk_full"
#: A sweep stopped: the client lost its connection to the Dask scheduler.
SCHEDULER_LOST = "scheduler_lost"
#: A sweep stopped: Ctrl-C (SIGINT) or SIGTERM.
INTERRUPTED = "interrupted"
#: A sweep stopped: tasks in flight, none of them on a worker, nothing received for too long.
NO_PROGRESS = "no_progress"
#: The codes of a point that failed outside the solver (besides ``Result.code``'s, e.g.
#: ``not_converged``, ``too_large``), as a store's ``code`` array holds them.
STUDY_POINT_CODES = (RAISED, TIMEOUT, WORKER_LOST, CRASHED, TASK_ERROR)
#: Why a sweep stopped before its last point (the run record's ``stopped``).
SWEEP_STOP_CODES = (DISK_FULL, SCHEDULER_LOST, INTERRUPTED, NO_PROGRESS)

# --- the curve fit's codes (study.fit_curve): bad data refused, doubtful data warned, and why the
# fit left the closed form for the BEM.
#: A data row holds NaN or a cell that is no number.
FIT_NAN = "nan_row"
#: The stage moved back within one branch (approach or retraction).
FIT_NON_MONOTONE = "non_monotone_stage"
#: Too few points on a branch to fit.
FIT_TOO_FEW = "too_few_points"
#: The retraction ends still in contact: the record stops before the sphere came off.
FIT_NO_DETACHMENT = "no_detachment"
#: A column's unit is missing or unknown.
FIT_UNIT = "unit"
#: The loads imply a work of adhesion outside any surface energy for the stated sphere (a warning).
FIT_LOAD_SCALE = "load_scale"
#: Guduru's full-contact solution does not hold for the fitted ripple: conditions (12) and (13) fail.
FIT_GUDURU_INVALID = "guduru_invalid"
#: The closed form's misfit lies far above the data's noise.
FIT_MISFIT = "misfit_above_noise"
#: The least-squares fit did not converge (its numbers are not reported as valid).
FIT_NOT_CONVERGED = "fit_not_converged"
#: The BEM's answer still moves with mu at the cap (the JKR-limit extrapolation).
FIT_MU_MOVING = "mu_still_moving"
#: The zero-range closed form's finite-range bias could not be removed, or was bounded and made
#: part of the intervals (study.fit_curve.finite_range).
FIT_FINITE_RANGE = "finite_range"
#: A free unknown the record does not determine (no interval is reported for it).
FIT_NOT_IDENTIFIABLE = "not_identifiable"
