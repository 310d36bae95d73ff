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
    "DOMAIN_PER_CONTACT_DIAMETER",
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
#: The 2D domain side is at least this many maximum contact diameters ...  docs/physics.md §5.3 asks
#: for ~2.5 without a far-field model; with the rigid far field added analytically
#: (solver.system.far_field.FarField) the smooth sphere at mu = 1 (h = 0.3) moves F_c and W_d by
#: 0.06% between 2.8 and 1.6 contact diameters, so 2 keeps a margin at 64% of the cost of 2.5.
#: (1.6 itself, tried in issue 26: the smooth sphere's W_d at h = 0.2 -1.18% against the radial
#: solver instead of -0.47%; straight ripples' F_c moved 0.01%.)
DOMAIN_PER_CONTACT_DIAMETER = 2.0
#: ... and the contact diameter plus this many cohesive zones and ripple amplitudes on each side
#: (the attractive force range around the edge, as for the axisymmetric fine mesh).
FORCE_RANGE_ZONES = 2.0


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
    """The 2D grid a scene gets: ``n x n`` square cells of side ``h`` centred on the sphere axis
    (automatic grids have odd ``n``, a cell centred on the axis, except on the mirror-symmetric
    quarter, whose grids are even).

    ``warnings`` lists what the grid cannot resolve (they go into the result); ``reasons`` says
    where each number came from.

    Examples
    --------
    >>> from solver.params import Scene
    >>> from solver.settings import Settings
    >>> g = Grid2D.choose(Scene(0.0, 0.0, 1.0), Settings(grid_h=0.3))
    >>> g.n % 2, g.h, [w.code for w in g.warnings]
    (1, 0.3, ['under_resolved_zone'])
    """

    n: int
    h: float
    side: float
    h_wanted: float
    side_wanted: float
    reasons: dict
    warnings: tuple[Flag, ...]

    @classmethod
    def choose(
        cls,
        scene: Scene,
        s: Settings,
        wavelength: float | None = None,
        amplitude: float | None = None,
        even: bool = False,
    ) -> Grid2D:
        """Automatic grid (overridable by ``s.grid_n`` / ``s.grid_h``).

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
        """
        count = _even if even else _odd
        ref = s.refine
        d_coh = LJ.cohesive_zone(scene.mu)
        wl = scene.wavelength if wavelength is None else wavelength
        amp = abs(scene.a_hat) if amplitude is None else abs(amplitude)
        # Spacing: the radial mesh's candidates (Resolution.choose: the cohesive zone, a cap,
        # resolved troughs), at the 2D grid's own measured thresholds (CELLS_PER_ZONE, H_CAP,
        # CELLS_PER_WAVELENGTH): a cell costs n^2 here, not n.
        cand = {f"cohesive_zone/{CELLS_PER_ZONE:g}": d_coh / CELLS_PER_ZONE, "cap": H_CAP}
        if math.isfinite(wl):
            cand[f"wavelength/{CELLS_PER_WAVELENGTH:g}"] = wl / CELLS_PER_WAVELENGTH
        key = min(cand, key=cand.get)
        h_auto = cand[key] / ref
        # Domain: DOMAIN_PER_CONTACT_DIAMETER maximum contact diameters (JKR estimate at delta_max, widened by the
        # amplitude) or the diameter plus the force range, whichever is larger; the rigid far
        # field beyond it is added analytically (solver.system.far_field.FarField).
        c_max = scene.c_r * jkr_contact_radius(scene.delta_max) + 2.0 * amp / scene.c_r
        side_auto = (
            max(
                DOMAIN_PER_CONTACT_DIAMETER * 2.0 * c_max,
                2.0 * (c_max + FORCE_RANGE_ZONES * min(d_coh, 0.5 * scene.c_r) + 1.0),
            )
            * ref**0.25
        )
        reasons = {}
        warnings = []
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
            reasons["grid"] = (
                f"h: {key}, refine {ref:g}; side: max({DOMAIN_PER_CONTACT_DIAMETER:g} contact "
                "diameters, force range)"
            )
            if n > s.max_grid_n:
                n = s.max_grid_n - (s.max_grid_n % 2 if even else 1 - s.max_grid_n % 2)
                h = side_auto / n
                warnings.append(
                    Flag(
                        GRID_CAPPED,
                        f"grid capped at max_grid_n = {s.max_grid_n}: h = {h:.3g} instead of "
                        f"{h_auto:.3g} ({key})",
                    )
                )
        if h > d_coh / 3.0:
            warnings.append(
                Flag(
                    UNDER_RESOLVED_ZONE,
                    f"under-resolved: grid_h = {h:.3g} exceeds a third of the cohesive zone "
                    f"{d_coh:.3g}; the contact edge advances cell by cell (lattice trapping): "
                    "pull-off and dissipation are grid-dependent",
                )
            )
        if math.isfinite(wl) and h > wl / 8.0:
            warnings.append(
                Flag(
                    UNDER_RESOLVED_RIPPLE,
                    f"under-resolved: grid_h = {h:.3g} gives fewer than 8 cells per surface "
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
            "grid_side": self.side,
            "n_nodes": self.n * self.n,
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
