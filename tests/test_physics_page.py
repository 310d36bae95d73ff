"""docs/physics.md's numbers, recomputed without the package's formulas.

Each value is derived here from its definition (SciPy quadrature, root finding, elliptic and Struve
functions, or a scene built from arbitrary physical R, E*, w, eps, A, lambda), then compared with
the number the page prints (to the digits printed) and, where the code holds the constant, with
``solver.units`` / ``solver.params``.  No units beyond the page's own; ~1 s.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, optimize, special

from solver import units
from solver.params import ALPHA_J_CRIT, BETA_STAR, Scene

PAGE = (Path(__file__).resolve().parents[1] / "docs" / "physics.md").read_text()
PI = math.pi
S3 = math.sqrt(3.0)

#: Arbitrary physical inputs (any consistent units): sphere radius, modulus, work of adhesion, LJ
#: spacing, ripple wavelength and amplitude.
R, E, W, EPS, LAM, AMP = 1.7, 2.3, 0.37, 0.011, 0.05, 0.002
MU = (R * W**2 / (E**2 * EPS**3)) ** (1 / 3)
C_R = (9 * PI * R**2 * W / (4 * E)) ** (1 / 3)

SEED = {
    "A2": (-0.005, 0.2, 0.005, 1.0),
    "A3": (0.004, 0.02, 0.03, 2.2),
    "A4": (0.08, 0.007, 0.025, 1.6),
}


def printed(value: float, text: str) -> None:
    """``text`` appears on the page and ``value`` rounds to it (to the digits it shows)."""
    assert text in PAGE, f"{text!r} not on docs/physics.md"
    mant = re.fullmatch(r"-?\d+(?:\.(\d*))?(?:e(-?\d+))?", text)
    assert mant, text
    decimals = len(mant.group(1) or "")
    exp = int(mant.group(2) or 0)
    tol = 0.5 * 10.0 ** (exp - decimals) * (1 + 1e-9) + 1e-12
    assert abs(value - float(text)) <= tol, f"{value!r} does not round to {text}"


def struve(n: int, z: float) -> float:
    """Struve H_n, with the integral form where SciPy returns NaN (near zeros of H0)."""
    v = float(special.struve(n, z))
    if math.isnan(v) and n == 0:
        v = 2 / PI * integrate.quad(lambda t: math.sin(z * t) / math.sqrt(1 - t * t), 0, 1)[0]
    return v


def guduru_force(c: float, xi1: float, xi2: float) -> float:
    """(A2) as the page's compact form F_H - sqrt(2 C^3)."""
    z = xi1 * c
    return c**3 + xi2 * c * (z * struve(0, z) - struve(1, z)) - math.sqrt(2 * c**3)


def xis(a1, a2, a3):
    return PI * (9 * a3 / a2**2) ** (1 / 3), PI * a1 * (a2 / (3 * a3**2)) ** (1 / 3)


# --- §1.1 ------------------------------------------------------------------------------------------


def test_lj_law():
    work = integrate.quad(lambda h: h**-3 - h**-9, 1, np.inf)[0]
    assert work == pytest.approx(3 / 8, rel=1e-12)
    assert -1 / 2 + 1 / 8 == -3 / 8  # Psi(1)
    h_peak = optimize.minimize_scalar(lambda h: -(h**-3 - h**-9), bounds=(1, 2), method="bounded")
    printed(h_peak.x, "1.2009")
    printed(-h_peak.fun, "0.38490")
    printed(8 / 3 * -h_peak.fun, "1.02640")  # sigma_th in w / eps
    sigma_th = 16 * W / (9 * S3 * EPS)
    lam_md = 2 * sigma_th * (R / (PI * W * (4 * E / 3) ** 2)) ** (1 / 3)
    printed(lam_md / MU, "1.15701")


# --- §1.2 ------------------------------------------------------------------------------------------


def test_gap_equation_units():
    p0, length = 8 * W / (3 * EPS), math.sqrt(R * EPS)
    assert p0 * length / (PI * E * EPS) == pytest.approx(8 / (3 * PI) * MU**1.5, rel=1e-12)
    printed(8 / (3 * PI), "0.84883")
    printed(16 / (9 * S3 * PI), "0.32671")
    # c_r, Delta per D and the load factor from the physical lengths
    printed(C_R / math.sqrt(R * EPS * MU), "1.919158")
    assert C_R / math.sqrt(R * EPS * MU) == pytest.approx(units.CR_FACTOR, rel=1e-12)
    printed(EPS * R / C_R**2 * MU, "0.271505")
    assert EPS * R / C_R**2 * MU == pytest.approx(units.DELTA_PER_D, rel=1e-12)
    # f = -(8 w R / 3) iint P dX dY in units of 3 pi R w
    force_per_p = -(8 * W * R / 3) / (3 * PI * R * W)
    printed(force_per_p, "-0.282942")
    assert force_per_p == pytest.approx(units.FORCE_PER_P, rel=1e-12)
    # the rigid sphere at D = 0: the DMT pull-off
    f_rigid = (
        -(16 / 9)
        * integrate.quad(lambda r: ((1 + r * r / 2) ** -3 - (1 + r * r / 2) ** -9) * r, 0, np.inf)[
            0
        ]
    )
    assert f_rigid == pytest.approx(-2 / 3, rel=1e-10)
    # the seed's A2 snapshots: D = -2, -1, 1, 2 at mu = 1
    for d, text in ((-2, "-0.54"), (-1, "-0.27"), (1, "0.27"), (2, "0.54")):
        printed(units.DELTA_PER_D * d, text)


# --- §1.3, §1.4 kernels ------------------------------------------------------------------------------


def _phi(x, y):
    return (x * math.asinh(y / abs(x)) if x else 0.0) + (y * math.asinh(x / abs(y)) if y else 0.0)


def _rect(x, y, a, b):
    return _phi(x + a, y + b) - _phi(x + a, y - b) - _phi(x - a, y + b) + _phi(x - a, y - b)


def test_love_rectangle():
    direct = integrate.dblquad(
        lambda yy, xx: 1 / math.hypot(1.3 - xx, 0.4 - yy), -0.5, 0.5, -0.3, 0.3
    )[0]
    assert _rect(1.3, 0.4, 0.5, 0.3) == pytest.approx(direct, rel=1e-10)
    printed(_rect(0, 0, 1.0, 1.0) / 1.0, "7.0510")  # 8 a asinh(1) at a = 1


def _disc(r, a):
    r = np.asarray(r, float)
    out = np.full_like(r, 4 * a)
    lo, hi = r < a, r > a
    out[lo] = 4 * a * special.ellipe((r[lo] / a) ** 2)
    q = (a / r[hi]) ** 2
    out[hi] = 4 * r[hi] * (special.ellipe(q) - (1 - q) * special.ellipk(q))
    return out


def test_ring_kernel_and_hertz():
    rho, s = 0.7, 1.3
    ring = integrate.quad(
        lambda t: 1 / math.sqrt(rho**2 + s**2 - 2 * rho * s * math.cos(t)), 0, 2 * PI
    )
    assert ring[0] == pytest.approx(4 * special.ellipk(4 * rho * s / (rho + s) ** 2) / (rho + s))
    for r in (0.3, 1.0, 1.7, 20.0):  # disc potential against the ring kernel integrated over s

        def f(s, r=r):
            return s * 4 * special.ellipk(4 * r * s / (r + s) ** 2) / (r + s)

        direct = integrate.quad(f, 0, 1.0, points=[r] if r < 1 else None, limit=200)[0]
        assert _disc([r], 1.0)[0] == pytest.approx(direct, rel=1e-10)
    a, h = 2.0, 0.01
    b = np.arange(0, a + h / 2, h)
    mid = 0.5 * (b[1:] + b[:-1])
    pressure = np.sqrt(1 - mid**2 / a**2)
    u = sum(
        pressure[j] * (_disc(mid, b[j + 1]) - (_disc(mid, b[j]) if j else 0))
        for j in range(mid.size)
    )
    exact = PI**2 / (4 * a) * (2 * a * a - mid**2)
    printed(np.max(np.abs(u - exact)) / exact.max(), "1.1e-4")
    printed(np.max(np.abs(u - exact) / exact), "2.2e-4")


# --- §1.5, §1.6 energy ---------------------------------------------------------------------------------


def test_energy_balance_on_a_rigid_sphere():
    def psi(h):
        return -1 / (2 * h * h) + 1 / (8 * h**8)

    def energy(d):  # (8 w / 3) R eps; area in R eps
        return (
            2 * PI * integrate.quad(lambda r: psi(1 - d + r * r / 2) * r, 0, np.inf, limit=200)[0]
        )

    def force(d):
        def p(r):
            return ((1 - d + r * r / 2) ** -3 - (1 - d + r * r / 2) ** -9) * r

        return -(16 / 9) * integrate.quad(p, 0, np.inf, limit=200)[0]

    for d in (-1.0, -0.3):
        step = 1e-4
        slope = (energy(d + step) - energy(d - step)) / (2 * step)
        assert slope == pytest.approx(units.ENERGY_PER_FD * force(d), rel=1e-6)
    assert units.ENERGY_PER_FD == pytest.approx(9 * PI / 8, rel=1e-15)


def test_loop_area_unit():
    per = (8 * W / 3 * R * EPS) / (3 * PI * W * C_R**2) * MU
    printed(per, "0.076820")
    assert per == pytest.approx(units.WD_PER_ENERGY, rel=1e-12)
    assert per == pytest.approx(8 / (9 * PI) * units.DELTA_PER_D, rel=1e-12)


# --- §2 Guduru, Kesari, the maps -------------------------------------------------------------------------


def test_guduru_identities():
    z = 3.7
    i0 = integrate.quad(lambda t: math.sin(z * t) / math.sqrt(1 - t * t), 0, 1)[0]
    i2 = integrate.quad(lambda t: t * t * math.sin(z * t) / math.sqrt(1 - t * t), 0, 1)[0]
    assert i0 == pytest.approx(PI / 2 * struve(0, z), rel=1e-9)
    assert i2 == pytest.approx(PI / 2 * (struve(0, z) - struve(1, z) / z), rel=1e-9)
    rec = 2 / z * struve(1, z) + 2 * z / (3 * PI)
    assert struve(0, z) + struve(2, z) == pytest.approx(rec, rel=1e-12)
    c, x1, x2 = 0.8, 3.2, -0.2  # the seed's printed form of (A2) against the compact one
    seed_form = (
        c**3
        - math.sqrt(2 * c**3)
        + 2 / (3 * PI) * x1**2 * x2 * c**3
        + x2 * c * struve(1, x1 * c)
        - x1 * x2 * c**2 * struve(2, x1 * c)
    )
    assert seed_form == pytest.approx(guduru_force(c, x1, x2), rel=1e-12)
    # where SciPy's H0 is NaN the fallback is finite (the page names z = 25.76537)
    assert "25.76537" in PAGE and math.isfinite(struve(0, 25.76537))


def test_kesari_envelope():
    x1, x2 = 60.0, 0.05
    c = np.linspace(1.0, 2.0, 20001)
    half = math.sqrt(2 / PI) * x2 * math.sqrt(x1) * c**1.5
    osc = np.array([guduru_force(ci, x1, x2) for ci in c]) - (c**3 - np.sqrt(2 * c**3))
    assert np.max(np.abs(osc) / half) == pytest.approx(1.0, abs=4e-5)
    # Delta: the 2 / (pi z) part of H0 survives, an offset 4 xi2 / (3 pi)
    assert struve(0, 60.0) - special.y0(60.0) == pytest.approx(2 / (PI * 60.0), rel=1e-3)
    osc_d = np.array([2 / 3 * x1 * x2 * ci * struve(0, x1 * ci) for ci in c])
    half_d = math.sqrt(8 / (9 * PI)) * x2 * math.sqrt(x1) * np.sqrt(c)
    printed(np.max(np.abs(osc_d) / half_d), "1.10")


def test_a_parameters_are_the_physical_ratios():
    a1, a2, a3 = AMP / LAM, LAM / R, 2 * PI * W / (E * LAM)
    x1, x2 = xis(a1, a2, a3)
    assert x1 == pytest.approx(2 * PI / LAM * C_R, rel=1e-12)
    assert x2 == pytest.approx(3 * PI * AMP * R / (4 * C_R**2), rel=1e-12)
    assert x2 == pytest.approx(E * AMP * C_R / (3 * R * W), rel=1e-12)
    assert (9 * a2 * a3) ** (1 / 3) * R / 2 == pytest.approx(C_R, rel=1e-12)
    assert EPS / R == pytest.approx((a2 * a3 / (2 * PI)) ** (2 / 3) / MU, rel=1e-12)
    k_hat, a_hat = 2 * PI / LAM * math.sqrt(R * EPS), AMP / EPS
    printed(a_hat / (MU * x2), "1.563185")
    assert a_hat / (MU * x2) == pytest.approx(units.AHAT_PER_XI2, rel=1e-12)
    assert k_hat == pytest.approx(x1 / (units.CR_FACTOR * math.sqrt(MU)), rel=1e-12)
    printed((2 * PI) ** (2 / 3), "3.405022")


#: §2.4 and §3 tables: case -> printed strings
TABLE = {
    "A2": ("3.26739", "-0.21783", "1.70251", "-0.34050", "3.6905", "-0.09245", "2.94e-3"),
    "A3": ("27.55822", "0.02450", "9.68120", "0.08424", "0.6490", "0.01040", "9.50e-4"),
    "A4": ("52.21701", "0.38989", "21.51004", "0.97515", "0.2921", "0.16547", "5.74e-4"),
}
CONDITIONS = {  # beta, alpha_J, xi1 xi2^2
    "A2": ("-0.9870", "2.540", "0.155"),
    "A3": ("7.8957", "7.776", "0.0165"),
    "A4": ("451.18", "0.355", "7.94"),
}


@pytest.mark.parametrize("case", SEED)
def test_seed_case_table(case):
    a1, a2, a3, mu = SEED[case]
    x1, x2 = xis(a1, a2, a3)
    k_a = (2 * PI) ** (2 / 3) * a3 ** (1 / 3) * a2 ** (-2 / 3) * mu**-0.5
    ah_a = (2 * PI) ** (2 / 3) * a1 * a2 ** (1 / 3) * a3 ** (-2 / 3) * mu
    k_x = x1 / ((9 * PI / 4) ** (1 / 3) * math.sqrt(mu))
    ah_x = 4 / (3 * PI) * (9 * PI / 4) ** (2 / 3) * mu * x2
    assert k_a == pytest.approx(k_x, rel=1e-12) and ah_a == pytest.approx(ah_x, rel=1e-12)
    values = (
        x1,
        x2,
        k_a,
        ah_a,
        2 * PI / k_a,
        4 * x2 / (3 * PI),
        (a2 * a3 / (2 * PI)) ** (2 / 3) / mu,
    )
    for v, text in zip(values, TABLE[case], strict=True):
        printed(v, text)
    sc = Scene.from_a(a1, a2, a3, mu)
    assert (sc.xi1, sc.xi2) == (pytest.approx(x1, rel=1e-12), pytest.approx(x2, rel=1e-12))
    beta = 4 * PI**2 * a1 / a2
    assert beta == pytest.approx(4 * x1**2 * x2 / (3 * PI), rel=1e-12)
    alpha_j = math.sqrt(a3 / (PI**3 * a1**2))
    assert alpha_j == pytest.approx(1 / math.sqrt(x1 * x2 * x2), rel=1e-12)
    for v, text in zip((beta, alpha_j, x1 * x2 * x2), CONDITIONS[case], strict=True):
        printed(v, text)


# --- §3 conditions ----------------------------------------------------------------------------------


def test_monotonicity_and_jump_thresholds():
    x_star = optimize.brentq(lambda x: math.tan(x) - x, 4.4, 4.6, xtol=1e-15)
    printed(x_star, "4.493409")
    printed(-x_star / math.sin(x_star), "4.603339")
    assert -x_star / math.sin(x_star) == pytest.approx(BETA_STAR, rel=1e-12)
    psi = np.linspace(0, PI / 2, 400001)
    peak = np.max(np.sin(psi) ** 1.5 * np.cos(psi) ** 0.5)
    printed(peak, "0.569877")
    assert peak == pytest.approx(ALPHA_J_CRIT, rel=1e-9)
    printed(1 / ALPHA_J_CRIT**2, "3.0792")
    printed(1 / ALPHA_J_CRIT, "1.7548")


#: §4.4: case -> (Guduru F_c, at C, Kesari's envelope value)
GUDURU = {
    "A2": ("0.6618", "0.796", "0.747"),
    "A3": ("0.5706", "0.879", "0.575"),
    "A4": ("3.344", "1.549", "3.353"),
}


@pytest.mark.parametrize("case", SEED)
def test_guduru_pull_off_of_the_seed_cases(case):
    x1, x2 = xis(*SEED[case][:3])
    cs = np.linspace(1e-3, 5, 20001)
    fs = np.array([guduru_force(c, x1, x2) for c in cs])
    i = int(np.argmin(fs))
    best = optimize.minimize_scalar(
        lambda c: guduru_force(c, x1, x2), bounds=(cs[i - 1], cs[i + 1]), method="bounded"
    )
    envelope = 0.5 * (1 + math.sqrt(x1) * abs(x2) / math.sqrt(PI)) ** 2
    b = math.sqrt(2 / PI) * abs(x2) * math.sqrt(x1)
    assert envelope == pytest.approx((math.sqrt(2) + b) ** 2 / 4, rel=1e-12)
    for v, text in zip((-best.fun, best.x, envelope), GUDURU[case], strict=True):
        printed(v, text)


# --- §4.1 JKR, §4.3 Maugis-Dugdale -----------------------------------------------------------------------


def test_jkr_limits_and_loop():
    def force(c):
        return c**3 - math.sqrt(2 * c**3)

    def delta(c):
        return c**2 - 2 / 3 * math.sqrt(2 * c)

    c = optimize.minimize_scalar(
        force, bounds=(0.1, 2), method="bounded", options={"xatol": 1e-12}
    ).x
    printed(c, "0.7937")
    printed(delta(c), "-0.2100")
    assert force(c) == pytest.approx(-0.5, abs=1e-12)
    c = optimize.minimize_scalar(
        delta, bounds=(0.05, 2), method="bounded", options={"xatol": 1e-12}
    ).x
    printed(c, "0.3816")
    printed(delta(c), "-0.4368")
    printed(force(c), "-0.2778")
    c = optimize.brentq(delta, 0.5, 2)
    printed(c, "0.9615")
    assert force(c) == pytest.approx(-4 / 9, rel=1e-12)

    def ddelta(c):
        return 2 * c - math.sqrt(2) / 3 * c**-0.5

    loop = -integrate.quad(lambda c: force(c) * ddelta(c), 18 ** (-1 / 3), (8 / 9) ** (1 / 3))[0]
    printed(loop, "0.20431")
    printed(3 * PI * loop, "1.926")

    def f_rigid(h0):
        return -(16 / 9) * (1 / (2 * h0**2) - 1 / (8 * h0**8))

    best = optimize.minimize_scalar(f_rigid, bounds=(0.8, 2), method="bounded")
    assert best.x == pytest.approx(1.0, abs=1e-5) and best.fun == pytest.approx(-2 / 3, rel=1e-9)


def _maugis_pull_off(lam: float) -> float:
    """Load-control pull-off of Maugis's Dugdale model in pi R w (his A, P, lambda, m)."""

    def m_of(a):
        def g(m):
            t = math.sqrt(m * m - 1)
            return (
                lam * a * a / 2 * (t + (m * m - 2) * math.atan(t))
                + 4 * lam * lam * a / 3 * (t * math.atan(t) - m + 1)
                - 1
            )

        hi = 2.0
        while g(hi) < 0:
            hi *= 2
        return optimize.brentq(g, 1 + 1e-14, hi, xtol=1e-14)

    def load(a):
        m = m_of(a)
        t = math.sqrt(m * m - 1)
        return a**3 - lam * a * a * (t + m * m * math.atan(t))

    grid = np.geomspace(1e-3, 5, 400)
    i = int(np.argmin([load(a) for a in grid]))
    best = optimize.minimize_scalar(
        load, bounds=(grid[max(i - 1, 0)], grid[i + 1]), method="bounded", options={"xatol": 1e-12}
    )
    return -best.fun


MD = {0.1: "1.9506", 0.58: "1.6900", 1.0: "1.6007", 1.157: "1.5823", 3.0: "1.5168", 10.0: "1.5016"}


@pytest.mark.parametrize("lam", MD)
def test_maugis_dugdale_table(lam):
    printed(_maugis_pull_off(lam), MD[lam])


# --- §5.3 ----------------------------------------------------------------------------------------------


def test_cohesive_zone_and_tail():
    sigma_th = 16 * W / (9 * S3 * EPS)
    d = PI / 8 * (2 * E * W) / sigma_th**2  # Dugdale length with K_I^2 = 2 E* w
    printed(d * W / (E * EPS**2), "0.74551")
    assert PI / 4 * 243 / 256 == pytest.approx(d * W / (E * EPS**2), rel=1e-12)
    printed(d / math.sqrt(R * EPS) * MU**1.5, "0.7455")
    assert d / math.sqrt(R * EPS) * MU**1.5 == pytest.approx(units.COHESIVE_ZONE, abs=5e-5)
    printed(d / C_R * MU**2, "0.3885")
    tail = (16 / 9) * integrate.quad(lambda r: 8 * r**-5, 10, np.inf)[0]
    assert tail == pytest.approx(16 / 9 * 2 / 10**4, rel=1e-10)
    printed(tail, "3.6e-4")
