"""Analytic references: Struve guard, JKR, Guduru (A1-A3), Kesari's envelope (A5, A6), the validity
flag and the displacement-controlled cycle on the folded curve.

Independent references used here: adaptive quadrature (Struve integrals and Sneddon's punch
integrals, Sneddon 1965), closed forms (JKR points, the JKR loop area), the asymptotic series
of H_n - Y_n (DLMF 11.6.1) and a brute-force quasi-static simulation of the cycle.
"""

import math

import numpy as np
import pytest
from scipy import integrate, optimize, special

from solver.params import seed_case
from solver.reference import (
    analytic_cycle,
    energy_release_rate,
    guduru_ddelta_dc,
    guduru_delta,
    guduru_dforce_dc,
    guduru_force,
    guduru_hertz_force,
    guduru_pull_off_load_control,
    guduru_validity,
    jkr_delta,
    jkr_force,
    kesari_envelope,
    load_control_pull_off,
    struve,
    struve_safe,
)

C_PULL_LOAD = 2.0 ** (-1.0 / 3.0)  # JKR load-control pull-off radius
C_DETACH = 18.0 ** (-1.0 / 3.0)  # JKR displacement-control detachment radius
C_JUMP_IN = (8.0 / 9.0) ** (1.0 / 3.0)  # JKR zero-range jump-in radius (Delta = 0)


def _seed(name):
    s = seed_case(name)
    return s.xi1, s.xi2


def _struve_ref(n, z):
    """H_n(z) = 2 (z/2)^n / (sqrt(pi) Gamma(n + 1/2)) int_0^1 (1 - t^2)^(n - 1/2) sin(z t) dt,
    with the (1 - t)^(n - 1/2) end singularity handled by quad's algebraic weight (a different
    route from the module's t = sin(theta) substitution)."""
    pref = 2.0 * (0.5 * z) ** n / (math.sqrt(math.pi) * math.gamma(n + 0.5))
    val, _ = integrate.quad(
        lambda t: (1.0 + t) ** (n - 0.5) * math.sin(z * t),
        0.0,
        1.0,
        weight="alg",
        wvar=(0.0, n - 0.5),
        limit=500,
        epsabs=1e-14,
    )
    return pref * val


# --- Struve -------------------------------------------------------------------------------------


def test_struve_safe_at_scipy_nan_point():
    z = 25.76537  # inside scipy's NaN window around a zero of H0 (scipy #5979)
    v = struve_safe(0, z)
    assert math.isfinite(v)
    # Both are quad results of a smooth integrand; the value is ~7e-7 (next to a zero), so the
    # comparison is absolute at quad's accuracy.
    assert v == pytest.approx(_struve_ref(0, z), abs=1e-13)
    arr = struve_safe(0, np.array([25.7653, 25.76537, 25.7654]))
    assert arr.shape == (3,) and np.all(np.isfinite(arr))


@pytest.mark.parametrize("n", [0, 1, 2])
@pytest.mark.parametrize("z", [0.3, 2.0, 7.5, 25.76537, 61.0, 300.0])
def test_struve_safe_matches_quadrature(n, z):
    # scipy's series/asymptotic evaluation and adaptive quadrature agree to ~1e-12 relative
    # (max 6e-13 seen on 600 random z in [0, 1000]); 1e-10 leaves a margin.
    assert struve_safe(n, z) == pytest.approx(_struve_ref(n, z), rel=1e-10, abs=1e-13)


@pytest.mark.parametrize("n", [0, 1, 2])
def test_struve_fallback_for_every_order(monkeypatch, n):
    z = np.array([0.0, 0.7, 5.0, 33.3, 250.0])
    want = special.struve(n, z)
    # Make scipy fail everywhere: every value must then come from the quadrature fallback.
    monkeypatch.setattr(struve.special, "struve", lambda n, z: np.full(np.shape(z), np.nan))
    got = struve_safe(n, z)
    # Fallback vs scipy where scipy is fine: quadrature accuracy (~1e-13), 1e-10 relative margin.
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-13)


def test_struve_safe_rejects_other_orders():
    with pytest.raises(ValueError, match="n = 3"):
        struve_safe(3, 1.0)


def test_struve_large_argument_asymptotics():
    # DLMF 11.6.1: H0 - Y0 = (2/pi)(1/z - 1/z^3 + ...), H1 - Y1 = (2/pi)(1 + 1/z^2 - ...). The error
    # of the one-term forms used for Kesari's envelope is the next term; the term after that is
    # smaller by 9/z^2 (H0) and 3/z^2 (H1), < 0.4 % at z >= 50, so 1.01 x the next term bounds it.
    z = np.linspace(50.0, 500.0, 4001)
    r0 = struve_safe(0, z) - special.y0(z) - 2.0 / (math.pi * z)
    r1 = struve_safe(1, z) - special.y1(z) - 2.0 / math.pi
    assert np.all(np.abs(r0) <= 1.01 * 2.0 / (math.pi * z**3))
    assert np.all(np.abs(r1) <= 1.01 * 2.0 / (math.pi * z**2))


# --- JKR ----------------------------------------------------------------------------------------


def test_jkr_special_points():
    # Closed forms of (A4) at the radii above; algebra, so agreement to rounding (1e-14).
    assert float(jkr_force(C_PULL_LOAD)) == pytest.approx(-0.5, abs=1e-14)
    assert float(jkr_force(C_DETACH)) == pytest.approx(-5.0 / 18.0, abs=1e-14)
    assert float(jkr_delta(C_JUMP_IN)) == pytest.approx(0.0, abs=1e-14)
    assert float(jkr_force(C_JUMP_IN)) == pytest.approx(-4.0 / 9.0, abs=1e-14)
    # (A4) by hand: Delta = 18^(-2/3) - (2/3) sqrt2 18^(-1/6) = -0.4368 and
    # 2^(-2/3) - (2/3) sqrt2 2^(-1/6) = -0.2100 (4 decimals: half a unit is 5e-5).
    assert float(jkr_delta(C_DETACH)) == pytest.approx(-0.4368, abs=5e-5)
    assert float(jkr_delta(C_PULL_LOAD)) == pytest.approx(-0.2100, abs=5e-5)


def test_xi2_zero_reproduces_jkr_exactly():
    c = np.linspace(1e-3, 4.0, 1001)
    # xi2 = 0 is the smooth sphere: identical numbers, not merely close.
    np.testing.assert_array_equal(guduru_delta(c, 7.0, 0.0), jkr_delta(c))
    np.testing.assert_array_equal(guduru_force(c, 7.0, 0.0), jkr_force(c))
    # Through the Struve terms: a 1e-200 ripple changes nothing in double precision.
    np.testing.assert_array_equal(guduru_delta(c, 7.0, 1e-200), jkr_delta(c))
    np.testing.assert_array_equal(guduru_force(c, 7.0, 1e-200), jkr_force(c))


def test_jkr_load_control_pull_off():
    p = load_control_pull_off(0.0, 0.0)
    # brentq on dF/dC to 1e-14 in C; F is flat at its minimum, so F_c is exact to rounding.
    assert p.force == pytest.approx(0.5, abs=1e-13)
    assert p.c == pytest.approx(C_PULL_LOAD, abs=1e-10)  # root of a smooth function, tight
    assert guduru_pull_off_load_control(0.0, 0.0) == pytest.approx(0.5, abs=1e-13)


# --- Guduru (A1, A2) ----------------------------------------------------------------------------


def _sneddon(c, xi1, xi2):
    """Delta and F at contact radius C by quadrature of Sneddon's punch integrals, in Guduru
    units: gap G(r) = r^2/2 + a (1 - cos xi1 r), a = 4 xi2 / (3 pi);
    Delta_H = int_0^C G'/sqrt(1 - r^2/C^2) dr, F_H = (3/2) int_0^C r^2 G'/sqrt(C^2 - r^2) dr,
    and the JKR flat-punch terms -(2/3) sqrt(2C), -sqrt(2 C^3)."""
    a = 4.0 * xi2 / (3.0 * math.pi)

    def gp(r):
        return r + a * xi1 * math.sin(xi1 * r)

    opts = dict(weight="alg", wvar=(0.0, -0.5), limit=500, epsabs=1e-14)
    # 1/sqrt(1 - r^2/C^2) = C / sqrt(C + r) * (C - r)^(-1/2): quad's algebraic weight takes the
    # root.
    dh, _ = integrate.quad(lambda r: gp(r) * c / math.sqrt(c + r), 0.0, c, **opts)
    fh, _ = integrate.quad(lambda r: r * r * gp(r) / math.sqrt(c + r), 0.0, c, **opts)
    return dh - (2.0 / 3.0) * math.sqrt(2.0 * c), 1.5 * fh - math.sqrt(2.0 * c**3)


@pytest.mark.parametrize("case", ["A2", "A3", "A4"])
@pytest.mark.parametrize("c", [0.2, 0.79, 1.5, 2.7])
def test_a1_a2_match_sneddon_quadrature(case, c):
    xi1, xi2 = _seed(case)
    d_ref, f_ref = _sneddon(c, xi1, xi2)
    # Two exact routes (Struve closed form vs quadrature of the defining integrals); quad reaches
    # ~1e-13, the Struve terms are O(10) at most here: 1e-10 absolute.
    assert float(guduru_delta(c, xi1, xi2)) == pytest.approx(d_ref, abs=1e-10)
    assert float(guduru_force(c, xi1, xi2)) == pytest.approx(f_ref, abs=1e-10)


@pytest.mark.parametrize("case", ["A2", "A3", "A4"])
def test_seed_form_with_h2_equals_compact_form(case):
    xi1, xi2 = _seed(case)
    c = np.linspace(0.01, 3.0, 2001)
    z = xi1 * c
    h0, h1, h2 = struve_safe(0, z), struve_safe(1, z), struve_safe(2, z)
    seed = (2 / (3 * math.pi)) * xi1**2 * xi2 * c**3 + xi2 * c * h1 - xi1 * xi2 * c**2 * h2
    compact = xi2 * c * (xi1 * c * h0 - h1)
    # Struve recurrence H0 + H2 = (2/z) H1 + 2z/(3 pi): exact algebra, but the seed form cancels
    # terms of size (2/(3 pi)) xi1^2 |xi2| C^3 and scipy's H_n satisfy the recurrence only to ~4e-13
    # of 2z/(3 pi) (measured): 1e-11 relative to that size.
    scale = (2 / (3 * math.pi)) * xi1**2 * abs(xi2) * c**3 + abs(xi2) * c
    assert np.all(np.abs(seed - compact) <= 1e-11 * scale + 1e-15)
    np.testing.assert_allclose(guduru_hertz_force(c, xi1, xi2), c**3 + compact, rtol=0, atol=1e-12)


@pytest.mark.parametrize("case", ["A2", "A3", "A4"])
def test_derivatives_match_finite_differences(case):
    xi1, xi2 = _seed(case)
    c = np.linspace(0.1, 2.5, 97)
    h = 1e-6
    fd_d = (guduru_delta(c + h, xi1, xi2) - guduru_delta(c - h, xi1, xi2)) / (2 * h)
    fd_f = (guduru_force(c + h, xi1, xi2) - guduru_force(c - h, xi1, xi2)) / (2 * h)
    # Central differences: truncation h^2 |f'''|/6 (|f'''| <~ xi1^3 |xi2| C ~ 1e5 for A4 -> 2e-8)
    # plus rounding 1e-16/h ~ 1e-10; scaled by the derivative's size, 1e-6 relative is safe.
    np.testing.assert_allclose(guduru_ddelta_dc(c, xi1, xi2), fd_d, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(guduru_dforce_dc(c, xi1, xi2), fd_f, rtol=1e-6, atol=1e-6)


def test_small_contact_is_hertz_with_ripple_curvature():
    # For C -> 0 the gap is G ~ (1 + 4 xi1^2 xi2 / (3 pi)) C^2 / 2 (the ripple's curvature at the
    # centre adds to the sphere's), so F_H ~ C^3 (1 + 4 xi1^2 xi2 / (3 pi)); for case A2 the centre
    # is nearly flat (factor 1 + beta = 0.013). The next term is O((xi1 C)^2) relative: C = 1e-3 gives
    # ~1e-5 of the leading term.
    xi1, xi2 = _seed("A2")
    c = 1e-3
    ratio = float(guduru_hertz_force(c, xi1, xi2)) / c**3
    assert ratio == pytest.approx(1 + 4 * xi1**2 * xi2 / (3 * math.pi), abs=1e-4)
    # the same in the seed's a's (xi1^2 xi2 = 3 pi^3 a1 / a2): 1 + 4 pi^2 a1 / a2, a1 = -0.005,
    # a2 = 0.2 for A2
    assert ratio == pytest.approx(1 + 4 * math.pi**2 * (-0.005) / 0.2, abs=1e-4)


@pytest.mark.parametrize("case", ["A2", "A3", "A4"])
def test_guduru_load_control_pull_off_seed_cases(case):
    # The minimum of (A2) against the other route to F(C), Sneddon's punch integrals by
    # quadrature (_sneddon above, agreeing with the Struve form to 1e-10): a bounded minimization
    # of the quadrature F within a ripple period of the module's minimum finds the same value
    # (1e-9: quad's 1e-13 and a flat minimum located to 1e-10 in C) at the same C (1e-5: a flat
    # minimum fixes C only to about the square root of the value's precision over F'').
    xi1, xi2 = _seed(case)
    p = load_control_pull_off(xi1, xi2, c_max=5.0)

    def f_quad(c):
        return _sneddon(c, xi1, xi2)[1]

    half = math.pi / xi1
    res = optimize.minimize_scalar(
        f_quad, bounds=(max(p.c - half, 1e-3), p.c + half), method="bounded",
        options={"xatol": 1e-10},
    )  # fmt: skip
    assert -res.fun == pytest.approx(p.force, abs=1e-9)
    assert res.x == pytest.approx(p.c, abs=1e-5)
    # ... and it is the global minimum over (0, 5]: no sample of the quadrature route, 16 per
    # ripple period (the fold spacing), lies below it.
    n = int(16 * 5.0 / (2 * half)) + 200
    assert min(f_quad(c) for c in np.linspace(0.01, 5.0, n)) >= -p.force - 1e-12
    assert guduru_pull_off_load_control(*_seed(case)) == p.force
    if case == "A2":
        assert p.force == pytest.approx(0.662, abs=5e-4)  # docs/solver.md's "Guduru's 0.662"


@pytest.mark.parametrize(("case", "f_c"), [("A2", 0.6618), ("A3", 0.5706)])
def test_seed_cases_published_pull_off(case, f_c):
    # The seed's published Guduru pull-off, printed to 4 decimals (half a unit: 5e-5); for these
    # full-contact cases the displacement-controlled cycle detaches from the same minimum of (A2).
    xi1, xi2 = _seed(case)
    assert guduru_pull_off_load_control(xi1, xi2) == pytest.approx(f_c, abs=5e-5)
    cy = analytic_cycle(xi1, xi2, delta_max=1.0)
    assert cy.pull_off_force == pytest.approx(f_c, abs=5e-5)
    assert cy.validity.valid and cy.dissipated_energy > 0


def test_guduru_pull_off_enhances_adhesion_for_valid_cases():
    # The seed: ripples of case A2 and A3 raise the pull-off above the smooth 0.5.
    assert guduru_pull_off_load_control(*_seed("A2")) > 0.5
    assert guduru_pull_off_load_control(*_seed("A3")) > 0.5


# --- energy release rate (A3) -------------------------------------------------------------------


@pytest.mark.parametrize("case", ["JKR", "A2", "A3", "A4"])
def test_gamma_is_one_on_the_equilibrium_curve(case):
    xi1, xi2 = (0.0, 0.0) if case == "JKR" else _seed(case)
    c = np.linspace(0.05, 3.0, 301)
    g = energy_release_rate(c, guduru_force(c, xi1, xi2), xi1, xi2)
    # (F_H - F)^2 / (2 C^3) with F_H - F = sqrt(2 C^3) exactly: rounding of O(10) terms only.
    np.testing.assert_allclose(g, 1.0, rtol=0, atol=1e-12)


def test_gamma_seed_form_with_h2():
    xi1, xi2 = _seed("A3")
    c = np.linspace(0.1, 2.0, 51)
    f = guduru_force(c, xi1, xi2) - 0.05
    z = xi1 * c
    # (A3) literally as printed in the seed, with H1 and H2.
    num = (
        c**3
        + (2 / (3 * math.pi)) * xi1**2 * xi2 * c**3
        + xi2 * c * struve_safe(1, z)
        - xi1 * xi2 * c**2 * struve_safe(2, z)
        - f
    )
    # Same quantity through the H2 recurrence, which scipy's H_n satisfy to ~4e-13 of 2z/(3 pi);
    # the numerator cancels terms ~10x its size: 1e-10 relative.
    np.testing.assert_allclose(energy_release_rate(c, f, xi1, xi2), num**2 / (2 * c**3), rtol=1e-10)


@pytest.mark.parametrize("case", ["JKR", "A2", "A3"])
def test_gamma_off_the_curve_says_which_way(case):
    # At fixed C, G = (f_H - f)^2 / (8 pi E* c^3): pulling harder (F below the equilibrium load,
    # still below F_H) raises f_H - f, so Gamma > 1 and the edge crack advances (the contact
    # shrinks); a load between equilibrium and F_H gives Gamma < 1 (the contact grows).
    xi1, xi2 = (0.0, 0.0) if case == "JKR" else _seed(case)
    c = np.linspace(0.2, 2.5, 47)
    f_eq = guduru_force(c, xi1, xi2)
    f_h = guduru_hertz_force(c, xi1, xi2)
    d = 0.1 * (f_h - f_eq)  # stays inside (f_eq, f_h) upwards
    assert np.all(energy_release_rate(c, f_eq - d, xi1, xi2) > 1.0)
    assert np.all(energy_release_rate(c, f_eq + d, xi1, xi2) < 1.0)
    # Exact values for that offset: (1 +/- 0.1)^2, algebra only.
    np.testing.assert_allclose(energy_release_rate(c, f_eq - d, xi1, xi2), 1.21, rtol=1e-11)
    np.testing.assert_allclose(energy_release_rate(c, f_eq + d, xi1, xi2), 0.81, rtol=1e-11)


# --- Kesari's envelope (A5, A6) -----------------------------------------------------------------


@pytest.mark.parametrize("xi2", [0.1, -0.1, 0.4])
def test_envelope_bounds_the_curve_for_large_xi1_c(xi2):
    xi1 = 50.0
    c = np.linspace(1.0, 3.0, 40001)  # ~2500 points per ripple period
    z_min = xi1 * c[0]
    d = guduru_delta(c, xi1, xi2)
    f = guduru_force(c, xi1, xi2)
    env = kesari_envelope(c, xi1, xi2, datum="centre")
    mid_d = 0.5 * (env.delta_upper + env.delta_lower)
    amp_d = 0.5 * (env.delta_upper - env.delta_lower)
    mid_f = 0.5 * (env.force_upper + env.force_lower)
    amp_f = 0.5 * (env.force_upper - env.force_lower)
    # Asymptotic error relative to the amplitude: the Bessel moduli differ from sqrt(2/(pi z)) by
    # O(1/z^2) (M0 < sqrt(2/(pi z)), M1^2 ~ (2/(pi z))(1 + 3/(8 z^2))), the Y1 term adds O(1/z^2)
    # in quadrature and H - Y beyond its first term is O(z^-2.5) relative. 1/z_min^2 = 4e-4.
    tol = 1.0 / z_min**2
    assert np.max(np.abs(d - mid_d) / amp_d) <= 1.0 + tol
    assert np.max(np.abs(f - mid_f) / amp_f) <= 1.0 + tol
    # and the bound is tight: the oscillation reaches it (grid resolves each crest to 1e-6).
    assert np.max(np.abs(d - mid_d) / amp_d) >= 1.0 - tol
    assert np.max(np.abs(f - mid_f) / amp_f) >= 1.0 - tol


def test_envelope_amplitude_from_bessel_modulus():
    # With H0 = Y0 + 2/(pi z) + O(z^-3), the oscillating part of (A1) is (2/3) xi1 xi2 C Y0(z), whose
    # amplitude is (2/3) xi1 |xi2| C M0(z), M0 = sqrt(J0^2 + Y0^2) = sqrt(2/(pi z))(1 - 1/(16 z^2) +
    # ...) (DLMF 10.18.17). That is (A5)'s amplitude to 1/(16 z^2): at z >= 50, 1.1 x that bounds it.
    xi1, xi2 = 50.0, -0.2
    c = np.linspace(1.0, 3.0, 101)
    z = xi1 * c
    m0 = np.hypot(special.j0(z), special.y0(z))
    env = kesari_envelope(c, xi1, xi2)
    amp_a5 = 0.5 * (env.delta_upper - env.delta_lower)
    amp_exact = (2.0 / 3.0) * xi1 * abs(xi2) * c * m0
    assert np.all(np.abs(amp_exact / amp_a5 - 1.0) <= 1.1 / (16.0 * z**2))


def test_envelope_as_printed_is_about_the_mean_plane():
    # (A5) as printed omits the constant 4 xi2 / (3 pi) = A R / c_r^2 that the 2/(pi z) part of H0
    # leaves in (A1): the printed envelope is centred on the ripple's mean plane.
    xi1, xi2 = 50.0, 0.3
    c = np.linspace(1.0, 3.0, 40001)
    d = guduru_delta(c, xi1, xi2)
    mean = kesari_envelope(c, xi1, xi2, datum="mean")
    centre = kesari_envelope(c, xi1, xi2, datum="centre")
    shift = 4 * xi2 / (3 * math.pi)
    np.testing.assert_allclose(centre.delta_lower - mean.delta_lower, shift, rtol=1e-12)
    np.testing.assert_array_equal(centre.force_lower, mean.force_lower)  # no shift in F
    # The offset is ~11 % of the amplitude here, so the printed form is visibly exceeded ...
    amp = 0.5 * (mean.delta_upper - mean.delta_lower)
    excess = np.max(np.abs(d - 0.5 * (mean.delta_upper + mean.delta_lower)) / amp)
    assert excess > 1.05
    # ... while the ripple part of (A1) averages to the shift (30 periods: residual ~ amp/30).
    avg = np.mean(d - jkr_delta(c))
    assert avg == pytest.approx(shift, abs=float(amp.mean()) / 30)


def test_envelope_load_minimum_matches_its_closed_form():
    # (A6)'s lower branch F = x^2 - (sqrt 2 + b) x with x = C^(3/2), b = (2/pi)^(1/2) |xi2| xi1^(1/2):
    # its minimum is -(sqrt 2 + b)^2 / 4; for A3 that is 0.575 (by hand, 3 digits).
    xi1, xi2 = _seed("A3")
    c = np.linspace(0.2, 2.0, 200001)
    f_min = -np.min(kesari_envelope(c, xi1, xi2).force_lower)
    b = math.sqrt(2 / math.pi) * abs(xi2) * math.sqrt(xi1)
    assert f_min == pytest.approx((math.sqrt(2) + b) ** 2 / 4, rel=1e-8)  # grid-min, flat minimum
    assert f_min == pytest.approx(0.575, abs=5e-4)


def test_envelope_rejects_unknown_datum():
    with pytest.raises(ValueError, match="datum"):
        kesari_envelope(1.0, 10.0, 0.1, datum="crest")


# --- validity -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("case", "valid", "mono", "jump"),
    [("A2", True, True, True), ("A3", True, False, True), ("A4", False, False, False)],
)
def test_validity_of_seed_cases(case, valid, mono, jump):
    v = guduru_validity(*_seed(case))
    # The seed's classification of its three cases.
    assert (v.valid, v.monotonicity.holds, v.jump_to_contact.holds) == (valid, mono, jump)
    assert set(v.to_dict()) == {"valid", "reason", "monotonicity", "jump_to_contact"}


def test_validity_of_smooth_sphere():
    assert guduru_validity(0.0, 0.0).valid  # no ripple: JKR applies


# --- displacement-controlled cycle --------------------------------------------------------------


def _jkr_loop_exact():
    # -int F dDelta along the JKR curve from C_detach to C_jump_in; with F = C^3 - sqrt2 C^1.5 and
    # Delta' = 2C - (sqrt2/3) C^-0.5 the antiderivative is (2/5)C^5 - (2 sqrt2/3) C^3.5 + C^2/3.
    def prim(c):
        return 0.4 * c**5 - (2 * math.sqrt(2) / 3) * c**3.5 + c**2 / 3

    return -(prim(C_JUMP_IN) - prim(C_DETACH))


def test_jkr_cycle_closed_forms():
    cy = analytic_cycle(0.0, 0.0, delta_max=1.0)
    jin, jout = cy.jumps
    # Roots by brentq to 1e-14 of smooth functions: tight tolerances.
    assert (jin.direction, jin.delta, jin.c_before) == ("approach", 0.0, 0.0)
    assert jin.c_after == pytest.approx(C_JUMP_IN, abs=1e-12)
    assert jin.force_after == pytest.approx(-4.0 / 9.0, abs=1e-12)
    assert jout.direction == "retraction" and jout.c_after == 0.0 and jout.force_after == 0.0
    assert jout.c_before == pytest.approx(C_DETACH, abs=1e-10)
    assert jout.force_before == pytest.approx(-5.0 / 18.0, abs=1e-12)
    assert cy.detach_delta == pytest.approx(float(jkr_delta(C_DETACH)), abs=1e-12)  # flat at fold
    assert cy.detach_delta == pytest.approx(-0.4368, abs=5e-5)  # (A4) by hand, 4 decimals
    # Most tensile force on the retraction path: -1/2 at C = 2^(-1/3) (on the stable branch).
    assert cy.pull_off_force == pytest.approx(0.5, abs=1e-13)
    assert cy.pull_off_c == pytest.approx(C_PULL_LOAD, abs=1e-10)
    assert cy.n_jumps == 2
    # Gauss-Legendre on smooth panels: the loop is exact to rounding against the antiderivative.
    assert cy.dissipated_energy == pytest.approx(_jkr_loop_exact(), abs=1e-12)
    assert cy.dissipated_energy == pytest.approx(
        0.20431, abs=5e-6
    )  # _jkr_loop_exact by hand, 5 decimals


@pytest.mark.parametrize("delta_max", [0.05, 0.5, 2.0, 5.0])
def test_jkr_loop_does_not_depend_on_delta_max(delta_max):
    # Approach and retraction share the branch for Delta > 0: the loop is the Delta < 0 part only.
    cy = analytic_cycle(0.0, 0.0, delta_max=delta_max)
    assert cy.dissipated_energy == pytest.approx(_jkr_loop_exact(), abs=1e-12)
    assert cy.approach.delta[-1] == pytest.approx(delta_max, abs=1e-12)  # brentq end point


def _loop_trapezoid(cy):
    d = np.concatenate([cy.approach.delta, cy.retraction.delta])
    f = np.concatenate([cy.approach.force, cy.retraction.force])
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(d)))


@pytest.mark.parametrize("case", ["JKR", "A2", "A3", "A4"])
def test_cycle_paths_are_consistent(case):
    xi1, xi2 = (0.0, 0.0) if case == "JKR" else _seed(case)
    cy = analytic_cycle(xi1, xi2, delta_max=1.0)
    a, r = cy.approach, cy.retraction
    # Displacement control: Delta never reverses within a direction (jumps keep Delta).
    assert np.all(np.diff(a.delta) >= -1e-12) and np.all(np.diff(r.delta) <= 1e-12)
    # Every contact state visited is stable, dDelta/dC >= 0 (zero only at folds; 1e-8 absorbs
    # brentq's 1e-14 in C times |Delta''| <~ 1e5).
    for p in (a, r):
        cc = p.c[p.c > 0]
        assert np.all(guduru_ddelta_dc(cc, xi1, xi2) >= -1e-8)
    # Each jump keeps Delta and lands on the first crossing in its direction.
    for j in cy.jumps:
        for cj in (j.c_before, j.c_after):
            if cj > 0:
                assert float(guduru_delta(cj, xi1, xi2)) == pytest.approx(j.delta, abs=1e-10)
        lo, hi = sorted((j.c_before, j.c_after))
        inside = np.linspace(lo, hi, 2003)[1:-1]
        dd = guduru_delta(inside, xi1, xi2) - j.delta
        if j.direction == "approach":
            assert j.c_after > j.c_before and np.all(dd < 1e-10)  # contact kept growing
        else:
            assert j.c_after < j.c_before and np.all(dd > -1e-10)  # contact kept shrinking
    # Loop area by the trapezoid rule on the recorded path: O(h^2) with h <= 0.01, and the jump
    # segments are exact (fixed Delta); 1e-3 relative covers the coarsest (JKR/A2) grids.
    assert _loop_trapezoid(cy) == pytest.approx(cy.dissipated_energy, rel=1e-3)
    assert cy.dissipated_energy > 0  # a quasi-static cycle can only dissipate


def _brute_cycle(xi1, xi2, delta_max, c_max, h, jump_c, step=1e-4):
    """Independent quasi-static simulation: Delta stepped by `step`; at each Delta the contact
    radius (on a grid of spacing h) grows while Delta > Delta_eq(C) and shrinks while
    Delta < Delta_eq(C) (Gamma < 1 resp. > 1); shrinking past the first node is detachment."""
    c = np.arange(h, c_max, h)
    d = guduru_delta(c, xi1, xi2)
    f = guduru_force(c, xi1, xi2)
    k = None
    lo = -3.0
    sched = np.concatenate(
        [np.arange(lo, delta_max, step), [delta_max], np.arange(delta_max, lo, -step)]
    )
    n_up = int(np.searchsorted(sched[: len(sched) // 2 + 2], delta_max)) + 1
    forces, ks = [], []
    for D in sched:
        if k is None and D >= 0.0:
            k = 0  # zero-range adhesion: contact forms when the surfaces touch
        if k is not None:
            while k + 1 < len(c) and d[k] < D:
                k += 1
            while k is not None and d[k] > D:
                k = k - 1 if k > 0 else None
        forces.append(0.0 if k is None else f[k])
        ks.append(-1 if k is None else k)
    forces, ks = np.array(forces), np.array(ks)
    w = float(np.sum(0.5 * (forces[1:] + forces[:-1]) * np.diff(sched)))
    # A jump moves C by a sizeable part of a ripple period in one step; along a stable branch,
    # even next to a fold, one step moves C by ~sqrt(2 step / |Delta''|) <~ 1e-2. `jump_c`
    # (a tenth of a period) separates the two.
    cs = np.where(ks >= 0, c[np.maximum(ks, 0)], 0.0)
    n_jumps = int(np.sum(np.abs(np.diff(cs)) > jump_c))
    return -forces[n_up:].min(), w, n_jumps


@pytest.mark.parametrize("case", ["JKR", "A2", "A3", "A4"])
def test_cycle_matches_brute_force_simulation(case):
    xi1, xi2 = (0.0, 0.0) if case == "JKR" else _seed(case)
    cy = analytic_cycle(xi1, xi2, delta_max=1.0)
    period = math.inf if xi1 == 0 else 2 * math.pi / xi1
    h = min(2e-3, period / 500)
    jump_c = min(0.1, 0.1 * period)
    _, w1, n1 = _brute_cycle(xi1, xi2, 1.0, cy.c_max, h, jump_c)
    f2, w2, n2 = _brute_cycle(xi1, xi2, 1.0, cy.c_max, h / 2, jump_c)
    # The grid state lags by up to one node in opposite directions on approach and retraction, an
    # O(h) error in the loop: Richardson (2 W(h/2) - W(h)) leaves O(h^2) ~ 1e-5 relative, plus the
    # Delta step's O(step) ~ 1e-4 in jumps; 1e-3 relative.
    assert 2 * w2 - w1 == pytest.approx(cy.dissipated_energy, rel=1e-3)
    # Pull-off: the brute state sits within a node of the flat force minimum: O(h^2 F'') ~ 1e-5.
    assert f2 == pytest.approx(cy.pull_off_force, abs=1e-4)
    assert n1 == n2 == cy.n_jumps  # same sequence of instabilities


def _brute_outermost_pull_off(xi1, xi2, delta_max, c_max, h, step=1e-4):
    """Independent: the outermost grid node where the contact neither grows nor shrinks at
    delta_max (Delta_eq(C_k) <= delta_max < Delta_eq(C_k+1)), then Delta stepped down by
    ``step`` with _brute_cycle's shrinking rule; ``-min F`` on the way."""
    c = np.arange(h, c_max, h)
    d = guduru_delta(c, xi1, xi2)
    f = guduru_force(c, xi1, xi2)
    k = int(np.nonzero((d[:-1] <= delta_max) & (d[1:] > delta_max))[0][-1])
    f_min = f[k]
    for D in np.arange(delta_max, -3.0, -step):
        while k is not None and d[k] > D:
            k = k - 1 if k > 0 else None
        if k is None:
            break
        f_min = min(f_min, f[k])
    return -min(f_min, 0.0)


@pytest.mark.parametrize("xi1, xi2", [(22.78, 0.386), (13.73, 0.392), (5.0, 0.2)])
def test_outermost_branch_pull_off_matches_brute_force(xi1, xi2):
    """``pull_off_outermost`` (the retraction from the largest stable contact at delta_max, the
    branch mix's other end in the surrogate's prior) against an independent grid simulation
    (abs 1e-4: a node of the flat minimum, as the pull-off above); at (22.78, 0.386) the curve has
    four stable states at delta_max = 1 and the outermost's pull-off is far above Guduru's (2.07
    against 1.54, s 1.42 against 1.12); at (5, 0.2) one, and the two are the same number."""
    cy = analytic_cycle(xi1, xi2, delta_max=1.0, outermost=True)
    h = min(2e-3, 2 * math.pi / xi1 / 500)
    want = _brute_outermost_pull_off(xi1, xi2, 1.0, cy.c_max, h)
    assert cy.pull_off_outermost == pytest.approx(want, abs=1e-4)
    if xi1 == 5.0:
        assert cy.pull_off_outermost == cy.pull_off_force
    else:
        assert cy.pull_off_outermost > cy.pull_off_force + 0.1
    smooth = analytic_cycle(0.0, 0.0, 1.0, outermost=True)
    assert smooth.pull_off_outermost == smooth.pull_off_force  # JKR: one stable state
    assert math.isnan(analytic_cycle(xi1, xi2, 1.0).pull_off_outermost)  # only when asked


def test_ripple_cycle_pull_off_equals_load_control_for_valid_cases():
    # For A2 and A3 the displacement-controlled path passes the global force
    # minimum on a stable branch, so both protocols give the same F_c (same brentq root: 1e-10).
    for case in ("A2", "A3"):
        xi1, xi2 = _seed(case)
        cy = analytic_cycle(xi1, xi2, delta_max=1.0)
        assert cy.pull_off_force == pytest.approx(load_control_pull_off(xi1, xi2).force, abs=1e-10)


def test_cycle_is_grid_independent():
    xi1, xi2 = _seed("A3")
    coarse = analytic_cycle(xi1, xi2, points_per_period=32)
    fine = analytic_cycle(xi1, xi2, points_per_period=256)
    # The grid only brackets folds and crossings (refined by brentq) and the loop integral is
    # Gauss-Legendre on fixed panels: results agree to rounding of the roots.
    assert coarse.n_jumps == fine.n_jumps
    assert coarse.pull_off_force == pytest.approx(fine.pull_off_force, abs=1e-12)
    assert coarse.dissipated_energy == pytest.approx(fine.dissipated_energy, abs=1e-11)


def test_valid_scenes_dissipate():
    # Quasi-static jumps only go downhill in energy, so W_d >= 0 wherever Guduru's full-contact
    # picture holds (a sweep of ~90 scenes; invalid deep troughs can violate it, see the docstring).
    n_valid = 0
    for xi1 in np.geomspace(0.3, 200.0, 8):
        for xi2 in np.linspace(-2.0, 2.0, 11):
            if not guduru_validity(xi1, xi2).valid:
                continue
            n_valid += 1
            cy = analytic_cycle(xi1, xi2, delta_max=1.0)
            assert cy.dissipated_energy >= -1e-12, (xi1, xi2)  # rounding of cancelling integrals
            assert cy.pull_off_force >= 0.0
    assert n_valid > 20  # the sweep really covers valid scenes


def test_cycle_summary_is_json_ready():
    import json

    cy = analytic_cycle(*_seed("A4"))
    d = cy.to_dict()
    json.dumps(d, allow_nan=False)  # strict JSON: no NaN / inf anywhere
    assert d["valid"] is False and d["n_jumps"] == len(d["jumps"])


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"xi1": -1.0, "xi2": 0.0}, r"xi1 = -1 .*\[0, 200\]"),
        ({"xi1": 5.0, "xi2": math.nan}, r"xi2 .*not finite"),
        ({"xi1": 0.0, "xi2": 0.2}, r"xi1 = 0"),
        ({"xi1": 5.0, "xi2": 0.1, "delta_max": 0.0}, r"delta_max = 0 .*\(0, 5\]"),
        ({"xi1": 5.0, "xi2": 0.1, "c_max": 0.5}, r"c_max = 0.5 is too small"),
        ({"xi1": 5.0, "xi2": 0.1, "points_per_period": 4}, r"points_per_period = 4"),
    ],
)
def test_cycle_validation(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        analytic_cycle(**kwargs)


def test_pull_off_at_depths_is_the_cycle_at_each_depth():
    """One walk of the approach for many depths gives each depth's analytic_cycle pull-off (the
    same branches and retractions; the two curves' grids differ with c_max, their folds and
    minima are refined by brentq to 1e-14: 1e-12 relative), on random ripples of both signs."""
    from solver.reference.cycle import pull_off_at_depths

    rng = np.random.default_rng(25)
    depths = np.array([0.3, 0.9, 1.0, 1.1, 1.25, 1.6, 2.5, 3.0])
    for _ in range(12):
        xi1 = float(np.exp(rng.uniform(np.log(2.0), np.log(30.0))))
        xi2 = float(rng.uniform(-0.3, 0.4))
        got = pull_off_at_depths(xi1, xi2, depths)
        want = np.array([analytic_cycle(xi1, xi2, d).pull_off_force for d in depths])
        np.testing.assert_allclose(got, want, rtol=1e-12, err_msg=f"{xi1}, {xi2}")
    with pytest.raises(ValueError, match="delta_max"):
        pull_off_at_depths(5.0, 0.1, [1.0, 6.0])
