"""One pseudo-arc-length walk along the equilibrium curve in (u, D): states, tangents, corrector, folds.

Units contract: gap-equation units (``u``, ``D``, ``H`` in eps, energies in (8 w / 3) R eps),
forces ``F`` in 3 pi R w.

The equilibrium ``R(u, D) = S u - A P(g0 - D - u) = 0`` is followed as a curve in ``(u, D)`` with
the arc length in the inner product ``<x, y> = u.v / n + D_x D_y`` (each annulus weighs ``1/n``: a
step moves the contact's displacement and D alike).  Each step predicts along the tangent and
corrects by chord-Newton on ``R = 0`` plus the arc-length constraint; the bordered ``(n + 1)``
system is solved by block elimination with the symmetric-indefinite factor (LDL^T, lapack
``dsytrf``) of the Hessian, which also gives the Hessian's inertia at every state: ``n_negative``
is the number of its negative eigenvalues (0: stable under displacement control).  Near a fold the
Hessian is nearly singular, but its factor solves ``Hess y = dR/dD`` with ``y`` dominated by the
null vector, which is the fold's tangent: the bordered system itself stays regular and the chord
iteration converges through it.  :mod:`solver.path.curve` says where the walks start and end.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sl

from solver.path.adaptive_mesh import FITS, OUTSIDE
from solver.path.follower import JUMP_ABS, MOVE_PER_D
from solver.path.track import CurveTrace
from solver.status import GAP_CLOSED, STALLED, NotConverged
from solver.system.axisym import H_START_MIN
from solver.system.descent import step_limit
from solver.units import FORCE_PER_P

if TYPE_CHECKING:
    from solver.path.moving_mesh import MovingMesh

__all__ = ["CurveState", "CurveTrace", "Tracer", "corrector", "inertia", "tangent", "trace"]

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
#: Step control: a step may move D by at most the schedule step and any u by at most what the
#: path allows a schedule step (solver.path.follower.MOVE_PER_D max(1, mu) dD + JUMP_ABS: near the edge a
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


def inertia(ldu: np.ndarray, ipiv: np.ndarray) -> int:
    """Negative eigenvalues of a symmetric matrix from its ``dsytrf`` factor (``lower=1``): by
    Sylvester's law of inertia those of the block-diagonal ``D`` (1x1 and 2x2 pivots; a 2x2
    block is marked by two equal negative pivots).

    Examples
    --------
    >>> import scipy.linalg as sl
    >>> ldu, ipiv, info = sl.lapack.dsytrf(np.diag([2.0, -1.0, 3.0]), lower=1)
    >>> inertia(ldu, ipiv)
    1
    """
    diag = np.diag(ldu)
    one = ipiv > 0
    neg = int(np.count_nonzero(diag[one] < 0.0))
    k_two = np.flatnonzero(~one)
    for k in k_two[::2]:  # the first row of each 2x2 block
        a, b, c = ldu[k, k], ldu[k + 1, k], ldu[k + 1, k + 1]
        det = a * c - b * b
        neg += 1 if det < 0.0 else (2 if a + c < 0.0 else 0)
    return neg


class CurveState:
    """Residual, Hessian and the bordered solves of the radial system at one point (u, D)."""

    def __init__(self, system, u: np.ndarray, d: float):
        self.sys = system
        self.u, self.d = u, d
        h = system.gap(u, d)
        if h.min() <= 0.0:
            raise NotConverged(GAP_CLOSED, "gap closed on the equilibrium curve")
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
            raise NotConverged(STALLED, "symmetric-indefinite factorization failed")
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
            raise NotConverged(STALLED, "symmetric-indefinite solve failed")
        return x[:, 0].astype(float)

    def energy(self) -> float:
        return 0.5 * float(self.u @ (self.sys.stiff @ self.u)) + float(self.sys.area @ self.psi)

    def force(self) -> float:
        return self.sys.force(self.p)


def tangent(eq: CurveState, n: int, prev: tuple[np.ndarray, float] | None):
    """Unit tangent (tu, tD) at ``eq`` (its factor made), oriented along ``prev``: R_u tu + R_D tD
    = 0, so tu = -tD y with Hess y = R_D.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> from solver.system.axisym import AxisymSystem
    >>> system = AxisymSystem.of(seed_case("A2"))
    >>> eq = CurveState(system, system.minimize(np.zeros(system.n), -3.0, 1e-10, 200).u, -3.0)
    >>> eq.factor()  # no negative eigenvalue: stable
    0
    >>> tu, td = tangent(eq, system.n, None)
    >>> round(float(tu @ tu) / system.n + td * td, 12), td > 0.99  # unit length; far out u barely moves
    (1.0, True)
    """
    tu, td = -eq.y, 1.0
    norm = math.sqrt(float(tu @ tu) / n + td * td)
    tu, td = tu / norm, td / norm
    if prev is not None and float(tu @ prev[0]) / n + td * prev[1] < 0.0:
        tu, td = -tu, -td
    return tu, td


class Tracer:
    """One pseudo-arc-length walk along the curve: the state ``eq`` with its inertia ``neg``, unit
    tangent ``(tu, td)``, next step ``ds`` and the curvature of the last step; :meth:`step` takes
    one accepted step (folds located and recorded, the mesh moved) and records the new state."""

    def __init__(self, out: CurveTrace, d_max: float, d_step: float, tol: float, mu: float,
                 mesh: MovingMesh | None):  # fmt: skip
        self.out, self.d_max, self.d_step, self.tol, self.mesh = out, d_max, d_step, tol, mesh
        self.ds = d_step
        self.ds_min = MIN_STEP * d_step
        self.move_u = MOVE_PER_D * max(1.0, mu) * d_step + JUMP_ABS
        #: the path's transport width (solver.path.transport), for the Newton that meets the path
        self.transport: float | None = None
        #: each corrector factors at its prediction (:func:`corrector`'s ``fresh``)
        self.fresh = False

    def start(self, eq: CurveState) -> None:
        """Start at ``eq`` towards growing D (its factor made here)."""
        self.eq, self.n = eq, eq.sys.n
        self.neg = eq.factor()
        self.out.n_factor += 1
        self.tu, self.td = tangent(eq, self.n, (np.zeros(self.n), 1.0))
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
        self.tu, self.td = tangent(eq, self.n, (tu_c, td_c))
        self.curv = None
        return True

    def step(self) -> bool:
        """One accepted step and its state recorded (False: the curve cannot go on here)."""
        out, eq, n, tol, mesh = self.out, self.eq, self.n, self.tol, self.mesh
        tu, td, neg, ds, ds_min = self.tu, self.td, self.neg, self.ds, self.ds_min
        new = None
        while new is None:
            new, its, nf = corrector(eq, tu, td, ds, n, tol, self.curv, fresh=self.fresh)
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
                record_state(out, fold, min(neg, neg_new), *tangent(fold, n, (tu, td)))
        if new.d > self.d_max:
            # the first crossing of d_max: pinned there by Newton at fixed D (chord, this factor)
            new = _at_d(new, self.d_max, tol) or new
            neg_new = new.factor()
            out.n_factor += 1
        tu1, td1 = tangent(new, n, (tu, td))
        # the curvature for the next predictor: the tangent's change over the arc just walked
        s_len = float(tu @ (new.u - eq.u)) / n + td * (new.d - eq.d)
        self.curv = ((tu1 - tu) / s_len, (td1 - td) / s_len) if s_len > 0.0 else None
        self.tu, self.td = tu1, td1
        self.eq, self.neg = new, neg_new
        if not self.remesh():
            return False
        record_state(out, self.eq, self.neg, self.tu, self.td)
        if its <= EASY:
            ds = GROW * ds
        # the next prediction within the step's bounds on D and u (a refused step costs a solve)
        self.ds = min(ds, 8.0 * self.d_step, 0.9 * self.d_step / max(abs(self.td), 1e-12),
                      0.9 * self.move_u / max(float(np.max(np.abs(self.tu))), 1e-12))  # fmt: skip
        return True


def _locate_fold(
    eq: CurveState, tu, td, ds, n, tol, new: CurveState, out: CurveTrace
) -> CurveState:
    """The fold between ``eq`` and ``new`` (a step ``ds`` apart): the root of the tangent's D
    rate in arc length (Illinois), each trial a corrector from ``eq``; the bracket's best state
    where the rate does not resolve further."""
    lo, hi = 0.0, ds
    f_lo = td
    f_hi = tangent(new, n, (tu, td))[1]
    best = (abs(f_hi), new)
    g_lo, g_hi = f_lo, f_hi
    for _ in range(40):
        if hi - lo < 1e-7 * ds:
            break
        s = (lo * g_hi - hi * g_lo) / (g_hi - g_lo) if g_hi != g_lo else 0.5 * (lo + hi)
        if not lo < s < hi:
            s = 0.5 * (lo + hi)
        st, _its, nf = corrector(eq, tu, td, s, n, tol)
        out.n_factor += nf
        if st is None:
            break
        st.factor()
        out.n_factor += 1
        f_s = tangent(st, n, (tu, td))[1]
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


def record_state(out: CurveTrace, eq: CurveState, neg: int, tu: np.ndarray, td: float) -> None:
    """The state ``eq`` (inertia ``neg``, unit tangent ``(tu, td)``) appended to the trace ``out``.

    Examples
    --------
    A2's separated state at D = -3 recorded with its inertia and tangent:

    >>> from solver.params import seed_case
    >>> from solver.system.axisym import AxisymSystem
    >>> system = AxisymSystem.of(seed_case("A2"))
    >>> eq = CurveState(system, system.minimize(np.zeros(system.n), -3.0, 1e-10, 200).u, -3.0)
    >>> out = CurveTrace()
    >>> neg = eq.factor()
    >>> record_state(out, eq, neg, *tangent(eq, system.n, None))
    >>> out.d == [-3.0], out.n_negative
    (True, [0])
    """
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


def corrector(eq: CurveState, tu, td, ds, n, tol, curv=None, max_refresh: int = MAX_REFRESH,
               fresh: bool = False):  # fmt: skip
    """Predict ``ds`` along the tangent (with the curvature ``curv`` of the last step, if given:
    second order) and correct by chord-Newton on ``R = 0`` and ``<t, x - x_eq> = ds`` with
    ``eq``'s factor, refreshed at the iterate where the chord contracts slowly (the Hessian
    changes fast along a neck's unstable branch); ``fresh``: the factor is the prediction's
    from the first iteration on (Newton's first step, then chord).  ``(state or None,
    iterations, factors)``.

    Examples
    --------
    A step of 0.05 in arc length from A2's separated state at D = -3, far outside the force range,
    where the curve runs along D:

    >>> from solver.params import seed_case
    >>> from solver.system.axisym import AxisymSystem
    >>> system = AxisymSystem.of(seed_case("A2"))
    >>> eq = CurveState(system, system.minimize(np.zeros(system.n), -3.0, 1e-10, 200).u, -3.0)
    >>> neg = eq.factor()  # (0: stable)
    >>> tu, td = tangent(eq, system.n, None)
    >>> new, its, n_factors = corrector(eq, tu, td, 0.05, system.n, 1e-9)
    >>> round(new.d - eq.d, 3), its < MAX_CHORD
    (0.05, True)
    """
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
            cur = CurveState(eq.sys, u, d)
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
                return CurveState(eq.sys, u, d), it, refreshed
            except NotConverged:
                return None, it, refreshed
        prev_ratio, prev = step / prev, step
    return None, MAX_CHORD, refreshed


def _at_d(eq: CurveState, d: float, tol: float) -> CurveState | None:
    """The state at fixed ``d`` near ``eq`` (chord-Newton with ``eq``'s factor), or None."""
    u = eq.u.copy()
    for _ in range(3 * MAX_CHORD):
        try:
            cur = CurveState(eq.sys, u, d)
        except NotConverged:
            return None
        du = eq.solve(-cur.r)
        u = u + du
        if float(np.max(np.abs(du))) < tol:
            return CurveState(eq.sys, u, d)
    return None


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
    first mesh), else the curve stays on ``system``'s mesh.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> from solver.system.axisym import AxisymSystem
    >>> system = AxisymSystem.of(seed_case("A2"))
    >>> tr = trace(system, -6.0, 8.0, 0.06, 1e-7)  # D from -6 to 8 eps in steps of up to 0.06
    >>> tr.complete, max(tr.n_negative)
    (True, 1)
    """
    t0 = time.perf_counter()
    out = CurveTrace()
    out.keep = keep
    n = system.n
    try:
        st = system.minimize(np.zeros(n) if u0 is None else u0, d_start, tol, max_iter)
    except NotConverged as exc:
        out.message = f"no separated start: {exc}"
        return out
    walk = Tracer(out, d_max, d_step, tol, mu, mesh)
    walk.start(CurveState(system, st.u.copy(), st.d))
    record_state(out, walk.eq, walk.neg, walk.tu, walk.td)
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
