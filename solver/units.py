"""Every constant and conversion between the package's unit systems, written once.

Units contract
--------------
Two dimensionless systems (derived in ``docs/physics.md``):

* Guduru/JKR units (the seed's A1-A6): lengths in the JKR radius ``c_r = (9 pi R^2 w / 4 E*)^(1/3)``,
  approach ``Delta = delta R / c_r^2``, load ``F = f / (3 pi R w)`` (compressive positive), contact
  radius ``C = c / c_r``, energies in ``3 pi w c_r^2``.
* Gap-equation (Greenwood) units of the BEM: lateral ``rho = r / sqrt(R eps)``, vertical
  ``H = h / eps``, approach ``D = delta / eps``, pressure ``P = p / (8 w / 3 eps)`` (the LJ law's
  peak-stress scale), energies in ``(8 w / 3) R eps``.

The Tabor parameter ``mu = (R w^2 / E*^2 eps^3)^(1/3)`` links them: ``c_r = CR_FACTOR sqrt(mu)
sqrt(R eps)``.
"""

from __future__ import annotations

import math

import numpy as np

# The cohesive zone is the force law's (solver.interaction), importable here as before.
from solver.interaction import COHESIVE_ZONE, cohesive_zone

__all__ = [
    "AHAT_PER_XI2", "COHESIVE_ZONE", "CR_FACTOR", "DELTA_PER_D", "ENERGY_PER_FD", "FORCE_PER_P",
    "WD_PER_ENERGY", "c_to_rho", "cohesive_zone", "d_to_delta", "delta_to_d", "energy_to_wd",
    "rho_to_c", "stiffness_to_bem",
]  # fmt: skip

#: (9 pi / 4)^(1/3): c_r in units of sqrt(R eps) per sqrt(mu).
CR_FACTOR = (9.0 * math.pi / 4.0) ** (1.0 / 3.0)
#: (4 / 9 pi)^(2/3): Delta = DELTA_PER_D * D / mu.
DELTA_PER_D = (4.0 / (9.0 * math.pi)) ** (2.0 / 3.0)
#: 2 (4 / 9 pi)^(5/3): an energy in (8 w / 3) R eps is WD_PER_ENERGY * E / mu in 3 pi w c_r^2,
#: the unit of the loop area (since c_r^2 = (9 pi / 4)^(2/3) mu R eps).
WD_PER_ENERGY = 2.0 * (4.0 / (9.0 * math.pi)) ** (5.0 / 3.0)
#: 4 / (3 pi) (9 pi / 4)^(2/3): A_hat = AHAT_PER_XI2 * mu * xi2.
AHAT_PER_XI2 = 4.0 / (3.0 * math.pi) * CR_FACTOR**2
#: -8 / (9 pi): the load F (3 pi R w, compressive positive) of a unit of integrated P over rho-area;
#: F = FORCE_PER_P * sum(area * P), the tensile LJ pressure being positive P.
FORCE_PER_P = -8.0 / (9.0 * math.pi)
#: 9 pi / 8 = -1 / FORCE_PER_P: the energy balance dPi/dD = ENERGY_PER_FD * F in the BEM's units.
ENERGY_PER_FD = -1.0 / FORCE_PER_P


def d_to_delta(d, mu):
    """Delta = (4 / 9 pi)^(2/3) D / mu (the seed's mapping).

    Examples
    --------
    >>> round(d_to_delta(1.0, 1.0), 6) == round(DELTA_PER_D, 6)
    True
    """
    return DELTA_PER_D * np.asarray(d, dtype=float) / mu if np.ndim(d) else DELTA_PER_D * d / mu


def delta_to_d(delta, mu):
    """D = mu Delta / (4 / 9 pi)^(2/3).

    Examples
    --------
    >>> round(delta_to_d(d_to_delta(2.5, 3.0), 3.0), 12)
    2.5
    """
    return (
        np.asarray(delta, dtype=float) * mu / DELTA_PER_D
        if np.ndim(delta)
        else delta * mu / DELTA_PER_D
    )


def rho_to_c(rho, mu):
    """Contact radius C = c / c_r from rho = r / sqrt(R eps).

    Examples
    --------
    >>> round(float(rho_to_c(CR_FACTOR, 1.0)), 12)  # rho = c_r at mu = 1: C = 1
    1.0
    """
    return np.asarray(rho) / (CR_FACTOR * math.sqrt(mu))


def c_to_rho(c, mu):
    """rho = C c_r / sqrt(R eps) from the contact radius C = c / c_r.

    Examples
    --------
    >>> round(float(c_to_rho(1.0, 4.0)), 6) == round(2.0 * CR_FACTOR, 6)
    True
    """
    return np.asarray(c) * (CR_FACTOR * math.sqrt(mu))


def energy_to_wd(energy, mu):
    """An energy in (8 w / 3) R eps (the BEM's) in the loop area's unit 3 pi w c_r^2.

    Examples
    --------
    >>> round(energy_to_wd(1.0, 1.0), 6) == round(WD_PER_ENERGY, 6)
    True
    """
    return WD_PER_ENERGY * energy / mu


def stiffness_to_bem(k, mu):
    """A stage spring's stiffness K (force unit over the Delta unit, 3 pi R w / (c_r^2 / R)) in the
    BEM's units, energy per D^2 ((8 w / 3) R eps / eps^2): the spring energy (1/2) K' (S - D)^2 with
    ``K' = ENERGY_PER_FD * DELTA_PER_D * K / mu`` (from F = K (S_Delta - Delta) and
    ENERGY_PER_FD F = K' (S - D)); ``inf`` stays ``inf``.

    Examples
    --------
    >>> stiffness_to_bem(math.inf, 1.0), stiffness_to_bem(0.0, 1.0)
    (inf, 0.0)
    """
    return ENERGY_PER_FD * DELTA_PER_D * k / mu
