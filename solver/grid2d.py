"""The 2D FFT grid a scene gets: cell side and count from the scene, overridable, with its flags.

Units contract: lengths in ``sqrt(R eps)`` (cell side, domain side), as in the gap equation (see
:mod:`solver.params`).  The spacing follows the radial mesh's reasons
(:mod:`solver.resolution`); the domain holds the contact at ``delta_max`` and its force range.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

from solver.interaction import LJ
from solver.params import Scene
from solver.resolution import jkr_contact_radius
from solver.status import (
    GRID_CAPPED,
    SMALL_DOMAIN,
    UNDER_RESOLVED_RIPPLE,
    UNDER_RESOLVED_ZONE,
    Flag,
)

if TYPE_CHECKING:
    from solver.settings import Settings

__all__ = [
    "CELLS_PER_WAVELENGTH",
    "CELLS_PER_ZONE",
    "DOMAIN_MARGIN",
    "FORCE_RANGE_ZONES",
    "H_CAP",
    "Grid2D",
]

#: Cells per cohesive zone, the cell cap and cells per ripple wavelength of the automatic grid.
#: Measured F_c against the radial solver refined 2x at h = 0.24 (mu = 1: 3.1 cells per zone, 10
#: per wavelength): A2 +0.024%, the partial-contact ripple (5, 0.6) -0.13%; the smooth sphere
#: -0.04% at h = 0.2; straight ripples (3.27, 0.2, mu = 1) -0.24% against the grid refined 2x
#: (bench_2d.py).  The radial mesh's 5 per zone and 0.12 cap cost 4x the cells for < 0.3%.
CELLS_PER_ZONE = 3.0
H_CAP = 0.24
CELLS_PER_WAVELENGTH = 10.0
#: The 2D domain side: the maximum contact diameter (JKR estimate at delta_max, widened by the
#: amplitude) plus, on each side, the attraction's range around the edge: FORCE_RANGE_ZONES
#: cohesive zones (at most half a c_r) and DOMAIN_MARGIN.  The rigid far field beyond it is added
#: analytically (solver.system.far_field.FarField).  Why a margin and not a multiple of the
#: diameter: outside the contact the gap opens over a distance set by the force law, not by the
#: contact's size, which grows with mu in these units.  Measured against the former two contact
#: diameters at the same h (F_c, W_d): straight ripples (3.27, 0.2) mu = 1 / 1.5 / 2 -0.008% /
#: -0.006% / -0.006%, W_d -0.04% / +0.02% / +0.20% (202^2 -> 136^2 cells at mu = 2: 1.8x
#: faster); (6.1, 0.05, mu = 2) -0.024%, +0.15%; the smooth sphere at mu = 1.5 on the 2D grid
#: -0.022%, +0.21%; A2 -0.001%, -0.25%.  The smooth sphere's W_d at mu = 1 takes one of two
#: values 0.73% apart as the side changes (h = 0.16: 0.007123 or 0.007175 over sides 10.1-12.6,
#: not monotone in the side: where the jumps fall on the D steps), F_c within 0.01%.
FORCE_RANGE_ZONES = 2.0
DOMAIN_MARGIN = 1.0


def _odd(cells: float) -> int:
    """The odd cell count >= ``cells`` (at least 5).  An odd grid has a cell centred on the sphere
    axis; at coarse spacing the pull-off depends on it (smooth sphere, mu = 1, h = 0.3: 0.8%
    between odd and even grids, the small contact at pull-off being a few cells across)."""
    n = max(5, math.ceil(cells - 1e-9))
    return n if n % 2 else n + 1


def _even(cells: float) -> int:
    """The even cell count >= ``cells`` (at least 6): the mirror-symmetric quarter's grids
    (:mod:`solver.substrate.mirror2d`), whose symmetry axes run between cells.  On straight
    ripples (3.27, 0.2, mu = 1, h = 0.24) the even grid's F_c is +0.06% and its W_d -0.8% from
    the grid refined 2x, the odd grid's -0.24% and -1.7%; on the concentric check scenes the odd
    grid is the closer to the radial solver (smooth sphere W_d -0.44% against -1.25%), which is
    why they keep it."""
    n = max(6, math.ceil(cells - 1e-9))
    return n if n % 2 == 0 else n + 1


@dataclass(frozen=True)
class Grid2D:
    """The 2D grid a scene gets: ``n x ny`` cells of ``h x hy`` (X, Y) on a square domain of side
    ``side`` centred on the sphere axis (automatic grids have odd counts, a cell centred on the
    axis, except on the mirror-symmetric quarter and for straight ripples, whose grids are even).

    Cells are square except for straight ripples (``U`` varies along X only, ``ripple_along_x``):
    there the ripple's wavelength sets the cell side across the crests (``h``, along X) and not
    along them (``hy``: the cohesive zone and the cap only).  ``warnings`` lists what the grid
    cannot resolve (they go into the result); ``reasons`` says where each number came from.

    Examples
    --------
    >>> from solver.params import Scene
    >>> from solver.settings import Settings
    >>> g = Grid2D.choose(Scene(0.0, 0.0, 1.0), Settings(grid_h=0.3))
    >>> g.n % 2, g.h, g.shape == (g.n, g.n), [w.code for w in g.warnings]
    (1, 0.3, True, ['under_resolved_zone'])
    >>> w = Grid2D.choose(Scene(24.7, 0.4, 1.0), Settings(), even=True, ripple_along_x=True)
    >>> w.n > 4 * w.ny, w.hy / w.h > 4.0  # fine across the crests, coarse along them
    (True, True)
    """

    n: int
    h: float
    side: float
    h_wanted: float
    side_wanted: float
    reasons: dict
    warnings: tuple[Flag, ...]
    #: cells and cell side along Y (default: those along X, square cells)
    ny: int | None = None
    hy: float | None = None

    def __post_init__(self):
        if self.ny is None:
            object.__setattr__(self, "ny", self.n)
        if self.hy is None:
            object.__setattr__(self, "hy", self.h)

    @property
    def shape(self) -> tuple[int, int]:
        """Cells along X and Y."""
        return (self.n, self.ny)

    @property
    def spacing(self) -> tuple[float, float]:
        """Cell sides along X and Y (units sqrt(R eps))."""
        return (self.h, self.hy)

    @property
    def cells(self) -> int:
        """Number of cells ``n ny``."""
        return self.n * self.ny

    @classmethod
    def choose(
        cls,
        scene: Scene,
        s: Settings,
        wavelength: float | None = None,
        amplitude: float | None = None,
        even: bool = False,
        ripple_along_x: bool = False,
    ) -> Grid2D:
        """Automatic grid (overridable by ``s.grid_n`` / ``s.grid_h``: square cells).

        Parameters
        ----------
        scene : Scene
            mu and delta_max set the cohesive zone and the contact size.
        wavelength : float, optional
            Shortest surface wavelength to resolve (units sqrt(R eps)); default the scene's ripple.
        amplitude : float, optional
            Surface amplitude (units eps) that widens the contact; default ``|A_hat|``.
        even : bool
            Automatic cell counts even (the mirror-symmetric quarter), else odd.
        ripple_along_x : bool
            The surface varies along X only (straight ripples): the wavelength sets the cell
            side along X alone.
        """
        count = _even if even else _odd
        ref = s.refine
        d_coh = LJ.cohesive_zone(scene.mu)
        wl = scene.wavelength if wavelength is None else wavelength
        amp = abs(scene.a_hat) if amplitude is None else abs(amplitude)
        # Spacing: the radial mesh's candidates (Resolution.choose: the cohesive zone, a cap,
        # resolved troughs), at the 2D grid's own measured thresholds (CELLS_PER_ZONE, H_CAP,
        # CELLS_PER_WAVELENGTH): a cell costs n^2 here, not n.
        cand_y = {f"cohesive_zone/{CELLS_PER_ZONE:g}": d_coh / CELLS_PER_ZONE, "cap": H_CAP}
        cand = dict(cand_y)
        if math.isfinite(wl):
            cand[f"wavelength/{CELLS_PER_WAVELENGTH:g}"] = wl / CELLS_PER_WAVELENGTH
        if not ripple_along_x:
            cand_y = cand
        key = min(cand, key=cand.get)
        key_y = min(cand_y, key=cand_y.get)
        h_auto = cand[key] / ref
        hy_auto = cand_y[key_y] / ref
        # Domain: the maximum contact diameter (JKR estimate at delta_max, widened by the
        # amplitude) plus the force range on each side (see DOMAIN_MARGIN).
        c_max = scene.c_r * jkr_contact_radius(scene.delta_max) + 2.0 * amp / scene.c_r
        margin = FORCE_RANGE_ZONES * min(d_coh, 0.5 * scene.c_r) + DOMAIN_MARGIN
        side_auto = 2.0 * (c_max + margin) * ref**0.25
        reasons = {}
        warnings = []
        cap = s.max_grid_n**2
        if s.grid_n is not None and s.grid_h is not None:
            n, h = s.grid_n, s.grid_h
            reasons["grid"] = "override (grid_n, grid_h)"
        elif s.grid_h is not None:
            h = s.grid_h
            n = count(side_auto / h)
            reasons["grid"] = "override grid_h; n from the automatic domain side"
        elif s.grid_n is not None:
            n = s.grid_n
            h = side_auto / n
            reasons["grid"] = "override grid_n; h from the automatic domain side"
        else:
            n = count(side_auto / h_auto)
            h = h_auto
            ny = count(n * h / hy_auto)
            why_y = "" if key_y == key else f"; hy: {key_y}"
            reasons["grid"] = (
                f"h: {key}{why_y}, refine {ref:g}; side: contact diameter + force range"
            )
            if n * ny > cap:
                # coarser by one factor on both axes (the aspect kept), to max_grid_n^2 cells
                k = math.sqrt(n * ny / cap)
                while n * ny > cap:
                    n = count(side_auto / (h_auto * k))
                    ny = count(side_auto / (hy_auto * k))
                    k *= 1.002
                h = side_auto / n
                warnings.append(
                    Flag(
                        GRID_CAPPED,
                        f"grid capped at max_grid_n = {s.max_grid_n} ({cap} cells): h = {h:.3g} "
                        f"instead of {h_auto:.3g} ({key})",
                    )
                )
            if ny == n:
                hy = h  # square cells exactly (not n h / n, which may differ in the last bit)
            else:
                hy = n * h / ny
            return cls._flagged(n, h, ny, hy, h_auto, side_auto, d_coh, wl, reasons, warnings)
        return cls._flagged(n, h, n, h, h_auto, side_auto, d_coh, wl, reasons, warnings)

    @classmethod
    def _flagged(cls, n, h, ny, hy, h_auto, side_auto, d_coh, wl, reasons, warnings) -> Grid2D:
        """The grid with the flags of what it cannot resolve."""
        coarse = max(h, hy)
        if coarse > d_coh / 3.0:
            warnings.append(
                Flag(
                    UNDER_RESOLVED_ZONE,
                    f"under-resolved: grid_h = {coarse:.3g} exceeds a third of the cohesive zone "
                    f"{d_coh:.3g}; the contact edge advances cell by cell (lattice trapping): "
                    "pull-off and dissipation are grid-dependent",
                )
            )
        across = h if hy != h else coarse  # straight ripples: the wavelength is along X
        if math.isfinite(wl) and across > wl / 8.0:
            warnings.append(
                Flag(
                    UNDER_RESOLVED_RIPPLE,
                    f"under-resolved: grid_h = {across:.3g} gives fewer than 8 cells per surface "
                    f"wavelength {wl:.3g}",
                )
            )
        if n * h < 0.8 * side_auto:
            warnings.append(
                Flag(
                    SMALL_DOMAIN,
                    f"small domain: side = {n * h:.3g} < automatic {side_auto:.3g}; the "
                    "interaction zone at delta_max may be cut off",
                )
            )
        return cls(
            n=int(n),
            h=float(h),
            side=float(n * h),
            h_wanted=float(h_auto),
            side_wanted=float(side_auto),
            reasons=reasons,
            warnings=tuple(warnings),
            ny=int(ny),
            hy=float(hy),
        )

    def record(self, res, surface: str, offset, wavelength: float) -> dict:
        """The record's resolution of a 2D run on this grid: the grid, the surface, and the
        displacement steps of the scene's :class:`~solver.resolution.Resolution` ``res``.

        Examples
        --------
        >>> from solver.params import Scene
        >>> from solver.settings import Settings
        >>> scene, s = Scene(0.0, 0.0, 1.0), Settings(grid_n=15, grid_h=0.3)
        >>> rec = Grid2D.choose(scene, s).record(s.resolve(scene), "concentric", (0.0, 0.0), math.inf)
        >>> rec["n_nodes"], rec["wavelength"], rec["reasons"]["grid"]
        (225, None, 'override (grid_n, grid_h)')
        """
        return {
            "grid_n": self.n,
            "grid_h": self.h,
            "grid_ny": self.ny,
            "grid_hy": self.hy,
            "grid_side": self.side,
            "n_nodes": self.cells,
            "grid_h_wanted": self.h_wanted,
            "grid_side_wanted": self.side_wanted,
            "surface": surface,
            "offset": list(offset),
            "d_d": res.d_d,
            "d_max": res.d_max,
            "d_min_step": res.d_min_step,
            "cohesive_zone": res.cohesive_zone,
            "wavelength": wavelength if math.isfinite(wavelength) else None,
            "reasons": dict(self.reasons) | {"d_d": res.reasons["d_d"]},
        }

    def to_dict(self) -> dict:
        d = asdict(self)
        d["warnings"] = [w.to_dict() for w in self.warnings]
        return d
