"""``run_point``: one scene, one approach-retraction cycle, one :class:`~solver.result.Result`.

Units contract: inputs as in :class:`solver.params.Scene` (Guduru units); outputs as in
:mod:`solver.result` (F in 3 pi R w, Delta in c_r^2/R, W_d in 3 pi w c_r^2, D in eps).

The CLI, the Dask sweep and the notebooks all call this function.  It only conducts: the scene
picks the model, the settings the resolution, the system (:mod:`solver.system`) the physics, the
path follower (:mod:`solver.path.follower`) the cycle, and :mod:`solver.record` assembles the record.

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

import numpy as np

from solver.params import Scene
from solver.path.curve import equilibrium_curve
from solver.path.follower import PathFollower
from solver.path.grid_record import GridFollower, attach_contact
from solver.path.loading import StageFollower
from solver.path.remesh import Remesher
from solver.path.states import RecordingFollower
from solver.path.track import schedule
from solver.path.transport import TRANSPORT_ZONES
from solver.record import assemble, refused
from solver.result import Result
from solver.settings import Grid2D, Resolution, Settings, coarse_step_flags, resolution_flags
from solver.status import MAP_SMALL, Flag
from solver.surface import Scene2D
from solver.system.axisym import AxisymSystem
from solver.threads import single_thread
from solver.units import stiffness_to_bem

MODEL_AXISYM = "axisym"
MODEL_2D = "2d"


def choose_model(scene2d: Scene2D, settings: Settings) -> tuple[str, str]:
    """Which solver a scene runs on, and why.

    Raises
    ------
    ValueError
        ``Settings(model="axisym")`` for a scene that is not axisymmetric.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> choose_model(Scene2D(seed_case("A2")), Settings())[0], choose_model(Scene2D.waviness(seed_case("A2")), Settings())[0]
    ('axisym', '2d')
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


def as_scene(params) -> tuple[Scene, Scene2D]:
    """``(scene, scene2d)`` of what :func:`run_point` accepts (a Scene, a Scene2D or a dict).

    Examples
    --------
    >>> scene, scene2d = as_scene({"xi1": 10.0, "xi2": 0.05, "mu": 1.0})
    >>> scene2d.is_axisymmetric
    True
    """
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

    Examples
    --------
    >>> r = run_point({"xi1": 0.0, "xi2": 0.0, "mu": 1.0})  # the smooth sphere
    >>> r.converged, round(r.pull_off_force, 4)
    (True, 0.5566)
    """
    t0 = time.perf_counter()
    scene, scene2d = as_scene(params)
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


def radial_set_up(scene: Scene, settings: Settings):
    """What a cycle on the radial mesh starts from: ``(res, warnings, edges, zone, resolution)``,
    the scene's :class:`~solver.resolution.Resolution`, its flags against the automatic one, the
    start mesh's edges and fine zone (:meth:`~solver.resolution.Resolution.start_edges`) and the
    record's resolution.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> res, warnings, edges, zone, resolution = radial_set_up(seed_case("A2"), Settings())
    >>> resolution["n_nodes"], warnings
    (82, [])
    """
    res = settings.resolve(scene)
    auto = Settings(refine=settings.refine).resolve(scene)
    edges, zone = res.start_edges()
    return (
        res,
        resolution_flags(res, auto),
        edges,
        zone,
        res.to_dict() | {"n_nodes": edges.size - 1},
    )


def too_large(scene: Scene, settings: Settings, reason, warnings, resolution, t0) -> Result | None:
    """The refused record of a mesh over ``settings.max_nodes`` annuli, else None.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> r = too_large(seed_case("A2"), Settings(max_nodes=10), "", [], {"n_nodes": 82}, 0.0)
    >>> r.code
    'too_large'
    """
    n = resolution["n_nodes"]
    if n <= settings.max_nodes:
        return None
    return refused(
        scene, MODEL_AXISYM, reason, f"mesh of {n} annuli exceeds max_nodes = "
        f"{settings.max_nodes}; raise max_nodes or coarsen d_rho", warnings, resolution, t0,
    )  # fmt: skip


def run_axisym(scene: Scene, settings: Settings, reason: str, t0: float, progress=None) -> Result:
    """The cycle on the radial mesh (the systems built here, the curve's included).

    Examples
    --------
    >>> import time
    >>> from solver.params import seed_case
    >>> r = run_axisym(seed_case("A2"), Settings(), "concentric", time.perf_counter())
    >>> r.model, r.n_jumps
    ('axisym', 2)
    """
    res, warnings, edges, zone, resolution = radial_set_up(scene, settings)
    n = resolution["n_nodes"]
    refusal = too_large(scene, settings, reason, warnings, resolution, t0)
    if refusal is not None:
        return refusal
    plan = res.mesh_plan()
    # Where the edge moves fast enough to need a moving mesh, the predictor carries it along.
    transport = TRANSPORT_ZONES * res.cohesive_zone if plan is not None else None

    def make_system(e: np.ndarray) -> AxisymSystem:
        return AxisymSystem.build(scene, e, transport)

    def make_curve_system(e: np.ndarray) -> AxisymSystem:
        # The curve's own meshes carry no predictor (the transport's edge translation in a
        # descent and the remembered tails serve the path's steps).
        return AxisymSystem.build(scene, e)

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
            curve, curve_flags = equilibrium_curve(
                scene, res, settings, make_curve_system, runs, transport
            )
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


def _mirror(scene2d: Scene2D, settings: Settings) -> str:
    """Why the 2D run uses the mirror-symmetric quarter (``Settings.symmetry``), "" where it does
    not; raises ValueError where ``symmetry = "mirror"`` cannot hold."""
    ox, oy = scene2d.offset
    # (straight ripples do not vary along Y: an offset along them changes nothing)
    symmetric = (scene2d.surface == "concentric" and ox == oy == 0.0) or (
        scene2d.surface == "waviness" and ox == 0.0
    )
    odd_n = settings.grid_n is not None and settings.grid_n % 2 == 1
    if settings.symmetry == "mirror":
        if not symmetric:
            raise ValueError(
                f"symmetry = 'mirror' needs a scene symmetric in X and Y (concentric ripples "
                f"with offset (0, 0), straight ones with offset_x = 0); this one is "
                f"{scene2d.surface} at offset {scene2d.offset}: use symmetry = 'auto' or 'none'"
            )
        if odd_n:
            raise ValueError(
                f"symmetry = 'mirror' needs an even grid_n (the mirrors run between cells); "
                f"got grid_n = {settings.grid_n}"
            )
        return "mirror (asked)"
    if settings.symmetry == "auto" and symmetric and scene2d.surface == "waviness" and not odd_n:
        return "mirror (auto: a centred sphere on straight ripples)"
    return ""


def grid_for(scene2d: Scene2D, settings: Settings) -> tuple[Grid2D, str]:
    """The 2D grid a scene runs on and its symmetry (:func:`_mirror`: a reason, or "").

    Examples
    --------
    >>> from solver.params import Scene
    >>> grid, mirror = grid_for(Scene2D.waviness(Scene(3.27, 0.2, 1.0)), Settings())
    >>> grid.shape, bool(mirror)
    ((48, 48), True)
    """
    wl, amp = scene2d.length_scales()
    mirror = _mirror(scene2d, settings)
    # Straight ripples get even grids whether or not the sphere sits on a crest, so that the
    # points of an offset axis share one discretization with its centred point (the quarter's).
    even = bool(mirror) or (scene2d.surface == "waviness" and settings.symmetry == "auto")
    grid = Grid2D.choose(
        scene2d.scene, settings, wavelength=wl, amplitude=amp, even=even,
        ripple_along_x=scene2d.surface == "waviness",
    )  # fmt: skip
    return grid, mirror


def _run_2d(scene2d: Scene2D, settings: Settings, reason: str, t0: float, progress) -> Result:
    from solver.system.system2d import System2D

    scene = scene2d.scene
    wl, _amp = scene2d.length_scales()
    grid, mirror = grid_for(scene2d, settings)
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
    resolution = grid.record(res, scene2d.surface, scene2d.offset, wl)
    resolution["symmetry"] = "mirror" if mirror else "none"
    resolution["reasons"]["symmetry"] = mirror or f"whole grid (symmetry = '{settings.symmetry}')"
    if grid.cells > settings.max_grid_n**2:
        return refused(
            scene, MODEL_2D, reason, f"grid of {grid.n} x {grid.ny} cells exceeds max_grid_n = "
            f"{settings.max_grid_n} ({settings.max_grid_n**2} cells); raise max_grid_n or coarsen "
            "grid_h", warnings, resolution, t0,
        )  # fmt: skip
    with single_thread():
        system = System2D.build(scene2d, grid, settings.fft_workers, mirror=bool(mirror))
        # Start outside the jump-in distance (as Resolution.choose), from the grid's lowest gap.
        if settings.d_start is None:
            d_start = Resolution.start_below(float(system.g0.min()), scene.mu)
            res = dataclasses.replace(res, d_start=d_start)
        resolution["d_start"] = res.d_start
        sched = schedule(res, settings.pressure_at)
        follower = GridFollower(
            system, sched, settings, res.d_min_step, progress=progress, mu=scene.mu,
            shape=grid.shape, cell=grid.spacing, x=system.op.x, y=system.op.y, c_r=scene.c_r,
        )  # fmt: skip
        out = follower.run()
    resolution["n_fft"] = system.n_apply
    resolution["n_cg"] = system.n_cg
    resolution["n_precond"] = system.n_precond
    result = assemble(scene, MODEL_2D, reason, out, sched, warnings, resolution, t0)
    attach_contact(result, follower)
    return result
