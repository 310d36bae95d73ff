"""Solver settings: the overrides of the automatic resolution and the solver's tolerances.

Units contract: lengths in ``sqrt(R eps)`` (``rho``), approaches in ``eps`` (``D``), as in the gap
equation (see :mod:`solver.params`).

What a scene gets automatically is :mod:`solver.resolution` (the radial mesh, the step, the start)
and :mod:`solver.grid2d` (the 2D grid); both are re-exported here (``from solver.settings import
Grid2D``, as before).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

from solver.grid2d import Grid2D
from solver.params import Scene, check_value
from solver.resolution import (
    Resolution,
    coarse_step_flags,
    elements_per_zone,
    jkr_contact_radius,
    resolution_flags,
)

__all__ = [
    "BRANCHES", "MESHES", "MODELS", "SYMMETRIES", "Grid2D", "Resolution", "Settings", "coarse_step_flags",
    "elements_per_zone", "jkr_contact_radius", "resolution_flags",
]  # fmt: skip

#: Allowed values of ``Settings.model``.
MODELS = ("auto", "axisym", "2d")
#: Allowed values of ``Settings.branches``: the stable path the instrument walks, or the whole
#: equilibrium curve as well (solver.path.curve).
BRANCHES = ("stable", "all")
#: Allowed values of ``Settings.mesh``.
MESHES = ("auto", "uniform", "adaptive")
#: Allowed values of ``Settings.symmetry`` (the 2D grid's mirror-symmetric quarter).
SYMMETRIES = ("auto", "mirror", "none")


@dataclass(frozen=True)
class Settings:
    """Overrides of the automatic resolution and the solver tolerances.

    Parameters
    ----------
    d_rho : float, optional
        Radial spacing of the fine mesh (units sqrt(R eps)); default from the scene.
    rho_fine : float, optional
        Outer radius of the uniform fine mesh; default holds the interaction zone at ``delta_max``.
    rho_max : float, optional
        Outer radius of the geometrically graded tail; default ``max(rho_fine + 12, 20)``.
    d_d : float, optional
        Base displacement step in D (units eps); default from mu and the ripple period.
    refine : float
        Multiplies the resolution of every automatic choice (spacing and step divided by it,
        domain multiplied by ``sqrt(refine)`` beyond the interaction zone).
    bisect_levels : int
        Halvings of a step allowed when a branch is about to fold (the fold is located to
        ``d_d / 2**bisect_levels``).
    tol : float
        Newton converges when the largest displacement update is below ``tol`` (units eps).
    max_iter : int
        Newton iterations per continuation step before the step is halved.
    max_descent_iter : int
        Iterations of the energy descent (after an instability, or at the smallest step) before the
        run stops as not converged.  ``Settings(max_iter=1, max_descent_iter=1)`` cannot converge:
        use it to exercise failure handling.
    max_nodes : int
        Mesh size above which the run is refused as too expensive (and flagged).
    pressure_at : tuple of float
        D values at which to record the pressure distribution on approach and on retraction.
    model : str
        ``"auto"`` (the scene decides: concentric and centred runs axisymmetric, anything else on
        the 2D grid), ``"axisym"`` or ``"2d"`` (a concentric scene on the 2D grid, e.g. to
        validate it).
    grid_n, grid_h : int, float, optional
        2D grid: cells per side and cell side (units sqrt(R eps)); square cells, default from
        the scene (:meth:`Grid2D.choose`: rectangles on straight ripples, fine across the
        crests).  Given one, the other follows from the automatic domain side.
    max_grid_n : int
        Largest automatic 2D grid, ``max_grid_n^2`` cells (a square one's side); beyond it the
        spacing is coarsened on both axes and the result warns.
    fft_workers : int
        Threads of ``scipy.fft`` in the 2D operator.
    mesh : str
        Radial mesh: ``"uniform"`` (spacing ``d_rho`` up to ``rho_fine``), ``"adaptive"`` (spacing
        ``d_rho`` only around the contact edges, moving with them: :mod:`solver.path.adaptive_mesh`) or
        ``"auto"`` (adaptive from ``mu >= MU_ADAPTIVE`` on).
    stiffness : float
        Stiffness K of the spring between the stage and the sphere, in units of the force unit
        over the approach unit, ``3 pi R w / (c_r^2 / R)`` (:mod:`solver.path.loading`): ``inf``
        (default) is displacement control, ``0`` load control; radial mesh only.
    branches : str
        ``"stable"`` (default): the states the instrument visits; ``"all"``: the whole equilibrium
        curve as well, unstable branches included (:mod:`solver.path.curve`).
    symmetry : str
        2D grid: ``"auto"`` (default: a sphere centred on straight ripples runs on the quarter
        ``X, Y > 0`` of an even grid, :mod:`solver.substrate.mirror2d`; every other scene on the
        whole grid), ``"mirror"`` (the quarter for any scene symmetric in X and Y, concentric
        ripples too; an odd ``grid_n`` or an asymmetric scene is refused) or ``"none"``.

    Examples
    --------
    >>> s = Settings(refine=2)
    >>> s.refined(0.5) == Settings()
    True
    >>> Settings(mesh="fine")
    Traceback (most recent call last):
        ...
    ValueError: mesh = 'fine' is not one of auto, uniform, adaptive
    """

    d_rho: float | None = None
    rho_fine: float | None = None
    rho_max: float | None = None
    d_d: float | None = None
    d_start: float | None = None
    refine: float = 1.0
    bisect_levels: int = 6
    tol: float = 1e-7
    max_iter: int = 30
    max_descent_iter: int = 500
    max_nodes: int = 3000
    tail_growth: float = 1.05
    pressure_at: tuple[float, ...] = field(default_factory=tuple)
    model: str = "auto"
    grid_n: int | None = None
    grid_h: float | None = None
    max_grid_n: int = 256
    fft_workers: int = 1
    mesh: str = "auto"
    stiffness: float = math.inf
    branches: str = "stable"
    symmetry: str = "auto"

    def __post_init__(self):
        for name in ("d_rho", "rho_fine", "rho_max", "d_d"):
            v = getattr(self, name)
            if v is not None:
                check_value(name, v, 0.0, 1e3, lo_in=False)
        if self.d_start is not None:
            check_value("d_start", self.d_start, -1e3, 0.0)
        check_value("refine", self.refine, 0.05, 20.0)
        check_value("bisect_levels", self.bisect_levels, 0, 20)
        check_value("tol", self.tol, 0.0, 1e-2, lo_in=False)
        check_value("max_iter", self.max_iter, 1, 10000)
        check_value("max_descent_iter", self.max_descent_iter, 1, 100000)
        check_value("max_nodes", self.max_nodes, 10, 100000)
        check_value("tail_growth", self.tail_growth, 1.0, 2.0, lo_in=False)
        object.__setattr__(self, "pressure_at", tuple(float(x) for x in self.pressure_at))
        object.__setattr__(self, "bisect_levels", int(self.bisect_levels))
        object.__setattr__(self, "max_iter", int(self.max_iter))
        object.__setattr__(self, "max_descent_iter", int(self.max_descent_iter))
        object.__setattr__(self, "max_nodes", int(self.max_nodes))
        if self.model not in MODELS:
            raise ValueError(f"model = {self.model!r} is not one of {', '.join(MODELS)}")
        if self.mesh not in MESHES:
            raise ValueError(f"mesh = {self.mesh!r} is not one of {', '.join(MESHES)}")
        k = float(self.stiffness)
        if math.isnan(k) or k < 0.0:
            raise ValueError(
                f"stiffness = {self.stiffness!r} is outside [0, inf] (0: load control)"
            )
        object.__setattr__(self, "stiffness", k)
        if self.branches not in BRANCHES:
            raise ValueError(f"branches = {self.branches!r} is not one of {', '.join(BRANCHES)}")
        if self.symmetry not in SYMMETRIES:
            raise ValueError(f"symmetry = {self.symmetry!r} is not one of {', '.join(SYMMETRIES)}")
        if self.grid_n is not None:
            check_value("grid_n", self.grid_n, 4, 4096)
            object.__setattr__(self, "grid_n", int(self.grid_n))
        if self.grid_h is not None:
            check_value("grid_h", self.grid_h, 0.0, 10.0, lo_in=False)
        check_value("max_grid_n", self.max_grid_n, 4, 4096)
        object.__setattr__(self, "max_grid_n", int(self.max_grid_n))
        check_value("fft_workers", self.fft_workers, 1, 256)
        object.__setattr__(self, "fft_workers", int(self.fft_workers))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["pressure_at"] = list(self.pressure_at)
        # Displacement control and the stable path are what every record before these fields
        # ran: leave them out there, so those records (stores, models) stay as they were.
        if math.isinf(self.stiffness):
            del d["stiffness"]
        if self.branches == "stable":
            del d["branches"]
        if self.symmetry == "auto":
            del d["symmetry"]
        return d

    @classmethod
    def from_dict(cls, d: dict | None) -> Settings:
        d = dict(d or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown solver setting(s) {unknown}; known: {sorted(known)}")
        if "pressure_at" in d:
            d["pressure_at"] = tuple(d["pressure_at"])
        return cls(**d)

    def refined(self, factor: float = 2.0) -> Settings:
        """The same settings with every automatic choice refined by ``factor``."""
        d = self.to_dict()
        d["refine"] = self.refine * factor
        for name in ("d_rho", "d_d", "grid_h"):
            if d[name] is not None:
                d[name] = d[name] / factor
        if d["grid_n"] is not None:
            d["grid_n"] = max(4, round(d["grid_n"] * factor))
        d["pressure_at"] = tuple(d["pressure_at"])
        return Settings(**d)

    def resolve(self, scene: Scene) -> Resolution:
        """The mesh and schedule this scene gets (automatic where not overridden)."""
        return Resolution.choose(scene, self)
