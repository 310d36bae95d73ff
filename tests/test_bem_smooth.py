"""The smooth LJ sphere: limits, Maugis-Dugdale, hysteresis and convergence."""

import itertools

import numpy as np
import pytest

from solver.params import Scene
from solver.reference.maugis import LAMBDA_PER_MU, md_pull_off
from solver.run import run_point
from solver.settings import Settings
from solver.substrate.axisym import AxisymOperator, radial_mesh
from solver.surface import initial_gap
from solver.system.axisym import AxisymSystem

_cache = {}


def smooth(mu, **kw):
    key = (mu, tuple(sorted(kw.items())))
    if key not in _cache:
        _cache[key] = run_point(Scene(0.0, 0.0, mu), Settings(**kw))
    return _cache[key]


def test_rigid_limit_force_law():
    # A nearly rigid half-space (mu -> 0): F(H0) = -(16/9)[1/(2 H0^2) - 1/(8 H0^8)] with H0 = 1 - D
    # the gap on the axis (Derjaguin: F = 2 pi R Psi(H0) per unit, 2 pi R (8w/3) / (3 pi R w) =
    # 16/9; Psi = -1/(2H^2) + 1/(8H^8)).  Error budget: elastic deflection ~ mu^(3/2) = 1e-6,
    # midpoint quadrature of a smooth integrand at h = 0.02 (~1e-4), tail beyond rho = 40 (~1e-6).
    mu = 1e-4
    op = AxisymOperator.build(radial_mesh(0.02, 6.0, 40.0), mu)
    sys_ = AxisymSystem(op, initial_gap(Scene(0, 0, mu), op.rho))
    for d in (-1.0, -0.5, 0.0, 0.2):
        st = sys_.minimize(np.zeros(op.n), d, 1e-10, 200)
        h0 = 1.0 - d
        exact = -(16.0 / 9.0) * (1.0 / (2 * h0**2) - 1.0 / (8 * h0**8))
        assert st.force == pytest.approx(exact, rel=2e-3, abs=2e-4)


def test_dmt_limit():
    # Small mu: the pull-off tends to 2/3 (Bradley / DMT) from below.  At mu = 0.05 the elastic
    # correction is ~0.6% (Maugis-Dugdale at matched stress gives 1.1% below), so allow 1.5%.
    fc = smooth(0.05).pull_off_force
    assert 2.0 / 3.0 * 0.985 < fc < 2.0 / 3.0
    assert fc > smooth(0.1).pull_off_force


def _md(mu):
    return md_pull_off(LAMBDA_PER_MU * mu) / 3.0  # pi R w -> 3 pi R w


@pytest.mark.parametrize("mu", [0.5, 1.0, 2.0])
def test_above_maugis_dugdale_at_matched_peak_stress(mu):
    # At equal peak stress and equal work of adhesion the LJ 9-3 law and Dugdale's step differ
    # in shape only: the LJ law's long tail (H^-3) holds the edge beyond where Dugdale's stress
    # stops, so its pull-off is higher, by an amount that depends on mu alone.  That excess is
    # physics, not numerics, and is known as precisely as F_c itself: the band is the refine-2
    # excess (from tests/test_convergence.py's table, 5.72%, 5.57%, 3.71%) +- the convergence
    # claim, 0.1% of F_c (1.1e-3 in the ratio), plus Maugis's root-finding (1e-12).
    from test_convergence import REFERENCE

    excess = smooth(mu).pull_off_force / _md(mu) - 1.0
    excess_ref = REFERENCE[f"smooth mu={mu:g}"].fc / _md(mu) - 1.0
    assert excess_ref > 0.03  # "a few per cent above Maugis-Dugdale" (docs/solver.md)
    assert excess == pytest.approx(excess_ref, abs=1.2e-3)


def test_maugis_dugdale_excess_vanishes_in_the_dmt_limit():
    # Both laws give Bradley's 2/3 as mu -> 0 (a rigid sphere: any law of the same work), so the
    # excess falls towards 0 on the DMT side: measured 0.14% at mu = 0.02 against 5.7% at mu = 0.5;
    # 0.5% bounds it with the mesh's 0.1% and the O(mu) elastic correction's slope.
    assert 0.0 < smooth(0.02).pull_off_force / _md(0.02) - 1.0 < 5e-3


def test_pull_off_falls_monotonically_from_dmt_towards_jkr():
    mus = [0.3, 0.5, 1.0, 2.0]
    fc = [smooth(m).pull_off_force for m in mus]
    assert all(a > b for a, b in itertools.pairwise(fc))
    assert fc[0] < 2.0 / 3.0 and fc[-1] > 0.5


def test_no_hysteresis_below_the_instability_threshold():
    r = smooth(0.5)
    assert r.converged and r.n_jumps == 0
    # W_d of a reversible cycle is zero up to the trapezoid error of two identical curves (1e-4)
    assert abs(r.dissipated_energy) < 1e-4


def test_jumps_and_hysteresis_above_the_threshold():
    r1, r2 = smooth(1.0), smooth(2.0)
    for r in (r1, r2):
        dirs = {j.direction for j in r.jumps}
        assert dirs == {"approach", "retraction"}, "jump-in and jump-out both expected"
        assert r.dissipated_energy > 0.0
    assert r2.dissipated_energy > r1.dissipated_energy  # the loop grows with mu


def test_approach_and_retraction_hit_identical_d():
    r = smooth(1.0)
    app, ret = set(r.approach.d.tolist()), set(r.retraction.d.tolist())
    res = r.resolution
    base = res["d_start"] + res["d_d"] * np.arange(res["n_schedule"] - 1)
    # every scheduled D (an integer counter) is visited, bit-identically, in both directions
    assert all(d in app and d in ret for d in base)


def test_every_recorded_state_is_a_stable_minimum(recorded_min_eigenvalues):
    # Independent of the solver's Cholesky test: the smallest Hessian eigenvalue of every recorded
    # state is positive.  A continuation that followed unstable branches would record saddles.
    seen = recorded_min_eigenvalues
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(refine=0.5))
    assert r.converged and len(seen) == r.n_steps
    assert min(seen) > 0.0


def test_newton_alone_converges_to_a_saddle_inside_the_bistable_range():
    # Why stability must be checked: between jump-in and jump-out, plain Newton started between the
    # two stable states finds the unstable (saddle) state as happily as a minimum.
    r = smooth(1.0)
    j_in = next(j for j in r.jumps if j.direction == "approach")
    j_out = next(j for j in r.jumps if j.direction == "retraction")
    d = 0.5 * (j_in.d + j_out.d)
    scene = Scene(0.0, 0.0, 1.0)
    res = Settings().resolve(scene)
    op = AxisymOperator.build(radial_mesh(res.d_rho, res.rho_fine, res.rho_max), 1.0)
    s = AxisymSystem(op, initial_gap(scene, op.rho))
    far = s.minimize(np.zeros(op.n), d, 1e-9, 500)
    c = 8.0 * 1.0 / (3.0 * np.pi)
    # the contact state: descend from a guess that closes the gap to H = 1 inside rho < 1
    lo = s.minimize(far.u + np.clip(far.h - 1.0, 0.0, None) * (op.rho < 1.0), d, 1e-9, 500)
    assert abs(lo.force - far.force) > 0.05, "two stable states coexist at this D"
    # plain Newton from a state between the two branches
    u = 0.5 * (far.u + lo.u)
    for _ in range(100):
        h = s.gap(u, d)
        p, dp, _ = s.law(h)
        g = s.stiff @ u - s.area * p
        u = u - np.linalg.solve(s.hessian(dp), g)
    h = s.gap(u, d)
    p, dp, _ = s.law(h)
    assert np.max(np.abs(s.stiff @ u - s.area * p)) < 1e-9 * c  # an equilibrium ...
    assert np.linalg.eigvalsh(s.hessian(dp))[0] < 0.0  # ... that is unstable


def test_energy_balance_along_branches_and_drop_at_jumps():
    # dPi/dD = -sum A P = (9 pi / 8) F on a stable branch: the trapezoid integral of F dD over the
    # recorded states equals the energy change; error ~ dD^2 F'' per step, tight at dD = 0.01.
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(d_d=0.01))
    k = 9.0 * np.pi / 8.0
    for br, jumps in ((r.approach, [j for j in r.jumps if j.direction == "approach"]),
                      (r.retraction, [j for j in r.jumps if j.direction == "retraction"])):  # fmt: skip
        d, f, e = br.d, br.force, br.energy
        cuts = [0] + [int(np.flatnonzero(d == j.d)[0]) for j in jumps] + [len(d)]
        for a, b in itertools.pairwise(cuts):
            seg = slice(a, b)
            if b - a < 3:
                continue
            work = k * np.trapezoid(f[seg], d[seg])
            assert e[b - 1] - e[a] == pytest.approx(work, rel=1e-4, abs=1e-6)
        for j in jumps:
            # the energy drops: below the old branch continued over the tiny bracket [d_before, d]
            assert j.energy_after < j.energy_before + k * j.force_before * (j.d - j.d_before) - 1e-6


def test_force_is_the_integral_of_the_pressure():
    # F = -(16/9) int P rho drho: the trapezoid rule on the collocation points agrees with the
    # solver's annulus sum to O(d_rho^2) (d_rho = 0.05 here).
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(refine=2, pressure_at=(0.5, 2.0)))
    for snap in r.pressures.values():
        br = r.approach if snap["direction"] == "approach" else r.retraction
        f = br.force[int(np.flatnonzero(br.d == snap["d"])[0])]
        rho, p = snap["rho"], snap["pressure"]
        # trapezoid between collocation points, plus the disc inside the first point and the
        # far-field tail P ~ rho^-6 beyond the last one
        integral = np.trapezoid(p * rho, rho) + p[0] * rho[0] ** 2 / 2 + p[-1] * rho[-1] ** 2 / 4
        # relative to the integral of |P|: compression and tension nearly cancel at some D
        scale = (16.0 / 9.0) * np.trapezoid(np.abs(p) * rho, rho)
        assert abs(-(16.0 / 9.0) * integral - f) < 5e-3 * scale


# The mesh convergence of F_c and W_d (mu = 0.3 ... 5) is pinned in tests/test_convergence.py.


@pytest.mark.slow
def test_curve_approaches_jkr_as_mu_grows(bem_run):
    # F_c tends to JKR's 1/2 as mu grows (the interaction range shrinks against the elastic
    # deflection).  At mu = 5 the finite range still adds 0.0085 (F_c = 0.5085); the excess falls
    # about as 1/mu (0.057 and 0.028 at mu = 1 and 2, i.e. 0.011 at mu = 5): 0.02 is twice that.
    fc = [bem_run(Scene(0.0, 0.0, m)).pull_off_force for m in (1.0, 2.0, 5.0)]
    assert abs(fc[2] - 0.5) < abs(fc[1] - 0.5) < abs(fc[0] - 0.5)
    assert 0.0 < fc[2] - 0.5 < 0.02
