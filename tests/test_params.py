"""Scene parameters: the seed cases' conditions, the three descriptions of one scene and their round
trips, physical units and input validation.

Expected numbers come from closed forms written out here (the seed's definitions of xi1, xi2, c_r
and docs/physics.md §2.3) or from docs/physics.md's printed tables, never from the code under test.
"""

import math

import numpy as np
import pytest

from solver.params import (
    ALPHA_J_CRIT,
    BETA_STAR,
    RANGES,
    SEED_CASES,
    PhysicalScene,
    Scene,
    jump_to_contact,
    monotonicity,
    seed_case,
)
from solver.units import DELTA_PER_D, d_to_delta, delta_to_d, rho_to_c

#: The largest Tabor parameter a scene accepts, as solver.params states it.
MU_MAX = RANGES["mu"][1]

TWO_PI_23 = (2.0 * math.pi) ** (2.0 / 3.0)

#: docs/physics.md §2.4: case -> (xi1, xi2, K, A_hat, lambda/sqrt(R eps), A R / c_r^2, eps / R)
TABLE_2_4 = {
    "A2": ("3.26739", "-0.21783", "1.70251", "-0.34050", "3.6905", "-0.09245", "2.94e-3"),
    "A3": ("27.55822", "0.02450", "9.68120", "0.08424", "0.6490", "0.01040", "9.50e-4"),
    "A4": ("52.21701", "0.38989", "21.51004", "0.97515", "0.2921", "0.16547", "5.74e-4"),
}


def _eps_over_r(a2, a3, mu):
    # docs/physics.md §2.3: eps / R = (a2 a3 / (2 pi))^(2/3) / mu.
    return (a2 * a3 / (2.0 * math.pi)) ** (2.0 / 3.0) / mu


def _half_unit(printed: str) -> float:
    """Half a unit in the last digit of a table entry as printed (its rounding error)."""
    mant, _, exp = printed.lower().partition("e")
    decimals = len(mant.partition(".")[2])
    return 0.5 * 10.0 ** (int(exp or 0) - decimals)


# --- the seed cases' conditions -------------------------------------------------------------------


def test_seed_case_a2_is_monotonic():
    s = seed_case("A2")
    # The seed says A2 satisfies (12). beta = 4 pi^2 a1 / a2 = -0.98696 sits 1.3 % inside -1, far
    # more than rounding, so the verdict is not marginal in floating point.
    assert monotonicity(s.xi1, s.xi2).holds
    assert monotonicity(s.xi1, s.xi2).value == pytest.approx(
        4 * math.pi**2 * -0.005 / 0.2, rel=1e-12
    )


def test_seed_case_a3_violates_12_but_troughs_jump():
    s = seed_case("A3")
    assert not monotonicity(s.xi1, s.xi2).holds  # beta = 7.90 > 4.60
    assert jump_to_contact(s.xi1, s.xi2).holds  # alpha_J = 7.78 > 0.570


def test_seed_case_a4_violates_both():
    s = seed_case("A4")
    assert not monotonicity(s.xi1, s.xi2).holds  # beta = 451
    assert not jump_to_contact(s.xi1, s.xi2).holds  # alpha_J = 0.355 < 0.570


@pytest.mark.parametrize("name", ["A2", "A3", "A4"])
def test_condition_values_match_closed_forms(name):
    a1, a2, a3, _ = SEED_CASES[name]["a"]
    s = seed_case(name)
    # docs/physics.md §3.1-3.2: beta = 4 pi^2 a1 / a2 and alpha_J^2 = a3 / (pi^3 a1^2), written in the a's;
    # the code uses xi's, so agreement is algebra up to rounding (1e-12 relative).
    assert monotonicity(s.xi1, s.xi2).value == pytest.approx(4 * math.pi**2 * a1 / a2, rel=1e-12)
    alpha = math.sqrt(a3 / (math.pi**3 * a1**2))
    assert jump_to_contact(s.xi1, s.xi2).value == pytest.approx(alpha, rel=1e-12)


def test_condition_thresholds():
    # x* = 4.493409457909064 is the first positive root of tan x = x (closed-form check in float).
    x_star = 4.493409457909064
    assert math.tan(x_star) == pytest.approx(x_star, rel=1e-10)  # root known to 16 digits
    assert BETA_STAR == pytest.approx(-x_star / math.sin(x_star), rel=1e-12)  # same algebra
    # x + beta* sin x has a double zero at x*: >= 0 on a fine grid (rounding-level slack).
    x = np.linspace(1e-6, 50.0, 200001)
    assert np.min(x + BETA_STAR * np.sin(x)) > -1e-9
    assert ALPHA_J_CRIT == pytest.approx(3.0**0.75 / 4.0, rel=1e-15)  # definition
    # Johnson's threshold is max sin^1.5 psi cos^0.5 psi at psi = pi/3 (grid max: 1e-9 relative).
    psi = np.linspace(0.0, math.pi / 2, 200001)
    g = np.sin(psi) ** 1.5 * np.sqrt(np.cos(psi))
    assert g.max() == pytest.approx(ALPHA_J_CRIT, rel=1e-9)


def test_smooth_sphere_satisfies_both_conditions():
    # xi2 = 0: beta = 0 and alpha_J = inf; both conditions hold by definition.
    assert monotonicity(0.0, 0.0).holds
    assert jump_to_contact(0.0, 0.0).holds


# --- conversions and round trips ------------------------------------------------------------------


@pytest.mark.parametrize("name", ["A2", "A3", "A4"])
def test_table_2_4_to_printed_digits(name):
    _, a2, a3, mu = SEED_CASES[name]["a"]
    s = seed_case(name)
    xi1, xi2, k, a_hat, wl, amp, eps = TABLE_2_4[name]
    got = {
        "xi1": (s.xi1, xi1),
        "xi2": (s.xi2, xi2),
        "K": (s.k, k),
        "A_hat": (s.a_hat, a_hat),
        "lambda": (s.wavelength, wl),
        "A R / c_r^2": (4 * s.xi2 / (3 * math.pi), amp),
        "eps / R": (_eps_over_r(a2, a3, mu), eps),
    }
    for label, (value, printed) in got.items():
        # The table is rounded: agreement within half a unit of its last printed digit.
        assert abs(value - float(printed)) <= _half_unit(printed) * (1 + 1e-9), label


@pytest.mark.parametrize("name", ["A2", "A3", "A4"])
def test_both_routes_to_gap_units_agree(name):
    a1, a2, a3, mu = SEED_CASES[name]["a"]
    s = seed_case(name)
    # docs/physics.md §2.3, route via the a's (independent formulas); the code goes a -> xi -> K, A_hat.
    k_a = TWO_PI_23 * a3 ** (1 / 3) * a2 ** (-2 / 3) * mu**-0.5
    a_hat_a = TWO_PI_23 * a1 * a2 ** (1 / 3) * a3 ** (-2 / 3) * mu
    # Same algebra through different powers: rounding only, 1e-12 relative.
    assert s.k == pytest.approx(k_a, rel=1e-12)
    assert s.a_hat == pytest.approx(a_hat_a, rel=1e-12)


@pytest.mark.parametrize("name", ["A2", "A3", "A4"])
def test_a_xi_gap_round_trips(name):
    a1, a2, a3, mu = SEED_CASES[name]["a"]
    s = seed_case(name)
    # xi from the seed's definitions, written out here.
    assert s.xi1 == pytest.approx(math.pi * (9 * a3 / a2**2) ** (1 / 3), rel=1e-14)
    assert s.xi2 == pytest.approx(math.pi * a1 * (a2 / (3 * a3**2)) ** (1 / 3), rel=1e-14)
    # (xi, mu) -> (A_hat, K) -> (xi, mu): a few float operations each way, 1e-12 relative.
    back = Scene.from_gap(s.a_hat, s.k, mu)
    assert back.xi1 == pytest.approx(s.xi1, rel=1e-12)
    assert back.xi2 == pytest.approx(s.xi2, rel=1e-12)
    # (a, mu) -> (xi, mu) -> (a, mu) needs eps / R (one number the xi's do not carry).
    a = s.to_a(_eps_over_r(a2, a3, mu))
    for key, want in zip(("a1", "a2", "a3", "mu"), (a1, a2, a3, mu), strict=True):
        assert a[key] == pytest.approx(want, rel=1e-12), key  # rounding of cube roots only


def test_gap_inverse_formulas():
    # docs/physics.md §2.3: xi1 = 1.919158 mu^(1/2) K, xi2 = A_hat / (1.563185 mu) (printed 7 digits).
    s = Scene.from_gap(0.5, 3.0, 2.0)
    assert s.xi1 == pytest.approx(1.919158 * math.sqrt(2.0) * 3.0, rel=1e-6)
    assert s.xi2 == pytest.approx(0.5 / (1.563185 * 2.0), rel=1e-6)


def test_delta_d_conversion():
    # Delta = (4 / (9 pi))^(2/3) D / mu = 0.271505 D / mu (docs/physics.md §1.2, 6 printed digits).
    assert DELTA_PER_D == pytest.approx(0.271505, abs=5e-7)
    mu = 1.7
    d = np.linspace(-5.0, 5.0, 11)
    delta = d_to_delta(d, mu)
    np.testing.assert_allclose(delta, (4 / (9 * math.pi)) ** (2 / 3) * d / mu, rtol=1e-15)
    np.testing.assert_allclose(delta_to_d(delta, mu), d, rtol=1e-14, atol=1e-15)  # round trip
    assert d_to_delta(2.0, 1.0) == pytest.approx(0.54301, abs=1e-5)  # seed: D = 2 -> 0.54
    assert isinstance(d_to_delta(2.0, 1.0), float)  # scalars stay scalars
    # rho -> C: c_r = (9 pi / 4)^(1/3) sqrt(mu) in rho units.
    assert float(rho_to_c(1.919158 * 2.0, 4.0)) == pytest.approx(1.0, rel=1e-6)


def test_seed_delta_values_of_case_a2():
    # The seed lists D = -2, -1, 1, 2 at mu = 1 as Delta = -0.54, -0.27, 0.27, 0.54 (2 decimals).
    np.testing.assert_allclose(
        d_to_delta(np.array([-2.0, -1.0, 1.0, 2.0]), 1.0), [-0.54, -0.27, 0.27, 0.54], atol=5e-3
    )


# --- physical units -------------------------------------------------------------------------------


def test_physical_units_of_a_soft_sphere():
    # R = 1 mm, E* = 1 MPa, w = 0.05 J/m^2, eps = 1 nm: a JKR-like contact far beyond mu = 10.
    p = PhysicalScene(1e-3, 1e6, 0.05, 1e-9)
    mu = (1e-3 * 0.05**2 / (1e6**2 * 1e-27)) ** (1 / 3)
    assert p.mu == pytest.approx(mu, rel=1e-14)  # definition of mu, same operations
    assert p.mu == pytest.approx(1357.2088, rel=1e-7)  # (2.5e9)^(1/3), by hand
    c_r = (9 * math.pi * 1e-6 * 0.05 / (4 * 1e6)) ** (1 / 3)
    assert p.c_r_m == pytest.approx(c_r, rel=1e-14)
    assert p.force_unit_n == pytest.approx(3 * math.pi * 1e-3 * 0.05, rel=1e-15)
    assert p.delta_unit_m == pytest.approx(c_r**2 / 1e-3, rel=1e-14)
    # The dimensionless scene only covers mu <= 10: the error names mu and its range.
    with pytest.raises(ValueError, match=rf"mu .*\(0, {MU_MAX:g}\]"):
        p.scene()


def test_physical_round_trip_in_range():
    r, e, w, eps, amp, wl = 1e-6, 1e9, 0.05, 3e-10, 2e-9, 5e-8
    p = PhysicalScene(r, e, w, eps, amp, wl)
    s = p.scene(delta_max=2.0)
    c_r = (9 * math.pi * r**2 * w / (4 * e)) ** (1 / 3)
    mu = (r * w**2 / (e**2 * eps**3)) ** (1 / 3)
    # Closed forms with physical inputs; only rounding separates them (1e-12).
    assert s.mu == pytest.approx(mu, rel=1e-12)
    assert s.xi1 == pytest.approx(2 * math.pi * c_r / wl, rel=1e-12)
    assert s.xi2 == pytest.approx(3 * math.pi * amp * r / (4 * c_r**2), rel=1e-12)
    assert s.k == pytest.approx(2 * math.pi / wl * math.sqrt(r * eps), rel=1e-12)
    assert s.a_hat == pytest.approx(amp / eps, rel=1e-12)
    assert s.c_r == pytest.approx(c_r / math.sqrt(r * eps), rel=1e-12)
    # Delta per D is eps R / c_r^2 (docs/physics.md §1.2) computed from the physical lengths.
    assert s.describe()["delta_per_d"] == pytest.approx(eps * r / c_r**2, rel=1e-12)
    # Back to the seed's groups a1 = A/lambda, a2 = lambda/R, a3 = 2 pi w / (E* lambda).
    a = s.to_a(eps / r)
    assert a["a1"] == pytest.approx(amp / wl, rel=1e-12)
    assert a["a2"] == pytest.approx(wl / r, rel=1e-12)
    assert a["a3"] == pytest.approx(2 * math.pi * w / (e * wl), rel=1e-12)
    # and from those a's to the same scene.
    s2 = Scene.from_a(a["a1"], a["a2"], a["a3"], a["mu"], delta_max=2.0)
    assert s2.xi1 == pytest.approx(s.xi1, rel=1e-12)
    assert s2.xi2 == pytest.approx(s.xi2, rel=1e-12)
    # Results back to SI: F = 1 is 3 pi R w newtons, Delta = 1 is c_r^2 / R metres.
    assert float(p.force_n(1.0)) == pytest.approx(3 * math.pi * r * w, rel=1e-15)
    assert float(p.approach_m(1.0)) == pytest.approx(c_r**2 / r, rel=1e-12)
    assert float(p.radius_m_of(1.0)) == pytest.approx(c_r, rel=1e-12)
    assert float(p.energy_j(1.0)) == pytest.approx(3 * math.pi * w * c_r**2, rel=1e-12)
    assert Scene.from_physical(r, e, w, eps, amp, wl, delta_max=2.0) == s  # same constructor path


def test_smooth_physical_scene():
    s = PhysicalScene(1e-6, 1e9, 0.05, 3e-10).scene()  # default wavelength inf = smooth
    assert s.is_smooth and s.xi1 == 0.0  # exactly: no ripple was given
    assert s.describe()["wavelength"] is None  # JSON has no inf


def test_describe_is_complete():
    d = seed_case("A3").describe()
    for key in ("xi1", "xi2", "mu", "delta_max", "a_hat", "k", "wavelength", "c_r", "d_max"):
        assert key in d
    assert d["monotonicity"]["holds"] is False and d["jump_to_contact"]["holds"] is True


# --- validation -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"xi1": math.nan}, r"xi1 .*not finite.*\[0, 200\]"),
        ({"xi2": math.inf}, r"xi2 .*not finite.*\[-2, 2\]"),
        ({"mu": 0.0}, rf"mu = 0 .*\(0, {MU_MAX:g}\]"),
        ({"mu": -1.0}, rf"mu = -1 .*\(0, {MU_MAX:g}\]"),
        ({"mu": MU_MAX + 1.0}, rf"mu = {MU_MAX + 1.0:g} .*\(0, {MU_MAX:g}\]"),
        ({"xi1": 250.0}, r"xi1 = 250 .*\[0, 200\]"),
        ({"xi2": -3.0}, r"xi2 = -3 .*\[-2, 2\]"),
        ({"delta_max": 0.0}, r"delta_max = 0 .*\(0, 5\]"),
        ({"xi1": 0.0, "xi2": 0.1}, r"xi1 = 0 .*\(0, 200\]"),
        ({"mu": "abc"}, r"mu must be a number"),
    ],
)
def test_scene_validation_names_parameter_and_range(kwargs, pattern):
    args = {"xi1": 5.0, "xi2": 0.1, "mu": 1.0} | kwargs
    with pytest.raises(ValueError, match=pattern):
        Scene(**args)


@pytest.mark.parametrize(
    ("call", "pattern"),
    [
        (lambda: Scene.from_a(-0.005, 0.0, 0.005, 1.0), r"a2 = 0 .*\(0, inf\)"),
        (lambda: Scene.from_a(-0.005, 0.2, -1.0, 1.0), r"a3 = -1 .*\(0, inf\)"),
        (lambda: Scene.from_a(2.0, 0.2, 0.005, 1.0), r"a1 = 2 .*\[-1, 1\]"),
        (lambda: Scene.from_a(math.nan, 0.2, 0.005, 1.0), r"a1 .*not finite"),
        (lambda: Scene.from_gap(0.3, 2.0, 0.0), rf"mu = 0 .*\(0, {MU_MAX:g}\]"),
        (lambda: PhysicalScene(1e-6, 1e9, 0.05, 3e-10, 1e-9, 0.0), r"wavelength_m .*\(0, inf\]"),
        (lambda: PhysicalScene(1e-6, 1e9, 0.05, 3e-10, 1e-9, -1.0), r"wavelength_m .*\(0, inf\]"),
        (lambda: PhysicalScene(0.0, 1e9, 0.05, 3e-10), r"radius_m = 0 .*\(0, inf\)"),
        (lambda: PhysicalScene(1e-6, 1e9, math.nan, 3e-10), r"work_of_adhesion_j_m2 .*finite"),
        (lambda: seed_case("A3").to_a(0.0), r"eps_over_r = 0 .*\(0, 1\]"),
        (lambda: seed_case("A5"), r"case = 'A5' .*A2, A3, A4"),
    ],
)
def test_constructor_validation(call, pattern):
    with pytest.raises(ValueError, match=pattern):
        call()
