"""The axisymmetric Boussinesq operator and the LJ law, against closed forms."""

import math

import numpy as np
import pytest
from scipy import integrate

from solver.interaction import H_PEAK, PEAK_TRACTION, lj_all, potential, traction, traction_slope
from solver.substrate.axisym import AxisymOperator, disc_integral, radial_mesh


def test_hertz_pressure_gives_parabolic_displacement():
    # Hertz: int sqrt(1 - s^2/a^2) dA'/|x-x'| = (pi^2 / 4a)(2a^2 - r^2) inside the contact.
    a, h = 2.0, 0.01
    op = AxisymOperator.build(radial_mesh(h, 3.0, 6.0), mu=1.0)
    coef = 8.0 / (3.0 * math.pi)
    p = np.sqrt(np.clip(1.0 - (op.rho / a) ** 2, 0.0, None))
    u = op.displacement(p) / coef
    inside = op.rho < 0.95 * a
    exact = math.pi**2 / (4 * a) * (2 * a**2 - op.rho[inside] ** 2)
    # Piecewise-constant pressure at h = 0.01: docs/physics.md §1.4 reports 1.1e-4; the square-root edge of
    # the Hertz pressure is the leading error, so allow 1e-3.
    assert np.max(np.abs(u[inside] / exact - 1.0)) < 1e-3


def test_disc_integral_limits():
    # Centre of a disc: int dA/r = 2 pi a; far field: pi a^2 / r (a point load); on the rim: 4a.
    assert disc_integral(0.0, 1.5) == pytest.approx(3.0 * math.pi, rel=1e-14)
    assert disc_integral(1.5, 1.5) == pytest.approx(6.0, rel=1e-14)
    assert disc_integral(200.0, 1.0) == pytest.approx(math.pi / 200.0, rel=1e-4)  # (a/r)^2 terms


def test_compiled_disc_integral_is_the_vectorized_one():
    """The compiled loops evaluate E(m) and K(m) with the polynomials scipy.special's ufuncs use
    (Cephes), so they equal :func:`disc_integral` to the bit: inside, outside, on the rim, at the
    centre and for the empty disc."""
    from solver.substrate.axisym import _disc_flat

    rng = np.random.default_rng(3)
    r = np.concatenate([rng.uniform(0.0, 4.0, 3000), [0.0, 1.5, 2.0, 0.0]])
    a = np.concatenate([rng.uniform(0.0, 4.0, 3000), [1.0, 1.5, 0.0, 0.0]])
    out = np.empty_like(r)
    _disc_flat(r, a, out)
    assert np.array_equal(out, disc_integral(r, a))


def test_compiled_elliptic_integrals_are_scipys_to_the_bit():
    """E(1 - x) and K(1 - x) as the compiled loops form them (one logarithm for both) equal
    scipy.special.ellipe and ellipk bit for bit over [0, 1): uniform m, m within 1e-15 of 1
    (the logarithmic end, where adjacent annuli see each other), K's small-x branch and m = 0."""
    import numba
    from scipy.special import ellipe, ellipk

    from solver.substrate.axisym import _ellipe_log, _ellipk_log

    @numba.njit
    def both(m, e, k):
        for i in range(m.size):
            x = 1.0 - m[i]
            e[i] = _ellipe_log(x, math.log(x))
            k[i] = _ellipk_log(x, math.log(x))

    rng = np.random.default_rng(5)
    m = np.concatenate([rng.random(20000), 1.0 - 10.0 ** -rng.uniform(0.0, 15.0, 20000),
                        [0.0, 0.5, 1.0 - 2.0**-53]])  # fmt: skip
    e, k = np.empty_like(m), np.empty_like(m)
    both(m, e, k)
    assert np.array_equal(e, ellipe(m)) and np.array_equal(k, ellipk(m))


def test_compiled_compliance_is_the_vectorized_one():
    """Every mesh's compliance is assembled by the compiled loops; on a moving mesh's shape (a
    fine zone on its lattice, graded parts, the geometric tail) it must equal the vectorized form
    of the class docstring, ``(c_ij / A_j + c_ji / A_i) / 2`` from :func:`disc_integral`, to
    the bit (the same arithmetic on the same E(m), K(m))."""
    from solver.params import Scene
    from solver.settings import Settings

    plan = Settings().resolve(Scene(0.0, 0.0, 10.0)).mesh_plan()
    edges, _zone = plan.edges([(6.0, 6.05)])
    op = AxisymOperator.build(edges, 10.0)
    g = disc_integral(op.rho[:, None], edges[None, :])
    cf = 8.0 * 10.0**1.5 / (3.0 * math.pi) * (g[:, 1:] - g[:, :-1]) / op.area[None, :]
    assert 100 < op.n < 400  # (below the large meshes' entry reuse)
    assert np.array_equal(op.compliance, 0.5 * (cf + cf.T))


def test_compiled_assembly_is_cached_across_processes():
    """The compiled assembly holds no process's address (the elliptic integrals are its own), so
    numba caches it: a second process loads it instead of compiling (0.8 s a process when it
    held a ctypes pointer to scipy's functions)."""
    import subprocess
    import sys

    code = (
        "from solver.substrate.axisym import AxisymOperator, _compliance_full, radial_mesh\n"
        "AxisymOperator.build(radial_mesh(0.1, 2.0, 5.0), 1.0)\n"
        "print(sum(_compliance_full.stats.cache_hits.values()))\n"
    )
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True) for _ in range(2)]  # fmt: skip
    assert int(runs[1].stdout.split()[-1]) >= 1


def test_compliance_symmetric_and_stiffness_is_its_inverse():
    op = AxisymOperator.build(radial_mesh(0.05, 3.0, 15.0), mu=2.0)
    assert np.array_equal(op.compliance, op.compliance.T)
    # Inverse from the Cholesky factor: exact up to round-off times the condition number.
    eye = op.stiffness @ op.compliance
    assert np.max(np.abs(eye - np.eye(op.n))) < 1e-8


def test_force_of_uniform_pressure_is_area():
    op = AxisymOperator.build(radial_mesh(0.1, 2.0, 5.0), mu=1.0)
    p = np.where(op.rho < 2.0, 1.0, 0.0)
    # F = -(8/9pi) * pi * 2^2 exactly: the annuli tile the disc.
    assert op.force(p) == pytest.approx(-8.0 / (9.0 * math.pi) * math.pi * 4.0, rel=1e-12)


def test_lj_law_closed_forms():
    h = np.linspace(0.7, 6.0, 500)
    p, dp, psi = np.empty_like(h), np.empty_like(h), np.empty_like(h)
    lj_all(h, p, dp, psi)
    # numba kernel equals the numpy expressions to round-off
    np.testing.assert_allclose(p, traction(h), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(dp, traction_slope(h), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(psi, potential(h), rtol=1e-13, atol=1e-15)
    assert traction(1.0) == 0.0  # equilibrium spacing
    # work of adhesion: int_1^inf P dH = 3/8 (= w in units of 8w/3), quadrature to 1e-10
    w, _ = integrate.quad(traction, 1.0, np.inf, epsabs=1e-13)
    assert w == pytest.approx(3.0 / 8.0, rel=1e-10)
    assert potential(1.0) == pytest.approx(-3.0 / 8.0, rel=1e-15)
    # peak tension at 3^(1/6): P' = 0 there, P = 2 / (3 sqrt 3) (sigma_th = 16 w / (9 sqrt 3 eps))
    assert traction_slope(H_PEAK) == pytest.approx(0.0, abs=1e-14)
    assert traction(H_PEAK) == pytest.approx(PEAK_TRACTION, rel=1e-14)
    # Psi' = P (central differences, error ~ step^2 * Psi''' ~ 1e-8)
    e = 1e-5
    np.testing.assert_allclose((potential(h + e) - potential(h - e)) / (2 * e), traction(h),
                               rtol=0, atol=1e-7)  # fmt: skip
