"""The whole curve from the path's states: the stable stretches taken as the path certified them,
continuation only across the rest, and where a walk meets a run of the path again.

Units contract: gap-equation units (``u``, ``D``, ``H`` in eps, energies in (8 w / 3) R eps),
forces ``F`` in 3 pi R w.
"""

from __future__ import annotations

import math
import time

import numpy as np

from solver.path.follower import BRANCH_ABS, BRANCH_REL
from solver.path.moving_mesh import MovingMesh
from solver.path.tracer import MAX_STEPS, CurveState, Tracer
from solver.path.track import CurveTrace
from solver.path.transport import predict_gap
from solver.status import NotConverged
from solver.units import ENERGY_PER_FD, FORCE_PER_P

__all__ = ["trace_from_path"]

#: From the path's states (trace_from_path) the corrector factors the Hessian at its prediction
#: and then iterates the chord with it: a step moves the edge by several elements, where the last
#: state's factor no longer contracts (A2's ripple at mu = 10: 15% fewer steps and factorizations
#: than refreshing at the third iterate).
FRESH_FACTOR = True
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


def trace_from_path(runs: list, d_max: float, d_step: float, tol: float, mu: float = 1.0,
                    max_iter: int = 50, mesh: MovingMesh | None = None,
                    transport: float | None = None, keep: bool = False) -> CurveTrace:  # fmt: skip
    """The curve from the displacement-controlled path's states (:class:`solver.path.states.
    PathRun`: the path's runs between jumps, each on one stable branch) and continuation across
    the rest: the stable stretches are the path's own certified states, and only from a run's end
    (the state before a jump, or a jump's landing) does the curve go on by pseudo-arc-length
    continuation, on the run's own mesh (``mesh``: then moved with the edge), through the folds
    and the unstable stretches, until it meets a state of a run not yet taken on its branch
    (:func:`_meet`): the curve takes that run from there, and so on until D reaches ``d_max``.
    Energies are the path's, shifted per run to join the continuation's continuously.

    Examples
    --------
    A2's path recorded by run, then the curve from its states:

    >>> from solver.params import seed_case
    >>> from solver.path.states import RecordingFollower
    >>> from solver.path.track import schedule
    >>> from solver.run import radial_set_up
    >>> from solver.settings import Settings
    >>> from solver.system.axisym import AxisymSystem
    >>> res, _w, edges, _z, _r = radial_set_up(seed_case("A2"), Settings())
    >>> f = RecordingFollower(AxisymSystem.build(seed_case("A2"), edges), schedule(res), Settings(), res.d_min_step)
    >>> f.run().converged
    True
    >>> tr = trace_from_path(f.runs, res.d_max, res.d_d, 1e-7)
    >>> tr.complete, len(tr.folds)
    (True, 2)
    """
    t0 = time.perf_counter()
    out = CurveTrace()
    out.keep = keep
    if not runs or runs[0].direction != "approach":
        out.message = "no path to start from"
        return out
    walk = Tracer(out, d_max, d_step, tol, mu, mesh)
    walk.transport = transport
    walk.fresh = FRESH_FACTOR
    used, tries = {0}, {}
    run, k, offset = runs[0], 0, 0.0
    for _ in range(len(runs) + 1):
        order = range(len(run.d)) if run.ascending() else range(len(run.d) - 1, -1, -1)
        for i in list(order)[k:]:
            record_path(out, run, i, offset)
            out.n_path_states += 1
        end = run.last if run.ascending() else run.first
        if end.d >= d_max:
            out.complete = True
            break
        # Resume there: on the run's mesh, the energy continuous with the run's.
        if mesh is not None:
            mesh.zone = end.zone
        eq = CurveState(end.system, end.u.copy(), end.d)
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


def _meet(walk: Tracer, runs: list, used: set, tries: dict, max_iter: int):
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


def _splice_predictions(walk: Tracer, d_p: float):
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


def record_path(out: CurveTrace, run, i: int, offset: float) -> None:
    """A state of the path's ``run`` on the curve: stable (the path certified it); its tangent is
    not known here (NaN rates).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from solver.path.tracer import CurveTrace
    >>> run = SimpleNamespace(d=[1.0], force=[0.2], energy=[-0.5], contact_radius=[1.5], u=[None])
    >>> out = CurveTrace()
    >>> record_path(out, run, 0, offset=0.5)
    >>> out.energy, out.n_negative, out.d_rate
    ([0.0], [0], [nan])
    """
    out.d.append(run.d[i])
    out.force.append(run.force[i])
    out.energy.append(run.energy[i] + offset)
    out.contact_radius.append(run.contact_radius[i])
    out.n_negative.append(0)
    out.d_rate.append(math.nan)
    out.f_rate.append(math.nan)
    if out.keep:
        out.u.append(run.u[i])
