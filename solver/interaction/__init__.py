"""The Lennard-Jones 9-3 surface force law and every length that follows from it: one home.

Units contract: gap ``H = h / eps``; traction ``P = p / (8 w / 3 eps)`` with attraction positive;
energy per area ``Psi`` in units of ``(8 w / 3)`` so that ``dPsi/dH = P``; lateral lengths in
``sqrt(R eps)``; the Tabor parameter ``mu`` dimensionless.

    P(H)   = H^-3 - H^-9              zero at H = 1, peak 2/(3 sqrt 3) at H = 3^(1/6)
    Psi(H) = -1/(2 H^2) + 1/(8 H^8)   Psi(1) = -3/8 (= -w in physical units)
    P'(H)  = -3 H^-4 + 9 H^-10

:data:`LJ` (a :class:`LennardJones`) is the law the solver uses, with what follows from it: the
cohesive zone at a JKR-like edge, the band of gaps where the traction varies on that scale (where
the moving mesh refines), the rigid gap at which the surfaces jump in (the cycle starts outside
it) and how fast a mesh's tail may grow while it still carries the law's far field.  The compiled
pass over a gap array is :func:`solver.interaction.kernel.lj_all` (numba; imported on first use,
so that importing the law stays free of numba).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "COHESIVE_ZONE", "H_PEAK", "LJ", "PEAK_TRACTION", "LennardJones", "cohesive_zone", "lj_all",
    "potential", "traction", "traction_slope",
]  # fmt: skip

#: Peak tension P at H = 3^(1/6) (sigma_th = 16 w / (9 sqrt 3 eps) in physical units).
PEAK_TRACTION = 2.0 / (3.0 * np.sqrt(3.0))
#: Gap of peak tension.
H_PEAK = 3.0 ** (1.0 / 6.0)
#: Irwin/Dugdale cohesive-zone length at a JKR-like edge: d / sqrt(R eps) = COHESIVE_ZONE * mu^(-3/2)
#: (docs/physics.md, the cohesive zone).
COHESIVE_ZONE = 0.7455


@dataclass(frozen=True)
class LennardJones:
    """The 9-3 law with its derived lengths (gap-equation units).

    Parameters
    ----------
    band_lo, band_hi : float
        Gaps between these bounds vary on the cohesive-zone scale (the moving mesh's refinement
        band, :func:`solver.path.adaptive_mesh.refinement_set`): H = 1.05 carries 57% of the peak
        traction (inside the contact, a few cohesive zones from the edge, where the regularized
        crack-tip field rises to the peak), H = 3 carries 10% of it and lies about one cohesive
        zone outside a JKR-like edge.  Beyond both the field varies on the scale of the distance
        to the edge, which the graded spacing follows; the band H in (1, 1.05) inside a JKR-like
        contact is wide and smooth, and refining it would double the fine zone.
    jump_in_base, jump_in_per_mu : float
        The rigid gap at which the separated surfaces jump into contact is below
        ``jump_in_base + jump_in_per_mu * mu`` (docs/physics.md §5.4): a cycle started there
        starts on the separated branch.

    Examples
    --------
    >>> LJ.cohesive_zone(1.0)
    0.7455
    >>> LJ.jump_in_gap(2.0)
    10.4
    >>> bool(abs(LJ.traction(LJ.h_peak) - PEAK_TRACTION) < 1e-15)
    True
    """

    band_lo: float = 1.05
    band_hi: float = 3.0
    jump_in_base: float = 3.0
    jump_in_per_mu: float = 3.7

    peak_traction = PEAK_TRACTION
    h_peak = H_PEAK

    @staticmethod
    def traction(h):
        """P(H) = H^-3 - H^-9 (attraction positive)."""
        h = np.asarray(h, dtype=float)
        return h**-3 - h**-9

    @staticmethod
    def traction_slope(h):
        """dP/dH = -3 H^-4 + 9 H^-10."""
        h = np.asarray(h, dtype=float)
        return -3.0 * h**-4 + 9.0 * h**-10

    @staticmethod
    def potential(h):
        """Psi(H) = -1/(2H^2) + 1/(8H^8), with dPsi/dH = P."""
        h = np.asarray(h, dtype=float)
        return -0.5 * h**-2 + 0.125 * h**-8

    @staticmethod
    def cohesive_zone(mu: float) -> float:
        """Cohesive-zone length at a JKR-like edge in sqrt(R eps): COHESIVE_ZONE * mu^(-3/2)."""
        return COHESIVE_ZONE * mu**-1.5

    def jump_in_gap(self, mu: float) -> float:
        """The rigid gap (eps) outside which the separated surfaces do not jump in."""
        return self.jump_in_base + self.jump_in_per_mu * mu

    @staticmethod
    def tail_growth(growth: float, refine: float) -> float:
        """Spacing growth per element of a radial mesh's graded tail, where the gap opens and the
        law's far field ``P ~ H^-3`` decays smoothly: ``growth`` (``Settings.tail_growth``) at
        ``refine = 1``, its excess over 1 divided by ``refine`` (a refined run grades slower)."""
        return 1.0 + (growth - 1.0) / refine


#: The law the solver uses.
LJ = LennardJones()

# the law's functions under their module-level names (tests, the references)
traction = LennardJones.traction
traction_slope = LennardJones.traction_slope
potential = LennardJones.potential
cohesive_zone = LennardJones.cohesive_zone


def __getattr__(name):
    if name == "lj_all":  # the compiled pass: numba loads on first use only
        from solver.interaction.kernel import lj_all

        return lj_all
    raise AttributeError(f"module 'solver.interaction' has no attribute {name!r}")
