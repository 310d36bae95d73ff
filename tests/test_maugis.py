"""The Maugis-Dugdale reference (solver.reference.maugis) checked on its own before it serves as one.

Independent references: its two limits in closed form (Bradley/DMT, P = A^3 - 2 with pull-off 2;
JKR, P = A^3 - sqrt(6 A^3) with pull-off 3/2, both in Maugis's units pi w R and
(pi w R^2 / K)^(1/3)), the rates at which the limits are approached, the published fit of
Carpick, Ogletree and Salmeron (J. Colloid Interface Sci. 211, 395 (1999)) to Maugis's curve, and
Maugis's definition of lambda (J. Colloid Interface Sci. 150, 243 (1992)) evaluated from physical
inputs for the conversion lambda = 1.157 mu.
"""

import itertools
import math

import numpy as np
import pytest

from solver.interaction import PEAK_TRACTION
from solver.params import PhysicalScene
from solver.reference.maugis import LAMBDA_PER_MU, md_load, md_pull_off


def test_pull_off_limits_dmt_and_jkr():
    # lambda -> 0: Bradley/DMT 2 pi w R; lambda -> infinity: JKR 1.5 pi w R.  The corrections fall
    # as lambda^(3/2) and lambda^(-2) (measured 5.4e-5 at lambda = 1e-3, 1.6e-7 at 1e3), so at the
    # far ends 1e-5 and 1e-6 are met with a margin of 5 or more.
    assert md_pull_off(1e-4) == pytest.approx(2.0, abs=1e-5)
    assert md_pull_off(1e3) == pytest.approx(1.5, abs=1e-6)
    # ... approached from inside (2 > P > 1.5), at those rates: a factor 10^1.5 = 31.6 per decade
    # on the DMT side and 100 on the JKR side (within 20%: the next terms of each expansion).
    e = {lam: abs(md_pull_off(lam) - (2.0 if lam < 1 else 1.5)) for lam in (1e-3, 1e-2, 1e2, 1e3)}
    assert e[1e-2] / e[1e-3] == pytest.approx(10**1.5, rel=0.2)
    assert e[1e2] / e[1e3] == pytest.approx(100.0, rel=0.2)
    assert all(1.5 < md_pull_off(lam) < 2.0 for lam in (1e-3, 1e-2, 1e2, 1e3))


def test_pull_off_falls_monotonically_in_lambda():
    lams = np.geomspace(0.01, 100.0, 41)
    vals = [md_pull_off(lam) for lam in lams]
    assert all(a > b for a, b in itertools.pairwise(vals))


@pytest.mark.parametrize("a", [0.3, 0.7, 1.0, 1.5])
def test_load_tends_to_dmt_and_jkr_at_fixed_contact_radius(a):
    # The whole load curve, not just its minimum.  DMT (P = A^3 - 2): the cohesive zone's
    # correction is first order in lambda (measured 6.8e-3 at 1e-3, 7.0e-4 at 1e-4): 1e-3 at
    # lambda = 1e-4.  JKR (P = A^3 - sqrt(6 A^3)): second order in 1/lambda (9.6e-7 at 1e3): 2e-6.
    assert md_load(a, 1e-4) == pytest.approx(a**3 - 2.0, abs=1e-3)
    assert md_load(a, 1e3) == pytest.approx(a**3 - math.sqrt(6.0 * a**3), abs=2e-6)


def test_pull_off_against_the_published_fit():
    # Carpick, Ogletree & Salmeron (1999) fit Maugis's curve with a transition parameter alpha:
    # lambda = -0.924 ln(1 - 1.02 alpha) and P_c / (pi w R) = 0.267 alpha^2 - 0.767 alpha + 2.000.
    # Two fitted formulas composed: measured deviation at most 1.3% (near lambda = 0.1, where the
    # curve turns fastest), 0.3% at the ends; 1.5% is the fit's error, not this code's.
    for lam in np.geomspace(0.01, 100.0, 41):
        alpha = (1.0 - math.exp(-lam / 0.924)) / 1.02
        fit = 0.267 * alpha**2 - 0.767 * alpha + 2.000
        assert md_pull_off(lam) == pytest.approx(fit, rel=0.015), lam


def test_lambda_per_mu_from_maugis_definition():
    # Maugis: lambda = 2 sigma0 (R / (pi w K^2))^(1/3), K = 4 E* / 3; matched peak stress:
    # sigma0 = the LJ 9-3 peak, (8 w / 3 eps) * 2 / (3 sqrt 3).  Evaluated from physical inputs
    # against the Tabor parameter mu of the same inputs: algebra, so equal to rounding (1e-12).
    for ph in (PhysicalScene(1e-6, 1e9, 0.05, 1e-9), PhysicalScene(2e-3, 3e6, 0.1, 4e-10)):
        r, e, w, eps = ph.radius_m, ph.modulus_pa, ph.work_of_adhesion_j_m2, ph.spacing_m
        sigma0 = (8.0 * w / (3.0 * eps)) * PEAK_TRACTION
        assert sigma0 == pytest.approx(16.0 * w / (9.0 * math.sqrt(3.0) * eps), rel=1e-14)
        k = 4.0 * e / 3.0
        lam = 2.0 * sigma0 * (r / (math.pi * w * k**2)) ** (1.0 / 3.0)
        assert lam / ph.mu == pytest.approx(LAMBDA_PER_MU, rel=1e-12)


def test_refuses_a_non_positive_lambda():
    with pytest.raises(ValueError, match="lambda"):
        md_pull_off(0.0)
