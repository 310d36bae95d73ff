"""The whole equilibrium curve of a run: pseudo-arc-length continuation in (u, D) through its folds.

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
between jumps (:mod:`solver.path.states`) as they are, and continuation goes only from a run's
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

import time
from collections.abc import Callable

import numpy as np

from solver.params import Scene
from solver.path.moving_mesh import MovingMesh
from solver.path.splice import trace_from_path
from solver.path.tracer import trace
from solver.path.track import CurveTrace
from solver.result import Curve
from solver.settings import Resolution, Settings
from solver.status import CURVE_FAILED, FIXED_MESH, Flag
from solver.units import ENERGY_PER_FD, d_to_delta

__all__ = ["MAX_CURVE_NODES", "energy_balance", "equilibrium_curve", "to_curve"]

#: Largest mesh the dense curve tracing takes (one symmetric-indefinite factorization per step:
#: ~n^3/3 flops, 0.45 Gflop at 1500 annuli).
MAX_CURVE_NODES = 1500


def to_curve(tr: CurveTrace, mu: float, c_r: float, info: dict | None = None) -> Curve:
    """The trace as the result's :class:`~solver.result.Curve` (``c_r`` in sqrt(R eps)).

    Examples
    --------
    >>> from solver.path.tracer import CurveTrace
    >>> tr = CurveTrace(d=[0.0, 1.0], force=[0.1, -0.2], energy=[0.0, 0.0], contact_radius=[0.0, 1.0], n_negative=[0, 1])
    >>> c = to_curve(tr, mu=1.0, c_r=2.0)
    >>> c.contact_radius.tolist(), c.n_negative.tolist()
    ([0.0, 0.5], [0, 1])
    """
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
    scene: Scene, res: Resolution, settings: Settings,
    make_system: Callable[[np.ndarray], object], runs: list | None = None,
    transport: float | None = None,
) -> tuple[Curve | None, list]:  # fmt: skip
    """The whole equilibrium curve of ``scene`` at the path's resolution ``res``, and its flags.

    ``make_system(edges)`` builds the run's radial system on a mesh (the run's systems: the
    curve builds none of its own).  With the displacement-controlled path's ``runs``
    (:class:`solver.path.states.PathRun`, from a converged path) the stable stretches are the
    path's states and continuation crosses the rest (:func:`~solver.path.splice.trace_from_path`;
    ``transport``: the path's predictor width, :mod:`solver.path.transport`, for meeting its
    states on the moving mesh).  Otherwise, or where that does not reach ``d_max``, by
    continuation all the way (:func:`~solver.path.tracer.trace`): on the moving mesh of ``res``
    (mu >= 3) the fine zone moves with the contact edge as on the path; where that fails (a
    rebuild near a fold that Newton cannot solve) the curve runs on the uniform mesh of the same
    fine spacing out to ``rho_fine`` (flagged: its cost grows like mu^2 annuli).  Without a
    moving mesh, on the path's own uniform mesh.

    Examples
    --------
    A2's curve on its path's uniform mesh, without the path's states (by continuation all the
    way): the two folds of the jump into contact, an unstable stretch between them:

    >>> from solver.params import seed_case
    >>> from solver.settings import Settings
    >>> from solver.system.axisym import AxisymSystem
    >>> scene, s = seed_case("A2"), Settings(); res = s.resolve(scene)
    >>> curve, flags = equilibrium_curve(scene, res, s, lambda e: AxisymSystem.build(scene, e))
    >>> [f["n_negative_change"] for f in curve.info["folds"]], flags
    ([1, -1], [])
    """
    flags = []
    t0 = time.perf_counter()
    plan = res.mesh_plan()
    if runs:
        mesh = None
        if plan is not None:
            mesh = MovingMesh(plan, None, make_system)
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
        system = make_system(edges)
        mesh = MovingMesh(plan, zone, make_system)
        tr = trace(system, res.d_start, res.d_max, res.d_d, settings.tol, scene.mu,
                   max_iter=settings.max_descent_iter, mesh=mesh)  # fmt: skip
        if tr.complete:
            tr.wall_time_s = time.perf_counter() - t0
            info = {"n_nodes": system.n, "n_nodes_max": max(system.n, tr.n_nodes_max),
                    "n_remesh": tr.n_remesh, "mesh": "adaptive"}  # fmt: skip
            return to_curve(tr, scene.mu, scene.c_r, info), flags
        why = f"the moving mesh failed ({tr.message})"
    edges = res.uniform_edges()
    n = edges.size - 1
    if plan is not None:
        flags.append(Flag(FIXED_MESH, f"the whole equilibrium curve ran on a fixed uniform mesh of "
                                      f"{n} annuli (d_rho = {res.d_rho:.3g}): {why}"))  # fmt: skip
    if n > min(settings.max_nodes, MAX_CURVE_NODES):
        flags.append(Flag(CURVE_FAILED, f"whole equilibrium curve not traced: its fixed mesh of {n} "
                                        f"annuli exceeds {min(settings.max_nodes, MAX_CURVE_NODES)} "
                                        "(dense factorizations)"))  # fmt: skip
        return None, flags
    system = make_system(edges)
    tr = trace(system, res.d_start, res.d_max, res.d_d, settings.tol, scene.mu,
               max_iter=settings.max_descent_iter)  # fmt: skip
    tr.wall_time_s = time.perf_counter() - t0
    if not tr.complete:
        flags.append(Flag(CURVE_FAILED, f"whole equilibrium curve incomplete: {tr.message}"))
    return to_curve(tr, scene.mu, scene.c_r, {"n_nodes": n, "mesh": "uniform"}), flags


def energy_balance(tr: CurveTrace) -> np.ndarray:
    """Per step, the energy change less the trapezoid of ``ENERGY_PER_FD F dD`` (zero up to the
    rule's O(step^3)): dPi/dD = ENERGY_PER_FD F holds at every equilibrium, stable or not.

    Examples
    --------
    >>> from solver.path.tracer import CurveTrace
    >>> tr = CurveTrace(d=[0.0, 1.0], force=[1.0, 1.0], energy=[0.0, ENERGY_PER_FD])
    >>> energy_balance(tr).tolist()
    [0.0]
    """
    d, f, e = (np.asarray(x) for x in (tr.d, tr.force, tr.energy))
    return np.diff(e) - ENERGY_PER_FD * 0.5 * (f[1:] + f[:-1]) * np.diff(d)
