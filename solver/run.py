"""``run_point``: one scene, one approach-retraction cycle, one :class:`~solver.result.Result`.

Units contract: inputs as in :class:`solver.params.Scene` (Guduru units); outputs as in
:mod:`solver.result` (F in 3 pi R w, Delta in c_r^2/R, W_d in 3 pi w c_r^2, D in eps).

The CLI, the Dask sweep and the notebooks all call this function.  It only conducts: the scene
picks the model, the settings the resolution, the system (:mod:`solver.system`) the physics, the
path follower (:mod:`solver.path`) the cycle, and :mod:`solver.record` assembles the record.

The scene decides the model: a :class:`~solver.params.Scene` (concentric ripples about the sphere
axis) runs on the axisymmetric radial mesh unless ``Settings(model="2d")``; a
:class:`~solver.surface.Scene2D` with one-directional waviness, an off-centre sphere or a height map
runs on the 2D FFT grid (:mod:`solver.system.system2d`).  ``Result.model`` says which ran and
``Result.model_reason`` why.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np

from solver.adaptive_mesh import MeshPlan
from solver.continuation import equilibrium_curve
from solver.loading import StageFollower
from solver.params import Scene
from solver.path import PathFollower, schedule
from solver.path_states import RecordingFollower
from solver.record import assemble, refused
from solver.remesh import Remesher
from solver.result import Result
from solver.settings import Grid2D, Settings, coarse_step_flags, resolution_flags
from solver.status import MAP_SMALL, Flag
from solver.substrate.axisym import radial_mesh
from solver.surface import Scene2D
from solver.system.axisym import AxisymSystem
from solver.threads import single_thread
from solver.transport import TRANSPORT_ZONES
from solver.units import stiffness_to_bem

MODEL_AXISYM = "axisym"
MODEL_2D = "2d"


def choose_model(scene2d: Scene2D, settings: Settings) -> tuple[str, str]:
    """Which solver a scene runs on, and why.

    Raises
    ------
    ValueError
        ``Settings(model="axisym")`` for a scene that is not axisymmetric.
    """
    geom = scene2d.why
    if settings.model == "2d":
        return MODEL_2D, f"{geom}: 2D grid requested (model = 2d)"
    if scene2d.is_axisymmetric:
        why = "axisymmetric radial mesh" + (
            " (model = axisym)" if settings.model == "axisym" else ""
        )
        return MODEL_AXISYM, f"{geom}: {why}"
    if settings.model == "axisym":
        raise ValueError(
            f"model = 'axisym' cannot run this scene ({geom}); use model = 'auto' or '2d'"
        )
    return MODEL_2D, f"{geom}: not axisymmetric, 2D FFT grid"


def _as_scene(params) -> tuple[Scene, Scene2D]:
    if isinstance(params, Scene2D):
        return params.scene, params
    if isinstance(params, Scene):
        return params, Scene2D(params)
    d = dict(params)
    surface = d.pop("surface", None)
    offset = d.pop("offset", (0.0, 0.0))
    scene = Scene(**d)
    return scene, Scene2D(scene, surface or "concentric", offset)


def run_point(
    params: Scene | Scene2D | dict,
    settings: Settings | dict | None = None,
    *,
    progress=None,
) -> Result:
    """Simulate the displacement-controlled approach-retraction cycle of one scene.

    Parameters
    ----------
    params : Scene, Scene2D or dict
        The scene (``xi1``, ``xi2``, ``mu``, ``delta_max``; a dict may add ``surface`` and
        ``offset``); a :class:`~solver.surface.Scene2D` for waviness, offsets and height maps.
    settings : Settings or dict, optional
        Overrides of the automatic resolution (see :class:`solver.settings.Settings`), including
        ``model`` ("auto", "axisym", "2d").
    progress : callable, optional
        ``progress(k, total)`` after each schedule point.

    Returns
    -------
    Result
        ``converged`` is True only if every step converged to a stable state; otherwise
        ``status == "failed"`` (``code`` says why) and pull-off and dissipation are NaN.
    """
    t0 = time.perf_counter()
    scene, scene2d = _as_scene(params)
    if not isinstance(settings, Settings):
        settings = Settings.from_dict(settings)
    model, reason = choose_model(scene2d, settings)
    if model == MODEL_2D:
        if not math.isinf(settings.stiffness) or settings.branches != "stable":
            raise ValueError(
                "stiffness, branches: a stage spring and the whole equilibrium curve are "
                "implemented on the radial mesh only"
            )
        return _run_2d(scene2d, settings, reason, t0, progress)
    return run_axisym(scene, settings, reason, t0, progress)


def run_axisym(
    scene: Scene, settings: Settings, reason: str, t0: float, progress=None,
    wrap: Callable[[AxisymSystem], object] | None = None,
) -> Result:  # fmt: skip
    """The cycle on the radial mesh.  ``wrap`` replaces each system's corrector (the benchmark's
    dense-LU baseline, :mod:`solver.system.dense_lu`); None: the production one."""
    res = settings.resolve(scene)
    auto = Settings(refine=settings.refine).resolve(scene)
    warnings = resolution_flags(res, auto)
    growth = 1.0 + (settings.tail_growth - 1.0) / settings.refine
    plan = None
    if res.mesh == "adaptive":
        plan = MeshPlan(
            h_fine=res.d_rho, h_cap=res.d_rho_cap, grading=res.grading, margin=res.fine_margin,
            trigger=res.remesh_trigger, rho_fine=res.rho_fine, rho_max=res.rho_max,
            tail_growth=growth, trailing=res.trailing_margin,
        )  # fmt: skip
        # The start is outside the force range: no refinement set yet, the coarse mesh.
        edges, zone = plan.edges([])
    else:
        edges = radial_mesh(res.d_rho, res.rho_fine, res.rho_max, growth)
    n = edges.size - 1
    resolution = res.to_dict() | {"n_nodes": n}
    if n > settings.max_nodes:
        return refused(
            scene, MODEL_AXISYM, reason, f"mesh of {n} annuli exceeds max_nodes = "
            f"{settings.max_nodes}; raise max_nodes or coarsen d_rho", warnings, resolution, t0,
        )  # fmt: skip
    # Where the edge moves fast enough to need a moving mesh, the predictor carries it along.
    transport = TRANSPORT_ZONES * res.cohesive_zone if plan is not None else None

    def make_system(e: np.ndarray):
        system = AxisymSystem.build(scene, e, transport)
        return system if wrap is None else wrap(system)

    # One thread per process: small dense LAPACK calls lose badly to thread start-up.
    with single_thread():
        system = make_system(edges)
        remesher = None
        if plan is not None:
            remesher = Remesher(
                plan, make_system, zone, settings.tol, settings.max_iter,
                settings.max_descent_iter,
            )  # fmt: skip
        sched = schedule(res, settings.pressure_at)
        runs = None
        if math.isinf(settings.stiffness):
            # (the whole curve takes its stable stretches from the path: the path keeps its states)
            follower = (RecordingFollower if settings.branches == "all" else PathFollower)(
                system, sched, settings, res.d_min_step, progress=progress, mu=scene.mu,
                remesher=remesher,
            )  # fmt: skip
            out = follower.run()
            if settings.branches == "all" and out.converged:
                runs = follower.runs
        else:
            follower = StageFollower(
                system, sched, settings, res.d_min_step, stiffness_to_bem(settings.stiffness, scene.mu),
                res.d_d, float(np.min(system.g0)), progress=progress, mu=scene.mu,
                remesher=remesher,
            )  # fmt: skip
            out = follower.run()
            sched = follower.schedule
        curve, curve_flags = None, []
        if settings.branches == "all":
            curve, curve_flags = equilibrium_curve(scene, res, settings, plan, runs, transport)
    if remesher is not None:
        resolution |= {
            "n_remesh": remesher.n_remesh,
            "n_nodes_max": max(n, remesher.max_nodes),
        }
    result = assemble(
        scene, MODEL_AXISYM, reason, out, sched, warnings, resolution, t0, settings.stiffness
    )
    if settings.branches == "all":
        result.equilibrium = curve
        result.warnings.extend(curve_flags)
    return result


def run_baseline(params: Scene | dict, settings: Settings | dict | None = None) -> Result:
    """The benchmark's baseline: :func:`run_point` on the radial mesh with the plain dense-Newton
    corrector (numpy LU every iteration, no predictor).  Same physics, slower."""
    from solver.system.dense_lu import DenseLUSystem

    t0 = time.perf_counter()
    scene, scene2d = _as_scene(params)
    if not isinstance(settings, Settings):
        settings = Settings.from_dict(settings)
    model, reason = choose_model(scene2d, settings)
    if model != MODEL_AXISYM:
        raise ValueError("baseline: the dense-LU baseline exists for model = 'axisym' only")
    return run_axisym(scene, settings, reason, t0, wrap=DenseLUSystem)


def _run_2d(scene2d: Scene2D, settings: Settings, reason: str, t0: float, progress) -> Result:
    from solver.system.system2d import System2D

    scene = scene2d.scene
    wl, amp = scene2d.length_scales()
    grid = Grid2D.choose(scene, settings, wavelength=wl, amplitude=amp)
    res = settings.resolve(scene)
    auto = Settings(refine=settings.refine).resolve(scene)
    warnings = [*grid.warnings, *coarse_step_flags(res, auto)]
    if not scene2d.map_covers(0.5 * grid.side):
        warnings.append(
            Flag(
                MAP_SMALL,
                "height map smaller than the grid: the surface is taken flat (U = 0) outside it",
            )
        )
    resolution = {
        "grid_n": grid.n,
        "grid_h": grid.h,
        "grid_side": grid.side,
        "n_nodes": grid.n * grid.n,
        "grid_h_wanted": grid.h_wanted,
        "grid_side_wanted": grid.side_wanted,
        "surface": scene2d.surface,
        "offset": list(scene2d.offset),
        "d_d": res.d_d,
        "d_max": res.d_max,
        "d_min_step": res.d_min_step,
        "cohesive_zone": res.cohesive_zone,
        "wavelength": wl if np.isfinite(wl) else None,
        "reasons": dict(grid.reasons) | {"d_d": res.reasons["d_d"]},
    }
    if grid.n > settings.max_grid_n:
        return refused(
            scene, MODEL_2D, reason, f"grid of {grid.n} x {grid.n} cells exceeds max_grid_n = "
            f"{settings.max_grid_n}; raise max_grid_n or coarsen grid_h", warnings, resolution, t0,
        )  # fmt: skip
    with single_thread():
        system = System2D.build(scene2d, grid, settings.fft_workers)
        # Start outside the jump-in distance (as Resolution.choose), from the grid's lowest gap.
        if settings.d_start is None:
            res = dataclasses.replace(res, d_start=float(system.g0.min()) - (3.0 + 3.7 * scene.mu))
        resolution["d_start"] = res.d_start
        sched = schedule(res, settings.pressure_at)
        out = PathFollower(system, sched, settings, res.d_min_step, progress=progress).run()
    resolution["n_fft"] = system.n_apply
    resolution["n_cg"] = system.n_cg
    return assemble(scene, MODEL_2D, reason, out, sched, warnings, resolution, t0)
