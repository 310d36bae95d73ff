"""The result record of a run, assembled from what the path follower walked.

Units contract: in, the path follower's gap-equation units (:class:`solver.path.follower.PathOutcome`:
``D`` in eps, contact radii in sqrt(R eps), energies in (8 w / 3) R eps); out, those of
:mod:`solver.result` (F in 3 pi R w, Delta in c_r^2 / R, C in c_r, W_d in 3 pi w c_r^2).
"""

from __future__ import annotations

import math
import time

import numpy as np

from solver.params import Scene
from solver.path.follower import PathOutcome, Track
from solver.result import Branch, Jump, Result
from solver.status import MESH_ARTEFACTS, NO_LOOP, TOO_LARGE, Flag
from solver.units import d_to_delta

#: A result warns of mesh artefacts when the edge snapped over elements at more than this share of
#: the schedule's steps.  Measured on the smooth sphere at mu = 5 (142 steps; W_d against
#: refine = 2): with 5 elements per cohesive zone 2 snaps and -0.15%, with 3 elements 48 snaps and
#: +0.14%; with 2 elements no snaps (the edge then jumps several elements at once, which the
#: under-resolved flag reports) and +11%.  A snap releases less energy than the trapezoid rule
#: resolves, so the count, not an energy, is what a run can report; the convergence table is the
#: measure of the dissipation it costs.
SNAP_SHARE = 0.1


def branch(track: Track, mu: float, c_r: float, stiffness: float = math.inf) -> Branch:
    """A direction's recorded states in the result's units (``c_r`` in sqrt(R eps)); with a stage
    spring (``0 < stiffness < inf``) the stage positions ``Delta + F / K`` too.

    Examples
    --------
    >>> from solver.path.track import Track
    >>> b = branch(Track(d=[0.0], force=[0.5], energy=[0.0], contact_radius=[2.0], contact_fraction=[1.0]), mu=1.0, c_r=2.0)
    >>> b.contact_radius.tolist(), b.force.tolist()
    ([1.0], [0.5])
    """
    d = np.asarray(track.d)
    delta = d_to_delta(d, mu)
    force = np.asarray(track.force)
    return Branch(
        d=d,
        delta=delta,
        force=force,
        contact_radius=np.asarray(track.contact_radius) / c_r,
        contact_fraction=np.asarray(track.contact_fraction),
        energy=np.asarray(track.energy),
        stage=delta + force / stiffness if 0.0 < stiffness < math.inf else None,
    )


def loop_area(approach: Branch, retraction: Branch) -> float:
    """W_d = loop integral of F dDelta over approach then retraction, closed at the start.

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace as B
    >>> app = B(delta=np.array([0.0, 1.0]), force=np.array([0.0, 0.0]))
    >>> ret = B(delta=np.array([1.0, 0.0]), force=np.array([0.0, -1.0]))
    >>> round(loop_area(app, ret), 6)  # a triangle of tension under the retraction
    0.5
    """
    delta = np.concatenate([approach.delta, retraction.delta, approach.delta[:1]])
    force = np.concatenate([approach.force, retraction.force, approach.force[:1]])
    return float(np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(delta)))


def refused(scene: Scene, model, reason, message, warnings, resolution, t0) -> Result:
    """The record of a run refused before it started (its mesh or grid exceeds the cap).

    Examples
    --------
    >>> from solver.params import seed_case
    >>> r = refused(seed_case("A2"), "axisym", "why", "too big", [], {}, 0.0)
    >>> r.status, r.code
    ('failed', 'too_large')
    """
    empty = Branch.empty()
    return Result(
        **scene.to_dict(), model=model, approach=empty, retraction=empty,
        pull_off_force=math.nan, dissipated_energy=math.nan, jumps=[], converged=False,
        status="failed", message=message, warnings=warnings, resolution=resolution,
        wall_time_s=time.perf_counter() - t0, model_reason=reason, code=TOO_LARGE,
    )  # fmt: skip


def assemble(
    scene: Scene, model: str, reason: str, out: PathOutcome, sched: np.ndarray,
    warnings: list[Flag], resolution: dict, t0: float, stiffness: float = math.inf,
) -> Result:  # fmt: skip
    """The :class:`Result` of a walked cycle: pull-off and loop area only where it converged
    (and the loop only where it closes: not under load control, ``stiffness == 0``).

    Examples
    --------
    >>> from solver.params import seed_case
    >>> from solver.path.follower import PathFollower
    >>> from solver.path.track import schedule
    >>> from solver.settings import Settings
    >>> from solver.system.axisym import AxisymSystem
    >>> s = Settings(); res = s.resolve(seed_case("A2")); sched = schedule(res)
    >>> out = PathFollower(AxisymSystem.of(seed_case("A2")), sched, s, res.d_min_step).run()
    >>> r = assemble(seed_case("A2"), "axisym", "concentric", out, sched, [], {}, 0.0)
    >>> r.status, round(r.pull_off_force, 4)
    ('ok', 0.6849)
    """
    c_r = scene.c_r
    approach = branch(out.approach, scene.mu, c_r, stiffness)
    retraction = branch(out.retraction, scene.mu, c_r, stiffness)
    jumps = [Jump.from_record(j, scene.mu, c_r) for j in out.jumps]
    warnings = [*warnings, *out.warnings]
    if out.converged and len(retraction):
        pull_off = float(-np.min(retraction.force))
        # With a spring the trapezoid loop of F dDelta equals that of F dStage (F dF telescopes
        # over a closed loop), the stage's work: the energy the jumps released.
        w_d = loop_area(approach, retraction)
    else:
        pull_off, w_d = math.nan, math.nan
    if stiffness == 0.0:
        w_d = math.nan
        warnings.append(
            Flag(
                NO_LOOP,
                "load control: after detachment the sphere does not come back (the applied "
                "tension does unbounded work), so the cycle has no closed loop and W_d is "
                "undefined (null)",
            )
        )
    resolution |= {
        "n_schedule": int(sched.size),
        "n_bisections": out.n_bisections,
        "n_snaps": out.n_snaps,
    }
    if out.n_snaps > SNAP_SHARE * sched.size:
        warnings.append(
            Flag(
                MESH_ARTEFACTS,
                f"mesh artefacts: the contact edge snapped element by element {out.n_snaps} "
                f"times over {sched.size} schedule steps (lattice trapping): pull-off and "
                "dissipation may be mesh-dependent; check them against Settings(refine=2)",
            )
        )
    return Result(
        **scene.to_dict(),
        model=model,
        model_reason=reason,
        approach=approach,
        retraction=retraction,
        pull_off_force=pull_off,
        dissipated_energy=w_d,
        jumps=jumps,
        converged=out.converged,
        status="ok" if out.converged else "failed",
        message=out.message,
        warnings=warnings,
        n_steps=len(approach) + len(retraction),
        n_iterations=out.n_iterations,
        max_residual=out.max_residual,
        wall_time_s=time.perf_counter() - t0,
        resolution=resolution,
        pressures=out.pressures,
        code=out.code,
        stiffness=stiffness,
    )
