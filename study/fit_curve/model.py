"""What a curve fit knows and what it looks for: the sample's geometry and the unknowns.

Units contract: SI throughout. Sphere radius ``R``, ripple amplitude ``A`` (signed: negative is a
central trough) and wavelength ``lambda`` in metres; the LJ spacing ``eps`` in metres. Unknowns:
work of adhesion ``w`` (J/m^2), modulus ``E*`` (Pa), the displacement zero ``z0`` (m: the stage
position at which the undeformed sphere would touch), a load offset ``f0`` (N: what the load cell
reads with nothing on it) and the stage compliance ``1/K`` (m/N). The measured stage position is
``z = z0 + delta + f / K`` and the measured load ``f + f0`` (``delta``, ``f`` the contact's own
approach and load, :mod:`solver.params`).

The least squares works on scaled unknowns, one order of magnitude each: ``ln w``, ``ln E*``,
``z0 / z_scale``, ``f0 / f_scale`` and ``(1/K) f_scale / z_scale`` (the scales: the record's ranges).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solver.params import PhysicalScene, check_positive, check_value

__all__ = ["DEFAULT_SPACING_M", "NAMES", "UNITS", "Geometry", "Unknowns"]

#: The unknowns, in the order of every vector of them.
NAMES = ("w", "E", "z0", "f0", "compliance")
#: Their SI units.
UNITS = {"w": "J/m^2", "E": "Pa", "z0": "m", "f0": "N", "compliance": "m/N"}
#: The LJ equilibrium spacing taken when none is given: a typical van der Waals contact distance
#: (0.3-0.4 nm). It enters only the BEM (through mu), never the zero-range closed form.
DEFAULT_SPACING_M = 0.4e-9


@dataclass(frozen=True)
class Geometry:
    """The sample as stated: sphere radius, ripple amplitude and wavelength, surface kind, and the
    LJ spacing the BEM takes.

    Examples
    --------
    >>> g = Geometry(radius_m=1e-3, amplitude_m=-2e-6, wavelength_m=1e-4)
    >>> p = g.physical(w=0.05, e=1e6)
    >>> round(p.xi1, 3), round(p.xi2, 4)
    (4.442, -0.9427)
    """

    radius_m: float
    amplitude_m: float = 0.0
    wavelength_m: float = math.inf
    surface: str = "concentric"
    spacing_m: float = DEFAULT_SPACING_M

    def __post_init__(self):
        check_positive("radius", self.radius_m)
        check_value("amplitude", self.amplitude_m, -math.inf, math.inf, False, False)
        wl = float(self.wavelength_m)
        if math.isnan(wl) or wl <= 0.0:
            raise ValueError(f"wavelength = {self.wavelength_m!r}: allowed range (0, inf]")
        check_positive("spacing", self.spacing_m)
        if self.surface not in ("concentric", "waviness"):
            raise ValueError(
                f"surface = {self.surface!r}: allowed 'concentric' (Guduru's ripples) or "
                "'waviness' (one-directional waves, 2D grid)"
            )

    @property
    def smooth(self) -> bool:
        return self.amplitude_m == 0.0 or math.isinf(self.wavelength_m)

    def physical(self, w: float, e: float) -> PhysicalScene:
        """The :class:`~solver.params.PhysicalScene` of a candidate ``(w, E*)``."""
        return PhysicalScene(
            radius_m=self.radius_m,
            modulus_pa=e,
            work_of_adhesion_j_m2=w,
            spacing_m=self.spacing_m,
            amplitude_m=0.0 if self.smooth else self.amplitude_m,
            wavelength_m=math.inf if self.smooth else self.wavelength_m,
        )

    def to_dict(self) -> dict:
        return {
            "radius_m": self.radius_m,
            "amplitude_m": self.amplitude_m,
            "wavelength_m": None if math.isinf(self.wavelength_m) else self.wavelength_m,
            "surface": self.surface,
            "spacing_m": self.spacing_m,
        }


@dataclass
class Unknowns:
    """The unknowns' values (SI, :data:`NAMES`), which are free, and the scales of the least
    squares' variables (module docstring).

    Examples
    --------
    >>> u = Unknowns({"w": 0.05, "E": 1e6, "z0": 0.0, "f0": 0.0, "compliance": 0.0},
    ...              free={"w", "E", "z0", "f0"}, z_scale=1e-6, f_scale=1e-3)
    >>> x = u.pack()
    >>> round(u.unpack(x)["E"]), len(x)
    (1000000, 4)
    """

    values: dict
    free: set = field(default_factory=lambda: {"w", "E", "z0", "f0"})
    z_scale: float = 1.0
    f_scale: float = 1.0

    @property
    def names(self) -> list[str]:
        """The free unknowns, in :data:`NAMES` order."""
        return [n for n in NAMES if n in self.free]

    def _to(self, name: str, v: float) -> float:
        if name in ("w", "E"):
            return math.log(v)
        if name == "z0":
            return v / self.z_scale
        if name == "f0":
            return v / self.f_scale
        return v * self.f_scale / self.z_scale

    def _from(self, name: str, x: float) -> float:
        if name in ("w", "E"):
            return math.exp(x)
        if name == "z0":
            return x * self.z_scale
        if name == "f0":
            return x * self.f_scale
        return x * self.z_scale / self.f_scale

    def pack(self, values: dict | None = None) -> np.ndarray:
        v = self.values if values is None else values
        return np.array([self._to(n, v[n]) for n in self.names], dtype=float)

    def unpack(self, x) -> dict:
        out = dict(self.values)
        for n, xi in zip(self.names, x, strict=True):
            out[n] = self._from(n, float(xi))
        return out

    def scaled(self, name: str, value: float) -> float:
        """The least squares' variable of ``name`` at the SI ``value`` (module docstring)."""
        return self._to(name, value)

    def interval(self, name: str, x: float, half: float) -> tuple[float, float]:
        """The SI interval of ``x +- half`` in the scaled variable of ``name``."""
        return self._from(name, x - half), self._from(name, x + half)
