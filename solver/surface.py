"""Scene surfaces for the 2D solver: concentric ripples (optionally off-centre), one-directional
waviness, and a measured height map.

Units contract
--------------
Lateral lengths in ``sqrt(R eps)`` (``X, Y``), heights in ``eps``, as in the gap equation (see
:mod:`solver.params`).  The elastic surface's height ``U`` (positive toward the sphere) enters the
undeformed gap with a minus sign, ``g0 = GAP_OFFSET + rho^2 / 2 - U`` (``rho`` measured from the
sphere axis), so that the concentric ripple ``U = -A_hat (1 - cos K r)`` reproduces the radial
solver's ``g0`` (:func:`initial_gap`).

* ``concentric``: ``U = -A_hat (1 - cos K r)``, ``r`` measured from the ripple centre, which sits at
  ``offset`` from the sphere axis (``offset`` in sqrt(R eps)).
* ``waviness``: ``U = -A_hat (1 - cos K X)``, waves along X (crests and troughs run along Y), ``X``
  measured from the line ``U = 0`` (a crest for ``A_hat > 0``, a trough for ``A_hat < 0``, as on
  the axis of the concentric ripple), which sits at ``offset[0]`` from the sphere axis.
* ``height_map``: a measured ``U`` on a regular grid of spacing ``map_spacing``, centred on the
  ripple/map origin, interpolated (bilinear, :class:`scipy.interpolate.RegularGridInterpolator`)
  onto the solver grid; zero outside the map.  In ``map_units="physical"`` the heights and the
  spacing are in metres and need the :class:`solver.params.PhysicalScene` (R, eps) to normalize:
  ``U / eps``, ``spacing / sqrt(R eps)``.

``D`` keeps its meaning: at ``D = 0`` the undeformed sphere is one equilibrium spacing above the
surface's reference plane ``U = 0`` on its axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver.params import PhysicalScene, Scene, check_value

#: D is measured from the configuration where the undeformed sphere and the ripple's crest on the
#: axis are one equilibrium spacing apart (H = 1 at rho = 0 when D = 0), i.e. H = 1 - D + g0 - u.
#: Two facts of the seed fix this offset: for A2 the approach and retraction states differ at
#: D = -2 (Delta = -0.54) while they coincide there without it, and the A2 curve then lies on
#: Guduru's, whose Delta = 0 is the touching configuration (docs/physics.md §1.2).
GAP_OFFSET = 1.0

#: Surface kinds of :class:`Scene2D`.
SURFACES = ("concentric", "waviness", "height_map")
#: Largest offset of the sphere axis (units sqrt(R eps)).
MAX_OFFSET = 100.0


@dataclass(frozen=True)
class Scene2D:
    """A scene for the 2D solver: a :class:`~solver.params.Scene` plus the surface.

    Parameters
    ----------
    scene : Scene
        ``xi1``, ``xi2`` (ripple or waviness wavenumber and amplitude; ignored for a height map
        except for the grid), ``mu`` and ``delta_max``.
    surface : str
        One of :data:`SURFACES`.
    offset : tuple of float
        Sphere axis minus the surface origin (ripple centre, waviness crest, map centre), units
        sqrt(R eps), each in ``[-100, 100]``.
    height_map : ndarray, optional
        Surface height ``U`` (``height_map`` only), 2D, finite.
    map_spacing : float, optional
        Spacing of ``height_map`` (``> 0``), in ``map_units``.
    map_units : str
        ``"normalized"`` (eps and sqrt(R eps)) or ``"physical"`` (metres; needs ``physical``).
    physical : PhysicalScene, optional
        The physical parameters that normalize a physical height map.

    Raises
    ------
    ValueError
        Naming the offending parameter and its allowed values.

    Examples
    --------
    >>> from solver.params import seed_case
    >>> Scene2D(seed_case("A2")).is_axisymmetric, Scene2D.waviness(seed_case("A2")).is_axisymmetric
    (True, False)
    """

    scene: Scene
    surface: str = "concentric"
    offset: tuple[float, float] = (0.0, 0.0)
    height_map: np.ndarray | None = field(default=None, compare=False, repr=False)
    map_spacing: float | None = None
    map_units: str = "normalized"
    physical: PhysicalScene | None = None

    def __post_init__(self):
        if not isinstance(self.scene, Scene):
            raise ValueError(f"scene = {self.scene!r} must be a solver.params.Scene")
        if self.surface not in SURFACES:
            raise ValueError(f"surface = {self.surface!r} is not one of {', '.join(SURFACES)}")
        off = tuple(float(v) for v in np.broadcast_to(np.asarray(self.offset, float), (2,)))
        for name, v in zip(("offset_x", "offset_y"), off, strict=True):
            check_value(name, v, -MAX_OFFSET, MAX_OFFSET)
        object.__setattr__(self, "offset", off)
        if self.map_units not in ("normalized", "physical"):
            raise ValueError(f"map_units = {self.map_units!r} is not one of normalized, physical")
        if self.surface == "height_map":
            if self.height_map is None:
                raise ValueError("height_map: surface = 'height_map' needs a 2D array of heights")
            hm = np.array(self.height_map, dtype=float)
            if hm.ndim != 2 or min(hm.shape) < 2:
                raise ValueError(
                    f"height_map must be a 2D array with at least 2 x 2 points, got shape {hm.shape}"
                )
            if not np.all(np.isfinite(hm)):
                raise ValueError("height_map contains non-finite values; allowed: finite heights")
            if self.map_spacing is None:
                raise ValueError("map_spacing: a height map needs its grid spacing (> 0)")
            check_value("map_spacing", self.map_spacing, 0.0, math.inf, lo_in=False, hi_in=False)
            if self.map_units == "physical" and self.physical is None:
                raise ValueError(
                    "physical: a height map in physical units needs the PhysicalScene (R, eps) "
                    "to normalize it"
                )
            hm.setflags(write=False)
            object.__setattr__(self, "height_map", hm)
        elif self.height_map is not None:
            raise ValueError(
                f"height_map given with surface = {self.surface!r}; use surface = 'height_map'"
            )
        if self.surface == "waviness" and self.scene.is_smooth:
            pass  # zero amplitude: the smooth sphere on the grid (the amplitude -> 0 limit)

    # --- constructors -------------------------------------------------------------------------
    @classmethod
    def waviness(cls, scene: Scene, offset: float = 0.0) -> Scene2D:
        """One-directional waviness ``U = -A_hat (1 - cos K X)`` with the scene's ``K, A_hat``."""
        return cls(scene, "waviness", (offset, 0.0))

    @classmethod
    def from_height_map_file(
        cls,
        path: str | Path,
        spacing: float,
        mu: float,
        delta_max: float = 1.0,
        units: str = "normalized",
        physical: PhysicalScene | None = None,
        offset=(0.0, 0.0),
    ) -> Scene2D:
        """A height map from a ``.npy`` file (2D float array of ``U``)."""
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"height map {path} not found")
        hm = np.load(path, allow_pickle=False)
        mu_v = physical.mu if (physical is not None and units == "physical") else mu
        return cls(
            Scene(0.0, 0.0, mu_v, delta_max, label=path.stem),
            "height_map",
            offset,
            hm,
            spacing,
            units,
            physical,
        )

    # --- what the solver needs ----------------------------------------------------------------
    @property
    def is_axisymmetric(self) -> bool:
        """Concentric ripples (or none) about the sphere axis: the radial solver applies."""
        if self.surface == "concentric":
            return self.offset == (0.0, 0.0) or self.scene.is_smooth
        if self.surface == "waviness":
            return self.scene.is_smooth
        return False

    @property
    def why(self) -> str:
        """One line on the geometry (for ``Result.model_reason``)."""
        if self.surface == "concentric":
            if self.offset == (0.0, 0.0) or self.scene.is_smooth:
                return "concentric ripples and a centred sphere"
            return f"concentric ripples with the sphere off-centre by {self.offset}"
        if self.surface == "waviness":
            return "one-directional waviness" + (
                " of zero amplitude" if self.scene.is_smooth else ""
            )
        return "measured height map"

    def _map_normalized(self) -> tuple[np.ndarray, float]:
        hm, sp = self.height_map, float(self.map_spacing)
        if self.map_units == "physical":
            ph = self.physical
            return hm / ph.spacing_m, sp / math.sqrt(ph.radius_m * ph.spacing_m)
        return hm, sp

    def length_scales(self) -> tuple[float, float]:
        """(shortest wavelength to resolve, amplitude) in sqrt(R eps) and eps, for the grid."""
        if self.surface == "height_map":
            hm, sp = self._map_normalized()
            # A sampled map holds nothing shorter than 2 spacings; 12 cells per wavelength as for
            # ripples would demand h = sp / 6, more than the map carries: resolve the map's own
            # spacing (wavelength 12 sp gives h = sp).
            return 12.0 * sp, 0.5 * float(np.ptp(hm))
        return self.scene.wavelength, abs(self.scene.a_hat)

    def surface_height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """``U`` at points ``(x, y)`` measured from the sphere axis (units eps)."""
        sx, sy = x + self.offset[0], y + self.offset[1]
        if self.surface == "height_map":
            hm, sp = self._map_normalized()
            ax = (np.arange(hm.shape[0]) - 0.5 * (hm.shape[0] - 1)) * sp
            ay = (np.arange(hm.shape[1]) - 0.5 * (hm.shape[1] - 1)) * sp
            # Height maps only: scipy.interpolate (and scipy.optimize with it) costs a plain run
            # ~0.3 s of start-up.
            from scipy.interpolate import RegularGridInterpolator

            f = RegularGridInterpolator((ax, ay), hm, bounds_error=False, fill_value=0.0)
            pts = np.stack([np.ravel(sx), np.ravel(sy)], axis=-1)
            return f(pts).reshape(np.shape(sx))
        sc = self.scene
        if sc.is_smooth:
            return np.zeros(np.broadcast(sx, sy).shape)
        r = np.hypot(sx, sy) if self.surface == "concentric" else np.abs(sx) + 0.0 * sy
        return -sc.a_hat * (1.0 - np.cos(sc.k * r))

    def map_covers(self, half_side: float) -> bool:
        """Whether the height map covers a centred square grid of half-side ``half_side``."""
        if self.surface != "height_map":
            return True
        hm, sp = self._map_normalized()
        hx = 0.5 * (hm.shape[0] - 1) * sp
        hy = 0.5 * (hm.shape[1] - 1) * sp
        ox, oy = self.offset
        return half_side + abs(ox) <= hx and half_side + abs(oy) <= hy

    def to_dict(self) -> dict:
        out = self.scene.to_dict() | {"surface": self.surface, "offset": list(self.offset)}
        if self.surface == "height_map":
            out |= {
                "map_shape": list(self.height_map.shape),
                "map_spacing": self.map_spacing,
                "map_units": self.map_units,
            }
        return out


# --- the undeformed gap -----------------------------------------------------------------------


def initial_gap(scene: Scene, rho: np.ndarray) -> np.ndarray:
    """Undeformed gap at D = 0 on the radial mesh: 1 + rho^2/2 + A_hat (1 - cos K rho)
    (A_hat < 0: central trough).

    Examples
    --------
    >>> from solver.params import Scene
    >>> initial_gap(Scene(0.0, 0.0, 1.0), np.array([0.0, 2.0])).tolist()
    [1.0, 3.0]
    """
    g0 = GAP_OFFSET + 0.5 * rho**2
    if not scene.is_smooth:
        g0 = g0 + scene.a_hat * (1.0 - np.cos(scene.k * rho))
    return g0


def ripple_surface(scene: Scene, rho: np.ndarray) -> np.ndarray:
    """The rippled surface U_w = -A_hat (1 - cos K rho) (seed A7), in eps.

    Examples
    --------
    >>> from solver.params import Scene
    >>> float(ripple_surface(Scene(0.0, 0.0, 1.0), np.array([1.0]))[0])
    0.0
    """
    return -scene.a_hat * (1.0 - np.cos(scene.k * rho)) if not scene.is_smooth else 0.0 * rho


def grid_gap(scene2d: Scene2D, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Undeformed gap at D = 0 on the 2D grid: GAP_OFFSET + rho^2/2 - U(x, y).

    Examples
    --------
    >>> from solver.params import Scene
    >>> g = grid_gap(Scene2D(Scene(0.0, 0.0, 1.0)), np.array([0.0]), np.array([2.0]))
    >>> float(g[0]) == GAP_OFFSET + 2.0
    True
    """
    return GAP_OFFSET + 0.5 * (x**2 + y**2) - scene2d.surface_height(x, y)
