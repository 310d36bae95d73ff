"""Scene parameters and the conversions between the seed's three descriptions of one scene.

Units contract
--------------
Everything here is dimensionless unless a name says otherwise (``*_m`` metres, ``*_n`` newtons,
``*_pa`` pascals, ``*_j_m2`` joules per square metre).

* Guduru/JKR units (the seed's A1-A6): lengths in the JKR radius ``c_r = (9 pi R^2 w / 4 E*)^(1/3)``,
  approach ``Delta = delta R / c_r^2``, load ``F = f / (3 pi R w)`` (compressive positive, JKR pull-off is
  ``F = -1/2``), contact radius ``C = c / c_r``.  The ripple enters through ``xi1 = k c_r`` and
  ``xi2 = 3 pi A R / (4 c_r^2)``.
* Gap-equation (Greenwood) units used by the BEM: lateral ``rho = r / sqrt(R eps)``, vertical
  ``H = h / eps``, approach ``D = delta / eps``; the ripple is ``A_hat (1 - cos K rho)`` with
  ``A_hat = A / eps`` and ``K = k sqrt(R eps)``.
* The seed's material groups ``a1 = A / lambda``, ``a2 = lambda / R``, ``a3 = 2 pi w / (E* lambda)``.

``(a1, a2, a3, mu)`` carries one number more than ``(xi1, xi2, mu)``: the length ratio ``eps / R``
(``eps / R = (a2 a3 / 2 pi)^(2/3) / mu``).  Converting back to the a's therefore needs ``eps_over_r``.

Sign convention: ``a1 < 0`` (hence ``xi2 < 0``, ``A_hat < 0``) is a central trough, ``a1 > 0`` a central
asperity (seed Fig. A1); the undeformed gap is ``rho^2 / 2 + A_hat (1 - cos K rho)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from solver.units import AHAT_PER_XI2, CR_FACTOR, DELTA_PER_D, delta_to_d

#: beta* = -x*/sin x*, x* the first positive root of tan x = x: upper end of the monotonicity range.
BETA_STAR = 4.603338848751700
#: Johnson's threshold 3^(3/4)/4 on alpha_J; troughs jump into contact above it.
ALPHA_J_CRIT = 3.0**0.75 / 4.0

#: Supported ranges of the dimensionless scene, (low, high, low inclusive, high inclusive).
RANGES: dict[str, tuple[float, float, bool, bool]] = {
    "xi1": (0.0, 200.0, True, True),
    "xi2": (-2.0, 2.0, True, True),
    "mu": (0.0, 20.0, False, True),
    "delta_max": (0.0, 5.0, False, True),
}


def check_value(
    name: str, value: float, lo: float, hi: float, lo_in: bool = True, hi_in: bool = True
):
    """Raise ``ValueError`` naming ``name``, its value and the allowed range unless it lies inside.

    Examples
    --------
    >>> check_value("mu", 2.0, 0.0, 20.0, lo_in=False)
    2.0
    >>> check_value("mu", 30.0, 0.0, 20.0, lo_in=False)
    Traceback (most recent call last):
        ...
    ValueError: mu = 30 is outside the allowed range (0, 20]
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    rng = f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"
    if not math.isfinite(v):
        raise ValueError(f"{name} = {value!r} is not finite; allowed range {rng}")
    ok_lo = v >= lo if lo_in else v > lo
    ok_hi = v <= hi if hi_in else v < hi
    if not (ok_lo and ok_hi):
        raise ValueError(f"{name} = {v:g} is outside the allowed range {rng}")
    return v


def check_positive(name: str, value: float) -> float:
    """Raise ``ValueError`` unless ``value`` is finite and > 0.

    Examples
    --------
    >>> check_positive("eps", 4e-10)
    4e-10
    """
    return check_value(name, value, 0.0, math.inf, lo_in=False, hi_in=False)


@dataclass(frozen=True)
class Condition:
    """A validity condition of Guduru's full-contact solution: its governing number and verdict."""

    name: str
    value: float
    holds: bool
    criterion: str

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Scene:
    """One dimensionless scene: ripple wavenumber ``xi1``, ripple amplitude ``xi2``, Tabor ``mu``,
    and the deepest approach of the displacement-controlled cycle ``delta_max`` (Guduru units).

    Raises
    ------
    ValueError
        When a value is not finite or lies outside :data:`RANGES` (the message names the parameter).

    Examples
    --------
    >>> s = Scene(xi1=10.0, xi2=0.02, mu=2.0)
    >>> s.is_smooth, round(s.c_r, 4), round(s.wavelength, 4)
    (False, 2.7141, 1.7053)
    >>> Scene(xi1=10.0, xi2=0.02, mu=30.0)
    Traceback (most recent call last):
        ...
    ValueError: mu = 30 is outside the allowed range (0, 20]
    """

    xi1: float
    xi2: float
    mu: float
    delta_max: float = 1.0
    label: str = field(default="", compare=False)

    def __post_init__(self):
        for name in ("xi1", "xi2", "mu", "delta_max"):
            lo, hi, lo_in, hi_in = RANGES[name]
            object.__setattr__(
                self, name, check_value(name, getattr(self, name), lo, hi, lo_in, hi_in)
            )
        if self.xi1 == 0.0 and self.xi2 != 0.0:
            raise ValueError(
                f"xi1 = 0 (infinite ripple wavelength) with xi2 = {self.xi2:g}: a ripple needs xi1 in "
                f"(0, {RANGES['xi1'][1]:g}]; use xi2 = 0 for the smooth sphere"
            )

    # --- constructors -------------------------------------------------------------------------
    @classmethod
    def from_a(cls, a1: float, a2: float, a3: float, mu: float, delta_max: float = 1.0, label=""):
        """From the seed's groups ``a1 = A/lambda``, ``a2 = lambda/R``, ``a3 = 2 pi w/(E* lambda)``."""
        a1 = check_value("a1", a1, -1.0, 1.0)
        a2 = check_positive("a2", a2)
        a3 = check_positive("a3", a3)
        mu = check_value("mu", mu, *RANGES["mu"])
        xi1 = math.pi * (9.0 * a3 / a2**2) ** (1.0 / 3.0)
        xi2 = math.pi * a1 * (a2 / (3.0 * a3**2)) ** (1.0 / 3.0)
        return cls(xi1=xi1, xi2=xi2, mu=mu, delta_max=delta_max, label=label)

    @classmethod
    def from_gap(cls, a_hat: float, k: float, mu: float, delta_max: float = 1.0, label=""):
        """From the gap equation's ripple amplitude ``A_hat = A/eps`` and wavenumber ``K = k sqrt(R eps)``."""
        mu = check_value("mu", mu, *RANGES["mu"])
        a_hat = check_value("a_hat", a_hat, -1e3, 1e3)
        k = check_value("k", k, 0.0, 1e4)
        return cls(
            xi1=CR_FACTOR * math.sqrt(mu) * k,
            xi2=a_hat / (AHAT_PER_XI2 * mu),
            mu=mu,
            delta_max=delta_max,
            label=label,
        )

    @classmethod
    def from_physical(
        cls,
        radius_m: float,
        modulus_pa: float,
        work_of_adhesion_j_m2: float,
        spacing_m: float,
        amplitude_m: float,
        wavelength_m: float,
        delta_max: float = 1.0,
        label="",
    ):
        """From physical inputs: sphere radius R, combined modulus E*, work of adhesion w, LJ
        equilibrium spacing eps, ripple amplitude A (signed: negative is a central trough) and
        wavelength lambda."""
        return PhysicalScene(
            radius_m, modulus_pa, work_of_adhesion_j_m2, spacing_m, amplitude_m, wavelength_m
        ).scene(delta_max=delta_max, label=label)

    # --- derived quantities -------------------------------------------------------------------
    @property
    def is_smooth(self) -> bool:
        return self.xi2 == 0.0

    @property
    def a_hat(self) -> float:
        """Ripple amplitude A/eps in the gap equation."""
        return AHAT_PER_XI2 * self.mu * self.xi2

    @property
    def k(self) -> float:
        """Ripple wavenumber k sqrt(R eps) in the gap equation."""
        return self.xi1 / (CR_FACTOR * math.sqrt(self.mu))

    @property
    def c_r(self) -> float:
        """JKR radius c_r in units of sqrt(R eps)."""
        return CR_FACTOR * math.sqrt(self.mu)

    @property
    def wavelength(self) -> float:
        """Ripple wavelength in units of sqrt(R eps) (inf for the smooth sphere)."""
        return 2.0 * math.pi / self.k if self.xi1 > 0 else math.inf

    @property
    def d_max(self) -> float:
        """Gap-equation approach D of ``delta_max``."""
        return delta_to_d(self.delta_max, self.mu)

    @property
    def beta(self) -> float:
        """beta = A k^2 R = 4 xi1^2 xi2 / (3 pi): ripple curvature relative to the sphere's."""
        return 4.0 * self.xi1**2 * self.xi2 / (3.0 * math.pi)

    def to_a(self, eps_over_r: float) -> dict[str, float]:
        """The seed's (a1, a2, a3) for a given length ratio eps/R."""
        e = check_value("eps_over_r", eps_over_r, 0.0, 1.0, lo_in=False)
        if self.xi1 == 0.0:
            raise ValueError(
                "xi1 = 0: the a-groups need a finite ripple wavelength, xi1 in (0, 200]"
            )
        cr_over_r = CR_FACTOR * math.sqrt(self.mu * e)
        a2 = 2.0 * math.pi * cr_over_r / self.xi1
        a3 = 2.0 * math.pi * (self.mu * e) ** 1.5 / a2
        a_over_r = 4.0 * self.xi2 * cr_over_r**2 / (3.0 * math.pi)
        return {"a1": a_over_r / a2, "a2": a2, "a3": a3, "mu": self.mu}

    def with_(self, **changes) -> Scene:
        d = {k: getattr(self, k) for k in ("xi1", "xi2", "mu", "delta_max", "label")}
        d.update(changes)
        return Scene(**d)

    def smooth(self) -> Scene:
        """The smooth sphere at the same mu and delta_max."""
        return Scene(xi1=0.0, xi2=0.0, mu=self.mu, delta_max=self.delta_max, label="smooth")

    def to_dict(self) -> dict:
        return {"xi1": self.xi1, "xi2": self.xi2, "mu": self.mu, "delta_max": self.delta_max}

    def describe(self) -> dict:
        """All conversions and both conditions, JSON-ready (snake_case keys)."""
        out = self.to_dict()
        out.update(
            a_hat=self.a_hat,
            k=self.k,
            wavelength=self.wavelength if math.isfinite(self.wavelength) else None,
            c_r=self.c_r,
            d_max=self.d_max,
            beta=self.beta,
            delta_per_d=DELTA_PER_D / self.mu,
            monotonicity=monotonicity(self.xi1, self.xi2).to_dict(),
            jump_to_contact=jump_to_contact(self.xi1, self.xi2).to_dict(),
        )
        return out


# --- validity conditions of Guduru's solution -------------------------------------------------


def monotonicity(xi1: float, xi2: float) -> Condition:
    """Condition (12): the undeformed gap r/R + A k sin(kr) >= 0 is monotonic in r.

    With beta = A k^2 R = 4 xi1^2 xi2 / (3 pi) it holds iff -1 <= beta <= beta* = 4.60334
    (x + beta sin x >= 0 for all x > 0).

    Examples
    --------
    >>> c = monotonicity(10.0, 0.02)
    >>> c.holds, round(c.value, 4)
    (True, 0.8488)
    """
    beta = 4.0 * xi1**2 * xi2 / (3.0 * math.pi)
    return Condition(
        name="monotonicity",
        value=beta,
        holds=bool(-1.0 <= beta <= BETA_STAR),
        criterion=f"-1 <= beta = 4 xi1^2 xi2 / (3 pi) <= {BETA_STAR:.5f}",
    )


def jump_to_contact(xi1: float, xi2: float) -> Condition:
    """Condition (13): Johnson's criterion that the ripple troughs jump into contact.

    alpha_J = 1 / sqrt(xi1 xi2^2) > 3^(3/4)/4 = 0.56988 (no partial contact at zero load).

    Examples
    --------
    >>> c = jump_to_contact(10.0, 0.02)
    >>> c.holds, round(c.value, 3)
    (True, 15.811)
    """
    g = xi1 * xi2**2
    alpha = math.inf if g == 0.0 else 1.0 / math.sqrt(g)
    return Condition(
        name="jump_to_contact",
        value=alpha,
        holds=bool(alpha > ALPHA_J_CRIT),
        criterion=f"alpha_J = 1 / sqrt(xi1 xi2^2) > {ALPHA_J_CRIT:.5f}",
    )


# --- physical units ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PhysicalScene:
    """Physical inputs (SI) and the conversions of results back to newtons and metres.

    Examples
    --------
    >>> p = PhysicalScene(radius_m=1e-3, modulus_pa=1e6, work_of_adhesion_j_m2=0.05, spacing_m=4e-10)
    >>> round(p.mu, 1), round(p.force_unit_n * 1e3, 4)  # mu and 3 pi R w in mN
    (3393.0, 0.4712)
    """

    radius_m: float
    modulus_pa: float
    work_of_adhesion_j_m2: float
    spacing_m: float
    amplitude_m: float = 0.0
    wavelength_m: float = math.inf

    def __post_init__(self):
        check_positive("radius_m", self.radius_m)
        check_positive("modulus_pa", self.modulus_pa)
        check_positive("work_of_adhesion_j_m2", self.work_of_adhesion_j_m2)
        check_positive("spacing_m", self.spacing_m)
        check_value("amplitude_m", self.amplitude_m, -math.inf, math.inf, False, False)
        wl = float(self.wavelength_m)
        if math.isnan(wl) or wl <= 0.0:
            raise ValueError(
                f"wavelength_m = {self.wavelength_m!r} must be > 0 (use inf for a smooth sphere); "
                "allowed range (0, inf]"
            )

    @property
    def mu(self) -> float:
        """Tabor parameter (R w^2 / (E*^2 eps^3))^(1/3)."""
        r, e, w, s = self.radius_m, self.modulus_pa, self.work_of_adhesion_j_m2, self.spacing_m
        return (r * w**2 / (e**2 * s**3)) ** (1.0 / 3.0)

    @property
    def c_r_m(self) -> float:
        """JKR radius (9 pi R^2 w / (4 E*))^(1/3) in metres."""
        r, e, w = self.radius_m, self.modulus_pa, self.work_of_adhesion_j_m2
        return (9.0 * math.pi * r**2 * w / (4.0 * e)) ** (1.0 / 3.0)

    @property
    def force_unit_n(self) -> float:
        """3 pi R w: the unit of F, in newtons."""
        return 3.0 * math.pi * self.radius_m * self.work_of_adhesion_j_m2

    @property
    def delta_unit_m(self) -> float:
        """c_r^2 / R: the unit of Delta, in metres."""
        return self.c_r_m**2 / self.radius_m

    @property
    def energy_unit_j(self) -> float:
        """3 pi w c_r^2: the unit of the dissipated energy W_d = loop integral of F dDelta, in joules."""
        return self.force_unit_n * self.delta_unit_m

    @property
    def xi1(self) -> float:
        """Ripple wavenumber k c_r (0 for a smooth sphere), unchecked against :data:`RANGES`."""
        if math.isinf(self.wavelength_m):
            return 0.0
        return 2.0 * math.pi * self.c_r_m / self.wavelength_m

    @property
    def xi2(self) -> float:
        """Ripple amplitude 3 pi A R / (4 c_r^2) (0 for a smooth sphere), unchecked."""
        if self.xi1 == 0.0:
            return 0.0
        return 3.0 * math.pi * self.amplitude_m * self.radius_m / (4.0 * self.c_r_m**2)

    def scene(self, delta_max: float = 1.0, label: str = "") -> Scene:
        return Scene(xi1=self.xi1, xi2=self.xi2, mu=self.mu, delta_max=delta_max, label=label)

    def force_n(self, f):
        """Normalized load F (units 3 pi R w) to newtons (compressive positive)."""
        return np.asarray(f) * self.force_unit_n

    def approach_m(self, delta):
        """Normalized approach Delta (units c_r^2 / R) to metres."""
        return np.asarray(delta) * self.delta_unit_m

    def radius_m_of(self, c):
        """Normalized contact radius C (units c_r) to metres."""
        return np.asarray(c) * self.c_r_m

    def energy_j(self, w_d):
        """Normalized dissipated energy (units 3 pi w c_r^2) to joules."""
        return np.asarray(w_d) * self.energy_unit_j


# --- the seed's three cases -------------------------------------------------------------------

#: The seed's test cases: (a1, a2, a3, mu), the published pull-off force and what the seed says of
#: conditions (12) and (13).
#: ``pressure_d`` are the D values of the seed's pressure figures (A2(c), A3(c)).
SEED_CASES: dict[str, dict] = {
    "A2": {
        "a": (-0.005, 0.2, 0.005, 1.0),
        "pull_off_seed": None,  # "larger than its smooth counterpart" (Guduru: ~0.66)
        "monotonic": True,
        "jump": True,
        "pressure_d": (-2.0, -1.0, 1.0, 2.0),
    },
    "A3": {
        "a": (0.004, 0.02, 0.03, 2.2),
        "pull_off_seed": 0.55,
        "monotonic": False,
        "jump": True,
        "pressure_d": (-4.46, -3.24, -2.03),
    },
    "A4": {
        "a": (0.08, 0.007, 0.025, 1.6),
        "pull_off_seed": 0.31,
        "monotonic": False,
        "jump": False,
        "pressure_d": (),
    },
}


def seed_case(name: str, delta_max: float = 1.0) -> Scene:
    """The seed's case ``A2``, ``A3`` or ``A4`` as a :class:`Scene`.

    Examples
    --------
    >>> s = seed_case("A2")
    >>> round(s.xi1, 3), round(s.xi2, 4), s.mu
    (3.267, -0.2178, 1.0)
    """
    key = name.upper()
    if key not in SEED_CASES:
        raise ValueError(f"case = {name!r} is not a seed case; allowed: {', '.join(SEED_CASES)}")
    a1, a2, a3, mu = SEED_CASES[key]["a"]
    return Scene.from_a(a1, a2, a3, mu, delta_max=delta_max, label=key)
