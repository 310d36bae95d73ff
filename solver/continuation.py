"""The whole equilibrium curve: pseudo-arc-length continuation in (u, D) through its folds.

Units contract: gap-equation units (``u``, ``D``, ``H`` in eps, energies in (8 w / 3) R eps),
forces ``F`` in 3 pi R w; :func:`trace` returns them in these units and
:func:`to_curve` converts to the result's (Delta in c_r^2 / R, C in c_r).

The displacement-controlled path only visits states where the Hessian ``S + diag(A P')`` is
positive definite; its Cholesky-based machinery does not apply on the unstable branches in
between.  Here the equilibrium ``R(u, D) = S u - A P(g0 - D - u) = 0`` is followed as a curve in
``(u, D)`` with the arc length in the inner product ``<x, y> = u.v / n + D_x D_y`` (each annulus
weighs ``1/n``: a step moves the contact's displacement and D alike).  Each step predicts along
the tangent and corrects by chord-Newton on ``R = 0`` plus the arc-length constraint; the
bordered ``(n + 1)`` system is solved by block elimination with the symmetric-indefinite factor
(LDL^T, lapack ``dsytrf``) of the Hessian, which also gives the Hessian's inertia at every state:
``n_negative`` is the number of its negative eigenvalues (0: stable under displacement control).
Near a fold the Hessian is nearly singular, but its factor solves ``Hess y = dR/dD`` with ``y``
dominated by the null vector, which is the fold's tangent: the bordered system itself stays
regular and the chord iteration converges through it.

The curve runs from the separated start (the path's ``d_start``) along the branch of growing
contact until D first reaches ``d_max``: every state of the displacement-controlled cycle lies on
that part (the approach sits at the first up-crossing of each D, the retraction goes back along
smaller contacts).  Below mu = 3 it runs on the path's uniform mesh; on the JKR side its mesh
moves with the contact edge as the path's does (:class:`MovingMesh`), and only where that fails
on the uniform mesh of the same fine spacing (flagged in the result).

Stable stretches are the path's own (:func:`trace_from_path`, what ``run_point`` does): every
state the path records is a certified stable equilibrium, so the curve takes the path's runs
between jumps (:mod:`solver.path_states`) as they are, and continuation goes only from a run's
end (the state before a jump, on its own mesh) through the fold and the unstable stretches until
it meets, on a stable stretch, a state of a run not yet taken (Newton from the walk at that
state's D lands on it, on the branch: the path's own branch and jump tests), whose run it takes
from there.  On the JKR side the continuation's steps are short (the edge crosses about one
element a step: the discrete curve turns with every node the edge passes, and no predictor
tried, tangent, curvature, cubic or the path's transport of the edge, lets a corrector reach
further), so the stretches the path walks in long steps are not walked again.
:func:`trace` traces the whole curve by continuation, for checks and where no path is given.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sl

from solver.adaptive_mesh import FITS, OUTSIDE, MeshPlan, refinement_set
from solver.params import Scene
from solver.path import BRANCH_ABS, BRANCH_REL, JUMP_ABS, MOVE_PER_D
from solver.result import Curve
from solver.settings import Resolution, Settings
from solver.status import CURVE_FAILED, FIXED_MESH, Flag, NotConverged
from solver.substrate.axisym import radial_mesh
from solver.system.axisym import H_START_MIN, AxisymSystem
from solver.system.descent import step_limit
from solver.transport import predict_gap
from solver.units import ENERGY_PER_FD, FORCE_PER_P, d_to_delta

__all__ = [
    "CurveTrace", "energy_balance", "equilibrium_curve", "inertia", "to_curve", "trace",
    "trace_from_path",
]  # fmt: skip

_sytrf = sl.lapack.dsytrf
_sytrs = sl.lapack.dsytrs
_ssytrf = sl.lapack.ssytrf
_ssytrs = sl.lapack.ssytrs

#: Chord-Newton iterations per step before the step is halved; the corrector converges when the
#: largest update of u and D is below the path's Newton tolerance.
MAX_CHORD = 30
#: A chord iteration contracting the update by less than this factor refreshes the factor at the
#: iterate, at most MAX_REFRESH times a step (then a failing step is halved).
SLOW_CHORD = 0.5
MAX_REFRESH = 1
#: From the path's states (trace_from_path) the corrector factors the Hessian at its prediction
#: and then iterates the chord with it: a step moves the edge by several elements, where the last
#: state's factor no longer contracts (A2's ripple at mu = 10: 15% fewer steps and factorizations
#: than refreshing at the third iterate).
FRESH_FACTOR = True
#: Step control: a step may move D by at most the schedule step and any u by at most what the
#: path allows a schedule step (solver.path.MOVE_PER_D max(1, mu) dD + JUMP_ABS: near the edge a
#: node's gap closes by ~2 eps over one cohesive zone); steps grow by GROW after an easy corrector
#: (at most EASY iterations) and halve on failure, down to MIN_STEP of the first.  (A step that
#: needed 6-10 chord iterations is near the chord's reach; growing it made the next one fail and
#: be halved: at EASY = 5, A2's ripple at mu = 10 takes 1330 steps, 2448 factorizations and 11409
#: chord iterations against 1462, 3130 and 16605 at 10, with the same 4 folds; at 4 the curve at
#: mu = 5 shows 8 folds instead of 4.)
GROW = 1.5
EASY = 5
MIN_STEP = 1e-4
#: A step whose inertia changes by more than one is halved (two folds in one step would hide an
#: unstable stretch), down to the smallest step.
MAX_STEPS = 20000
#: Largest mesh the dense curve tracing takes (one symmetric-indefinite factorization per step:
#: ~n^3/3 flops, 0.45 Gflop at 1500 annuli).
MAX_CURVE_NODES = 1500
#: The moving mesh also refines where the gap is within this (eps) beyond the path's band.
NECK_SHIFT = 2.0
#: Meeting the path (trace_from_path): from a stable state whose tangent's D rate is at least
#: SPLICE_TD (at a fold the tangent predicts nothing at fixed D), a path state within a schedule
#: step ahead whose force lies within SPLICE_PRE of the branch's linear extrapolation (branches
#: at one D differ by O(0.1)) is tried, at most SPLICE_TRIES times; it is on the branch where
#: Newton there lands on its force to SPLICE_F (the two meshes' discretizations differ by
#: ~1e-5; one mesh: Newton's tolerance).  The reach (SPLICE_REACH) scales with the D rate, so
#: a prediction never moves u by more than 1.5 of the walk's own steps: the rate need only stay
#: off the fold itself.  (At 0.05 the walk traced the steep stable branch past A2's pull-off fold
#: at mu = 20 for ~390 more states, rates 0.01-0.05, before it met the path; the same folds.)
SPLICE_TD = 0.01
SPLICE_PRE = 0.05
SPLICE_TRIES = 3
SPLICE_F = 1e-3
#: A path state is tried only within this many of the walk's next D advance (a Newton from
#: farther out starts in the edge's soft mode; the walk gets there anyway).
SPLICE_REACH = 1.5


def inertia(ldu: np.ndarray, ipiv: np.ndarray) -> int:
    """Negative eigenvalues of a symmetric matrix from its ``dsytrf`` factor (``lower=1``): by
    Sylvester's law of inertia those of the block-diagonal ``D`` (1x1 and 2x2 pivots; a 2x2
    block is marked by two equal negative pivots)."""
    diag = np.diag(ldu)
    one = ipiv > 0
    neg = int(np.count_nonzero(diag[one] < 0.0))
    k_two = np.flatnonzero(~one)
    for k in k_two[::2]:  # the first row of each 2x2 block
        a, b, c = ldu[k, k], ldu[k + 1, k], ldu[k + 1, k + 1]
        det = a * c - b * b
        neg += 1 if det < 0.0 else (2 if a + c < 0.0 else 0)
    return neg


@dataclass
class CurveTrace:
    """The traced states in arc-length order (gap-equation units)."""

    d: list = field(default_factory=list)
    force: list = field(default_factory=list)
    energy: list = field(default_factory=list)
    contact_radius: list = field(default_factory=list)
    n_negative: list = field(default_factory=list)
    #: dD/ds at each state (the tangent's D component, unit arc length): folds where it changes sign
    d_rate: list = field(default_factory=list)
    #: dF/ds at each state (from the tangent: dH/ds = -tD - tu)
    f_rate: list = field(default_factory=list)
    #: the displacement of each state, where asked for (``trace(..., keep=True)``)
    u: list = field(default_factory=list)
    keep: bool = False
    #: the moving mesh: E_old - E_new summed over the rebuilds (keeps the energy continuous),
    #: how many rebuilds and the largest mesh
    energy_offset: float = 0.0
    n_remesh: int = 0
    n_nodes_max: int = 0
    n_factor: int = 0
    n_iterations: int = 0
    #: states taken from the displacement-controlled path (trace_from_path)
    n_path_states: int = 0
    #: rebuilds of the moving mesh after which the state's inertia differs (no fold recorded)
    remesh_inertia: int = 0
    wall_time_s: float = math.nan
    message: str = ""
    complete: bool = False

    #: ``(D, F, change of n_negative)`` at each fold, located where dD/ds = 0 (Illinois in arc
    #: length between the two states whose inertia differs)
    folds: list = field(default_factory=list)


class _Eq:
    """Residual, Hessian and the bordered solves of the radial system at one point (u, D)."""

    def __init__(self, system, u: np.ndarray, d: float):
        self.sys = system
        self.u, self.d = u, d
        h = system.gap(u, d)
        if h.min() <= 0.0:
            raise NotConverged("gap_closed", "gap closed on the equilibrium curve")
        self.h = h
        self.p, self.dp, self.psi = system.law(h)
        self.r = system.stiff @ u - system.area * self.p
        self.b = system.area * self.dp  # dR/dD
        self.fit_cache = None  # (MovingMesh.fit of this state: its zone and the outcome)

    def factor(self, single: bool = False):
        """Factor the Hessian and return its number of negative eigenvalues; ``single``: in single
        precision, for a corrector's chord only (its solves are then accurate to ~1e-7 relative,
        which slows the chord's linear convergence by as little; the inertia that marks a
        state's stability always comes from a double-precision factor, and None is returned)."""
        hess = self.sys.hessian(self.dp)
        n = hess.shape[0]
        if single:
            ldu, ipiv, info = _ssytrf(hess.astype(np.float32), lower=1, lwork=max(1, 64 * n),
                                      overwrite_a=1)  # fmt: skip
        else:
            ldu, ipiv, info = _sytrf(hess, lower=1, lwork=max(1, 64 * n), overwrite_a=1)
        if info < 0:
            raise NotConverged("stalled", "symmetric-indefinite factorization failed")
        self.fac = (ldu, ipiv)
        self.y = self.solve(self.b)
        return None if single else inertia(ldu, ipiv)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        ldu, ipiv = self.fac
        if ldu.dtype == np.float32:
            x, info = _ssytrs(ldu, ipiv, rhs.astype(np.float32)[:, None], lower=1)
        else:
            x, info = _sytrs(ldu, ipiv, rhs[:, None], lower=1)
        if info != 0:
            raise NotConverged("stalled", "symmetric-indefinite solve failed")
        return x[:, 0].astype(float)

    def energy(self) -> float:
        return 0.5 * float(self.u @ (self.sys.stiff @ self.u)) + float(self.sys.area @ self.psi)

    def force(self) -> float:
        return self.sys.force(self.p)


def _tangent(eq: _Eq, n: int, prev: tuple[np.ndarray, float] | None):
    """Unit tangent (tu, tD) at ``eq`` (its factor made), oriented along ``prev``: R_u tu + R_D tD
    = 0, so tu = -tD y with Hess y = R_D."""
    tu, td = -eq.y, 1.0
    norm = math.sqrt(float(tu @ tu) / n + td * td)
    tu, td = tu / norm, td / norm
    if prev is not None and float(tu @ prev[0]) / n + td * prev[1] < 0.0:
        tu, td = -tu, -td
    return tu, td


class MovingMesh:
    """The path's moving fine zone (:mod:`solver.adaptive_mesh`) for the curve: a mesh fine only
    around the contact edges, rebuilt around the state when the edge nears its boundary."""

    def __init__(self, plan, zone, make_system):
        self.plan, self.zone, self.make_system = plan, zone, make_system

    @staticmethod
    def refine(rho: np.ndarray, h: np.ndarray) -> list[tuple[float, float]]:
        """Where the mesh must be fine: the path's refinement set (1.05 < H < 3) and the same
        band NECK_SHIFT farther out in the gap, where the curve's unstable branch forms the neck
        before any gap is within the path's band (the path jumps over it)."""
        return refinement_set(rho, h) + refinement_set(rho, h - NECK_SHIFT)

    def fit(self, eq: _Eq) -> int:
        # (asked twice of an accepted state: once as the step's test, once for the rebuild)
        cached = getattr(eq, "fit_cache", None)
        if cached is not None and cached[0] is self.zone:
            return cached[1]
        fit = self.plan.fit(self.zone, self.refine(eq.sys.op.rho, eq.h))
        eq.fit_cache = (self.zone, fit)
        return fit

    def rebuild(self, eq: _Eq, tu: np.ndarray, td: float, tol: float):
        """The state of ``eq`` on a new mesh around it: the gap carried over, then corrected on
        the new mesh across the curve (the bordered system with the carried tangent: regular at
        folds too); with the energy offset old - new of the carried state (as solver.remesh
        does).  ``(state, tangent (tu, td), offset)``."""
        rho = eq.sys.op.rho
        edges, zone = self.plan.edges(self.refine(rho, eq.h))
        system = self.make_system(edges)
        rho2 = system.op.rho
        base = _Eq(system, system.g0 - eq.d - np.interp(rho2, rho, eq.h), eq.d)
        offset = eq.energy() - base.energy()
        base.factor()
        # the tangent carried as the gap's rate dH/ds = -tD - tu, unit length on the new mesh
        n2 = system.n
        tu2 = -td + np.interp(rho2, rho, td + tu)
        norm = math.sqrt(float(tu2 @ tu2) / n2 + td * td)
        tu2, td2 = tu2 / norm, td / norm
        new, _its, _nf = _corrector(base, tu2, td2, 0.0, n2, tol)
        if new is None:
            # the carried state far from the new mesh's (an edge that the old mesh held on
            # coarse elements): Newton, a fresh factor at every iterate
            base.factor()
            new, _its, _nf = _corrector(base, tu2, td2, 0.0, n2, tol, max_refresh=MAX_CHORD)
        if new is None:
            raise NotConverged("max_iterations", "no state on the new mesh")
        self.zone = zone
        return new, (tu2, td2), offset


class _Tracer:
    """One pseudo-arc-length walk along the curve: the state ``eq`` with its inertia ``neg``, unit
    tangent ``(tu, td)``, next step ``ds`` and the curvature of the last step; :meth:`step` takes
    one accepted step (folds located and recorded, the mesh moved) and records the new state."""

    def __init__(self, out: CurveTrace, d_max: float, d_step: float, tol: float, mu: float,
                 mesh: MovingMesh | None):  # fmt: skip
        self.out, self.d_max, self.d_step, self.tol, self.mesh = out, d_max, d_step, tol, mesh
        self.ds = d_step
        self.ds_min = MIN_STEP * d_step
        self.move_u = MOVE_PER_D * max(1.0, mu) * d_step + JUMP_ABS
        #: the path's transport width (solver.transport), for the Newton that meets the path
        self.transport: float | None = None
        #: each corrector factors at its prediction (:func:`_corrector`'s ``fresh``)
        self.fresh = False

    def start(self, eq: _Eq) -> None:
        """Start at ``eq`` towards growing D (its factor made here)."""
        self.eq, self.n = eq, eq.sys.n
        self.neg = eq.factor()
        self.out.n_factor += 1
        self.tu, self.td = _tangent(eq, self.n, (np.zeros(self.n), 1.0))
        self.curv = None

    def fail(self, message: str) -> bool:
        self.out.message = message
        return False

    def remesh(self) -> bool:
        """Where the edge nears the fine zone's boundary: a new mesh around the state, the state
        solved again there across the curve (False: that failed, the message set)."""
        if self.mesh is None or self.mesh.fit(self.eq) == FITS:
            return True
        out = self.out
        try:
            eq, (tu_c, td_c), offset = self.mesh.rebuild(self.eq, self.tu, self.td, self.tol)
        except NotConverged as exc:
            return self.fail(f"remesh failed near D = {self.eq.d:.4g}: {exc}")
        out.energy_offset += offset
        out.n_remesh += 1
        out.n_nodes_max = max(out.n_nodes_max, eq.sys.n)
        self.eq, self.n = eq, eq.sys.n
        neg = eq.factor()
        if neg != self.neg:
            # the same state on the new mesh with another inertia (beside a fold, where an
            # eigenvalue near zero changes sign with the discretization): counted, no fold
            out.remesh_inertia += 1
        self.neg = neg
        out.n_factor += 1
        self.tu, self.td = _tangent(eq, self.n, (tu_c, td_c))
        self.curv = None
        return True

    def step(self) -> bool:
        """One accepted step and its state recorded (False: the curve cannot go on here)."""
        out, eq, n, tol, mesh = self.out, self.eq, self.n, self.tol, self.mesh
        tu, td, neg, ds, ds_min = self.tu, self.td, self.neg, self.ds, self.ds_min
        new = None
        while new is None:
            new, its, nf = _corrector(eq, tu, td, ds, n, tol, self.curv, fresh=self.fresh)
            out.n_factor += nf
            if new is not None:
                du = float(np.max(np.abs(new.u - eq.u)))
                too_far = abs(new.d - eq.d) > 1.000001 * self.d_step or du > self.move_u
                # (a state whose edge left the fine zone is not resolved: a shorter step, but
                # the smallest is taken and the mesh rebuilt around it)
                too_far = too_far or (
                    mesh is not None and ds > 4.0 * ds_min and mesh.fit(new) == OUTSIDE
                )
                if too_far and ds > ds_min:
                    new = None
                else:
                    neg_new = new.factor()
                    out.n_factor += 1
                    if abs(neg_new - neg) > 1 and ds > ds_min:
                        new = None
            if new is None:
                ds *= 0.5
                if ds < ds_min:
                    return self.fail(f"step too small near D = {eq.d:.4g}")
        out.n_iterations += its
        if neg_new != neg:
            # the fold itself joins the curve (its zero eigenvalue counted with the stable side)
            fold = _locate_fold(eq, tu, td, ds, n, tol, new, out)
            out.folds.append((float(fold.d), float(fold.force()), int(neg_new - neg)))
            if fold is not new:
                _record(out, fold, min(neg, neg_new), *_tangent(fold, n, (tu, td)))
        if new.d > self.d_max:
            # the first crossing of d_max: pinned there by Newton at fixed D (chord, this factor)
            new = _at_d(new, self.d_max, tol) or new
            neg_new = new.factor()
            out.n_factor += 1
        tu1, td1 = _tangent(new, n, (tu, td))
        # the curvature for the next predictor: the tangent's change over the arc just walked
        s_len = float(tu @ (new.u - eq.u)) / n + td * (new.d - eq.d)
        self.curv = ((tu1 - tu) / s_len, (td1 - td) / s_len) if s_len > 0.0 else None
        self.tu, self.td = tu1, td1
        self.eq, self.neg = new, neg_new
        if not self.remesh():
            return False
        _record(out, self.eq, self.neg, self.tu, self.td)
        if its <= EASY:
            ds = GROW * ds
        # the next prediction within the step's bounds on D and u (a refused step costs a solve)
        self.ds = min(ds, 8.0 * self.d_step, 0.9 * self.d_step / max(abs(self.td), 1e-12),
                      0.9 * self.move_u / max(float(np.max(np.abs(self.tu))), 1e-12))  # fmt: skip
        return True


def trace(system, d_start: float, d_max: float, d_step: float, tol: float, mu: float = 1.0,
          u0: np.ndarray | None = None, max_iter: int = 500, keep: bool = False,
          mesh: MovingMesh | None = None) -> CurveTrace:  # fmt: skip
    """Trace the equilibrium curve of ``system`` (:class:`solver.system.axisym.AxisymSystem`) from
    the separated state at ``d_start`` until D first reaches ``d_max``, by continuation all the way
    (:func:`trace_from_path` takes the stable stretches from the path instead).

    ``d_step`` bounds the D change per step (the path's schedule step), ``tol`` the corrector's
    largest update (eps).  Raises nothing: a curve that cannot go on ends there with its
    ``message`` (``complete`` False).  ``keep``: the states' displacements too (for checks).
    ``mesh``: the fine zone moves with the contact edge (:class:`MovingMesh`; ``system`` is its
    first mesh), else the curve stays on ``system``'s mesh."""
    t0 = time.perf_counter()
    out = CurveTrace()
    out.keep = keep
    n = system.n
    try:
        st = system.minimize(np.zeros(n) if u0 is None else u0, d_start, tol, max_iter)
    except NotConverged as exc:
        out.message = f"no separated start: {exc}"
        return out
    walk = _Tracer(out, d_max, d_step, tol, mu, mesh)
    walk.start(_Eq(system, st.u.copy(), st.d))
    _record(out, walk.eq, walk.neg, walk.tu, walk.td)
    for _ in range(MAX_STEPS):
        if walk.eq.d >= d_max:
            out.complete = True
            break
        if not walk.step():
            break
    else:
        out.message = f"more than {MAX_STEPS} steps"
    out.wall_time_s = time.perf_counter() - t0
    return out


def trace_from_path(runs: list, d_max: float, d_step: float, tol: float, mu: float = 1.0,
                    max_iter: int = 50, mesh: MovingMesh | None = None,
                    transport: float | None = None, keep: bool = False) -> CurveTrace:  # fmt: skip
    """The curve from the displacement-controlled path's states (:class:`solver.path_states.
    PathRun`: the path's runs between jumps, each on one stable branch) and continuation across
    the rest: the stable stretches are the path's own certified states, and only from a run's end
    (the state before a jump, or a jump's landing) does the curve go on by pseudo-arc-length
    continuation, on the run's own mesh (``mesh``: then moved with the edge), through the folds
    and the unstable stretches, until it meets a state of a run not yet taken on its branch
    (:func:`_meet`): the curve takes that run from there, and so on until D reaches ``d_max``.
    Energies are the path's, shifted per run to join the continuation's continuously."""
    t0 = time.perf_counter()
    out = CurveTrace()
    out.keep = keep
    if not runs or runs[0].direction != "approach":
        out.message = "no path to start from"
        return out
    walk = _Tracer(out, d_max, d_step, tol, mu, mesh)
    walk.transport = transport
    walk.fresh = FRESH_FACTOR
    used, tries = {0}, {}
    run, k, offset = runs[0], 0, 0.0
    for _ in range(len(runs) + 1):
        order = range(len(run.d)) if run.ascending() else range(len(run.d) - 1, -1, -1)
        for i in list(order)[k:]:
            _record_path(out, run, i, offset)
            out.n_path_states += 1
        end = run.last if run.ascending() else run.first
        if end.d >= d_max:
            out.complete = True
            break
        # Resume there: on the run's mesh, the energy continuous with the run's.
        if mesh is not None:
            mesh.zone = end.zone
        eq = _Eq(end.system, end.u.copy(), end.d)
        out.energy_offset = end.energy + offset - eq.energy()
        walk.start(eq)
        if walk.neg != 0:
            out.message = f"the path's state at D = {end.d:.4g} is not stable on the curve"
            break
        if not walk.remesh():
            break
        # From the state before a jump the curve meets another branch only across an unstable
        # stretch (a state of the path beyond the fold on another branch could otherwise be met
        # by Newton across the fold); from a jump's landing it may meet a run of its own branch.
        unstable_seen = not run.ascending()
        met = None
        for _ in range(MAX_STEPS):
            if unstable_seen:
                met = _meet(walk, runs, used, tries, max_iter)
            if met is not None or walk.eq.d >= d_max:
                break
            if not walk.step():
                break
            unstable_seen = unstable_seen or walk.neg > 0
        if met is None:
            out.complete = walk.eq.d >= d_max and not out.message
            break
        j, k, offset = met
        run = runs[j]
        used.add(j)
    out.wall_time_s = time.perf_counter() - t0
    return out


def _meet(walk: _Tracer, runs: list, used: set, tries: dict, max_iter: int):
    """A run not yet taken that continues the walk's stable branch just ahead: for each run its
    first state beyond the walk's D (within a schedule step, its force near the branch's linear
    extrapolation), Newton from the walk's tangent prediction at that D on the walk's mesh must
    land near the prediction (the path's branch test), keep the energy balance across the step (a
    jump would lower the energy below the branch's continuation: the path's jump test) and match
    the state's force (SPLICE_F).  ``(run, index in growing D, energy offset)`` or None."""
    if walk.neg != 0 or walk.td < SPLICE_TD:
        return None
    eq, tu, td = walk.eq, walk.tu, walk.td
    y, f_y = eq.d, eq.force()
    slope = FORCE_PER_P * float(np.sum(eq.sys.area * eq.dp * (-td - tu))) / td  # dF/dD
    cands = []
    for j, r in enumerate(runs):
        if j in used:
            continue
        d = np.asarray(r.d)
        ahead = np.flatnonzero(d > y)
        if ahead.size == 0:
            continue
        i = int(ahead[0] if r.ascending() else ahead[-1])  # the nearest ahead, in growing D
        key = (j, i)
        reach = min(walk.d_step, SPLICE_REACH * walk.ds * td)
        if d[i] - y > reach or tries.get(key, 0) >= SPLICE_TRIES:
            continue
        if abs(r.force[i] - (f_y + slope * (d[i] - y))) > SPLICE_PRE * max(1.0, abs(f_y)):
            continue
        cands.append((d[i], j, i))
    for d_p, j, i in sorted(cands):
        r = runs[j]
        tries[(j, i)] = tries.get((j, i), 0) + 1
        st = None
        for u_pred in _splice_predictions(walk, d_p):
            try:
                st = eq.sys.newton(u_pred, d_p, walk.tol, max_iter)
                break
            except NotConverged:
                pass
        if st is None:
            continue
        move = float(np.max(np.abs(u_pred - eq.u)))
        if float(np.max(np.abs(st.u - u_pred))) > BRANCH_REL * move + BRANCH_ABS:
            continue
        e_y = eq.energy()
        excess = st.energy - e_y - ENERGY_PER_FD * 0.5 * (st.force + f_y) * (d_p - y)
        tol_e = ENERGY_PER_FD * abs(st.force - f_y) * (d_p - y) + 1e-10 * max(1.0, abs(e_y))
        if excess < -tol_e or abs(st.force - r.force[i]) > SPLICE_F * max(1.0, abs(r.force[i])):
            continue
        k = i if r.ascending() else len(r.d) - 1 - i
        return j, k, st.energy + walk.out.energy_offset - r.energy[i]
    return None


def _splice_predictions(walk: _Tracer, d_p: float):
    """Starts for Newton at ``d_p`` on the walk's branch: the path's own predictor (the edge's
    profile carried along in D), where the walk has one, then the tangent's.  Past a fold, where
    the tangent's D rate is still small, the carried profile can overshoot into a start whose
    Hessian is indefinite, which Newton refuses (A2's ripple at mu = 20: each of 63 tries after
    the pull-off fold, so the walk traced ~1300 more states of the stable branch the path had
    already certified); the tangent's prediction lands on the branch there."""
    eq, tu, td = walk.eq, walk.tu, walk.td
    y = eq.d
    if walk.transport is not None:
        h_pred = predict_gap(eq.sys.op.rho, eq.h, (-td - tu) / td, d_p - y, walk.transport)
        yield eq.sys.g0 - d_p - h_pred
    yield eq.u + (d_p - y) * tu / td


def _record_path(out: CurveTrace, run, i: int, offset: float) -> None:
    """A state of the path's ``run`` on the curve: stable (the path certified it); its tangent is
    not known here (NaN rates)."""
    out.d.append(run.d[i])
    out.force.append(run.force[i])
    out.energy.append(run.energy[i] + offset)
    out.contact_radius.append(run.contact_radius[i])
    out.n_negative.append(0)
    out.d_rate.append(math.nan)
    out.f_rate.append(math.nan)
    if out.keep:
        out.u.append(run.u[i])


def _locate_fold(eq: _Eq, tu, td, ds, n, tol, new: _Eq, out: CurveTrace) -> _Eq:
    """The fold between ``eq`` and ``new`` (a step ``ds`` apart): the root of the tangent's D
    rate in arc length (Illinois), each trial a corrector from ``eq``; the bracket's best state
    where the rate does not resolve further."""
    lo, hi = 0.0, ds
    f_lo = td
    f_hi = _tangent(new, n, (tu, td))[1]
    best = (abs(f_hi), new)
    g_lo, g_hi = f_lo, f_hi
    for _ in range(40):
        if hi - lo < 1e-7 * ds:
            break
        s = (lo * g_hi - hi * g_lo) / (g_hi - g_lo) if g_hi != g_lo else 0.5 * (lo + hi)
        if not lo < s < hi:
            s = 0.5 * (lo + hi)
        st, _its, nf = _corrector(eq, tu, td, s, n, tol)
        out.n_factor += nf
        if st is None:
            break
        st.factor()
        out.n_factor += 1
        f_s = _tangent(st, n, (tu, td))[1]
        if abs(f_s) < best[0]:
            best = (abs(f_s), st)
        if abs(f_s) < 1e-10:
            break
        if math.copysign(1.0, f_s) == math.copysign(1.0, f_lo):
            lo, f_lo, g_lo = s, f_s, f_s
            g_hi *= 0.5
        else:
            hi, f_hi, g_hi = s, f_s, f_s
            g_lo *= 0.5
    return best[1]


def _record(out: CurveTrace, eq: _Eq, neg: int, tu: np.ndarray, td: float) -> None:
    rc, _ = eq.sys.contact_measures(eq.h)
    out.d.append(float(eq.d))
    out.force.append(float(eq.force()))
    out.energy.append(eq.energy() + out.energy_offset)
    out.contact_radius.append(rc)
    out.n_negative.append(neg)
    out.d_rate.append(float(td))
    out.f_rate.append(float(FORCE_PER_P * np.sum(eq.sys.area * eq.dp * (-td - tu))))
    if out.keep:
        out.u.append(eq.u.copy())


def _corrector(eq: _Eq, tu, td, ds, n, tol, curv=None, max_refresh: int = MAX_REFRESH,
               fresh: bool = False):  # fmt: skip
    """Predict ``ds`` along the tangent (with the curvature ``curv`` of the last step, if given:
    second order) and correct by chord-Newton on ``R = 0`` and ``<t, x - x_eq> = ds`` with
    ``eq``'s factor, refreshed at the iterate where the chord contracts slowly (the Hessian
    changes fast along a neck's unstable branch); ``fresh``: the factor is the prediction's
    from the first iteration on (Newton's first step, then chord).  ``(state or None,
    iterations, factors)``."""
    u = eq.u + ds * tu
    d = eq.d + ds * td
    if curv is not None:
        u = u + 0.5 * ds**2 * curv[0]
        d = d + 0.5 * ds**2 * curv[1]
    # A prediction may close gaps ahead of a fast edge (the gap is not linear in s there): those
    # nodes start at the wall's reach instead, as the path's Newton does.
    h = eq.sys.g0 - d - u
    low = h < H_START_MIN
    if np.any(low):
        u = u.copy()
        u[low] -= H_START_MIN - h[low]
    fac, refreshed, prev, prev_ratio = eq, 0, math.inf, 0.0
    denom = td - float(tu @ fac.y) / n
    for it in range(1, MAX_CHORD + 1):
        try:
            cur = _Eq(eq.sys, u, d)
        except NotConverged:
            return None, it, refreshed
        if refreshed < max_refresh and (it == 1 if fresh else it > 2 and prev_ratio > SLOW_CHORD):
            cur.factor(single=True)
            fac, refreshed = cur, refreshed + 1
            denom = td - float(tu @ fac.y) / n
        nres = float(tu @ (u - eq.u)) / n + td * (d - eq.d) - ds
        a1 = fac.solve(-cur.r)
        # bordered solve by block elimination: Hess du + R_D dD = -R, <t, (du, dD)> = -N
        dd = (-nres - float(tu @ a1) / n) / denom
        du = a1 - dd * fac.y
        # (no update closes a gap by more than half: the H^-9 wall is stiff)
        alpha = step_limit(cur.h, du + dd)
        u = u + alpha * du
        d = d + alpha * dd
        step = max(float(np.max(np.abs(du))), abs(dd))
        if not math.isfinite(step) or step > 10.0:
            return None, it, refreshed
        if step < tol:
            try:
                return _Eq(eq.sys, u, d), it, refreshed
            except NotConverged:
                return None, it, refreshed
        prev_ratio, prev = step / prev, step
    return None, MAX_CHORD, refreshed


def _at_d(eq: _Eq, d: float, tol: float) -> _Eq | None:
    """The state at fixed ``d`` near ``eq`` (chord-Newton with ``eq``'s factor), or None."""
    u = eq.u.copy()
    for _ in range(3 * MAX_CHORD):
        try:
            cur = _Eq(eq.sys, u, d)
        except NotConverged:
            return None
        du = eq.solve(-cur.r)
        u = u + du
        if float(np.max(np.abs(du))) < tol:
            return _Eq(eq.sys, u, d)
    return None


def to_curve(tr: CurveTrace, mu: float, c_r: float, info: dict | None = None) -> Curve:
    """The trace as the result's :class:`~solver.result.Curve` (``c_r`` in sqrt(R eps))."""
    d = np.asarray(tr.d)
    folds = [
        {"delta": float(d_to_delta(fd, mu)), "force": ff, "d": fd, "n_negative_change": dn}
        for fd, ff, dn in tr.folds
    ]
    return Curve(
        d=d,
        delta=d_to_delta(d, mu),
        force=np.asarray(tr.force),
        contact_radius=np.asarray(tr.contact_radius) / c_r,
        energy=np.asarray(tr.energy),
        n_negative=np.asarray(tr.n_negative, dtype=int),
        info={"complete": tr.complete, "message": tr.message, "n_states": len(tr.d),
              "n_factorizations": tr.n_factor, "n_iterations": tr.n_iterations,
              "wall_time_s": tr.wall_time_s, "folds": folds} | (info or {}),
    )  # fmt: skip


def equilibrium_curve(
    scene: Scene, res: Resolution, settings: Settings, plan: MeshPlan | None = None,
    runs: list | None = None, transport: float | None = None,
) -> tuple[Curve | None, list]:  # fmt: skip
    """The whole equilibrium curve of ``scene`` at the path's resolution ``res``, and its flags.

    With the displacement-controlled path's ``runs`` (:class:`solver.path_states.PathRun`, from
    a converged path) the stable stretches are the path's states and continuation crosses the
    rest (:func:`trace_from_path`; ``transport``: the path's predictor width, solver.transport,
    for meeting its states on the moving mesh).  Otherwise, or where that does not reach ``d_max``, by
    continuation all the way (:func:`trace`): with the path's moving-mesh ``plan`` (mu >= 3) the
    fine zone moves with the contact edge as on the path; where that fails (a rebuild near a fold
    that Newton cannot solve) the curve runs on the uniform mesh of the same fine spacing out to
    ``rho_fine`` (flagged: its cost grows like mu^2 annuli).  Without a plan, on the path's own
    uniform mesh."""
    flags = []
    t0 = time.perf_counter()
    if runs:
        mesh = None
        if plan is not None:
            mesh = MovingMesh(plan, None, lambda e: AxisymSystem.build(scene, e))
        tr = trace_from_path(runs, res.d_max, res.d_d, settings.tol, scene.mu,
                             settings.max_iter, mesh, transport)  # fmt: skip
        if tr.complete:
            n0 = runs[0].first.system.n
            info = {"n_nodes": n0, "n_nodes_max": max(n0, tr.n_nodes_max),
                    "n_remesh": tr.n_remesh, "mesh": "uniform" if plan is None else "adaptive",
                    "n_path_states": tr.n_path_states,
                    "remesh_inertia_changes": tr.remesh_inertia}  # fmt: skip
            return to_curve(tr, scene.mu, scene.c_r, info), flags
        # (then by continuation all the way: its cost counted with this try's)
    if plan is not None:
        edges, zone = plan.edges([])
        system = AxisymSystem.build(scene, edges)
        mesh = MovingMesh(plan, zone, lambda e: AxisymSystem.build(scene, e))
        tr = trace(system, res.d_start, res.d_max, res.d_d, settings.tol, scene.mu,
                   max_iter=settings.max_descent_iter, mesh=mesh)  # fmt: skip
        if tr.complete:
            tr.wall_time_s = time.perf_counter() - t0
            info = {"n_nodes": system.n, "n_nodes_max": max(system.n, tr.n_nodes_max),
                    "n_remesh": tr.n_remesh, "mesh": "adaptive"}  # fmt: skip
            return to_curve(tr, scene.mu, scene.c_r, info), flags
        why = f"the moving mesh failed ({tr.message})"
    growth = 1.0 + (settings.tail_growth - 1.0) / settings.refine
    edges = radial_mesh(res.d_rho, res.rho_fine, res.rho_max, growth)
    n = edges.size - 1
    if plan is not None:
        flags.append(Flag(FIXED_MESH, f"the whole equilibrium curve ran on a fixed uniform mesh of "
                                      f"{n} annuli (d_rho = {res.d_rho:.3g}): {why}"))  # fmt: skip
    if n > min(settings.max_nodes, MAX_CURVE_NODES):
        flags.append(Flag(CURVE_FAILED, f"whole equilibrium curve not traced: its fixed mesh of {n} "
                                        f"annuli exceeds {min(settings.max_nodes, MAX_CURVE_NODES)} "
                                        "(dense factorizations)"))  # fmt: skip
        return None, flags
    system = AxisymSystem.build(scene, edges)
    tr = trace(system, res.d_start, res.d_max, res.d_d, settings.tol, scene.mu,
               max_iter=settings.max_descent_iter)  # fmt: skip
    tr.wall_time_s = time.perf_counter() - t0
    if not tr.complete:
        flags.append(Flag(CURVE_FAILED, f"whole equilibrium curve incomplete: {tr.message}"))
    return to_curve(tr, scene.mu, scene.c_r, {"n_nodes": n, "mesh": "uniform"}), flags


def energy_balance(tr: CurveTrace) -> np.ndarray:
    """Per step, the energy change less the trapezoid of ``ENERGY_PER_FD F dD`` (zero up to the
    rule's O(step^3)): dPi/dD = ENERGY_PER_FD F holds at every equilibrium, stable or not."""
    d, f, e = (np.asarray(x) for x in (tr.d, tr.force, tr.energy))
    return np.diff(e) - ENERGY_PER_FD * 0.5 * (f[1:] + f[:-1]) * np.diff(d)
