"""The active-set factorization of the radial Hessian: its certificate, solves and Newton."""

import itertools

import numpy as np
import pytest

from solver.params import seed_case
from solver.status import NotConverged
from solver.substrate.axisym import AxisymOperator, radial_mesh
from solver.surface import initial_gap
from solver.system import reduced_hessian as rh
from solver.system import reduced_kernels as kern
from solver.system.axisym import AxisymSystem

EPS32 = float(np.finfo(np.float32).eps)


@pytest.fixture(scope="module")
def rippled():
    """A3 (ripples, partial contact, several folds) on a coarse mesh, and stable states from
    far away into contact, found by energy descent (independent of the Newton corrector)."""
    scene = seed_case("A3")
    op = AxisymOperator.build(radial_mesh(0.12, 6.0, 16.0), scene.mu)
    sys_ = AxisymSystem(op, initial_gap(scene, op.rho))
    states, u = [], np.zeros(op.n)
    for d in np.linspace(-4.0, 1.0, 11):
        st = sys_.minimize(u, d, 1e-10, 400)
        states.append(st)
        u = st.u
    return sys_, states


def _weights(sys_, states):
    """Hessian diagonals w = A P'(H) of the states, and scaled copies that push the attraction
    through the stability limit (both definite and indefinite Hessians)."""
    out = []
    for st in states:
        w = sys_.area * st.dp
        for s in (1.0, 1.5, 2.5, 4.0, 8.0):
            out.append(np.where(w < 0.0, s * w, w))
    return out


def _lam_min(sys_, w):
    return np.linalg.eigvalsh(sys_.hessian(w / sys_.area))[0]


@pytest.mark.parametrize("kind", ["prefix", "active"])
def test_certificate_is_sound_and_complete(rippled, kind):
    # Sound: a certificate only where S + W is positive definite (the tail bound is rigorous).
    # Complete: wherever it is (by a margin above round-off), the fallback to the whole mesh
    # (the active set's: the exact test, no tail) finds the certificate.  The weights include
    # indefinite cases, so both directions are tried.  Both kinds of factor (reduced_hessian
    # .N_ACTIVE picks one by the mesh's size).
    sys_, states = rippled
    pre = sys_.prefix
    factor = pre.factor if kind == "prefix" else pre.factor_active
    n_pd = n_ind = 0
    for w in _weights(sys_, states):
        lam = _lam_min(sys_, w)
        fac = factor(w, certify=True)
        scale = np.abs(np.linalg.eigvalsh(sys_.hessian(w / sys_.area))).max()
        if lam > 1e-9 * scale:
            n_pd += 1
            assert fac is not None
        elif lam < -1e-9 * scale:
            n_ind += 1
            assert fac is None
    assert n_pd > 10 and n_ind > 5  # both kinds were exercised


def test_prefix_is_the_shortest_with_a_small_tail(rippled):
    sys_, states = rippled
    pre = sys_.prefix
    for w in _weights(sys_, states)[::3]:
        m = pre.prefix(w)
        tail = np.abs(w) * pre.cf_diag
        assert tail[m:].sum() <= rh.TAIL
        if m > 0:
            assert tail[m - 1 :].sum() > rh.TAIL


def test_hessian_product_and_preconditioner(rippled):
    sys_, states = rippled
    pre = sys_.prefix
    lo = pre.lower
    rng = np.random.default_rng(0)
    w = sys_.area * states[-1].dp
    t = rng.standard_normal(sys_.n)
    exact = t + lo.T @ (w * (lo @ t))
    # single-precision L: error ~ n eps32 (|L|^2 |w| |t|) elementwise sums
    bound = 4 * sys_.n * EPS32 * (np.abs(lo).T @ (np.abs(w) * (np.abs(lo) @ np.abs(t))))
    assert np.all(np.abs(pre.hess_z(w, t) - exact) <= bound + 1e-15)
    # The preconditioner's factor is single precision, the certificate's double: Cholesky and
    # the two triangular solves are backward stable, so the solve's relative error is ~ cond(K)
    # times the unit roundoff (2^-24 and 2^-53; 50 covers the dimension-dependent constant).
    for certify, eps, dtype in ((False, EPS32, np.float32), (True, 2.2e-16, np.float64)):
        fac = pre.factor(w, certify=certify)
        assert fac.chol.dtype == dtype
        k = np.eye(fac.m) + lo[: fac.m, : fac.m].T @ (w[: fac.m, None] * lo[: fac.m, : fac.m])
        k -= fac.shift * np.eye(fac.m)
        out = np.empty(sys_.n)
        kern.precondition(fac.chol, fac.m, t, out)
        cond = np.linalg.cond(k)
        assert np.allclose(out[: fac.m], np.linalg.solve(k, t[: fac.m]), rtol=50 * cond * eps)
        assert np.array_equal(out[fac.m :], t[fac.m :])


def test_conjugate_gradients_solve_and_detect_indefiniteness(rippled):
    sys_, states = rippled
    pre = sys_.prefix
    lo = pre.lower
    rng = np.random.default_rng(1)
    for w in _weights(sys_, states)[::4]:
        m_exact = np.eye(sys_.n) + lo.T @ (w[:, None] * lo)
        lam, vec = np.linalg.eigh(m_exact)
        fac = pre.factor(np.maximum(w, 0.0), certify=False)  # a definite preconditioner
        if lam[0] > 0:
            b = rng.standard_normal(sys_.n)
            x, status = pre.solve_hess(w, b, fac, 1e-8, 500)
            assert status == "ok"
            # CG's residual is that of the single-precision operator; the two differ by about
            # n eps32 |M| |x| (the hess_z bound above), which dominates the requested 1e-8.
            r = np.linalg.norm(m_exact @ x - b)
            slack = 4 * sys_.n * EPS32 * np.abs(m_exact).max() * np.linalg.norm(x)
            assert r <= 1e-8 * np.linalg.norm(b) + slack
        else:
            # Along the negative eigenvector the first search direction has negative curvature
            # unless the preconditioner turns it; either way CG must never claim convergence.
            x, status = pre.solve_hess(w, vec[:, 0], fac, 1e-8, 500)
            assert status in ("indefinite", "slow") or np.linalg.norm(
                m_exact @ x - vec[:, 0]
            ) <= 1e-6 * np.linalg.norm(vec[:, 0])


def test_newton_returns_the_energy_minimum_it_starts_near(rippled):
    # Newton from a perturbed stable state converges back to it with a vanishing gradient, and its
    # certificate agrees with the dense eigenvalues.  Both solves stop at updates below 1e-9 / 1e-10;
    # these states are near-critical (smallest Hessian eigenvalue ~1e-2 of the stiffness scale),
    # which can amplify that to ~1e-7 in u: 1e-6 leaves a factor 10.  The gradient is the Hessian
    # times that error, small against the contact pressures; the energy is flat to second order.
    sys_, states = rippled
    rng = np.random.default_rng(2)
    for st in states[4:]:
        u0 = st.u + 1e-3 * rng.standard_normal(sys_.n)
        new = sys_.newton(u0, st.d, 1e-9, 60)
        assert np.max(np.abs(new.u - st.u)) < 1e-6
        grad = sys_.stiff @ new.u - sys_.area * new.p
        assert np.max(np.abs(grad)) < 1e-6 * np.max(np.abs(sys_.area * new.p)) + 1e-12
        assert _lam_min(sys_, sys_.area * new.dp) > 0.0
        assert new.energy == pytest.approx(st.energy, rel=1e-9, abs=1e-12)


def test_newton_refuses_a_saddle(rippled):
    # Started at the midpoint of two coexisting minima (a saddle region), Newton either reaches
    # one of them or refuses; it never returns a state whose Hessian is indefinite.
    sys_, states = rippled
    returned = 0
    for a, b in itertools.pairwise(states):
        d = 0.5 * (a.d + b.d)
        try:
            st = sys_.newton(0.5 * (a.u + b.u), d, 1e-9, 40)
        except NotConverged:
            continue
        returned += 1
        assert _lam_min(sys_, sys_.area * st.dp) > 0.0
    assert returned > 0  # the check above was exercised, not only the refusals


# --- the active-set factor (large meshes: reduced_hessian.N_ACTIVE) -----------------------------


# slow (issue 31, the default suite's time on 2 cores: 4.3 s); the default suite keeps the active
# set's certificate, which the preconditioner shares its factor with
@pytest.mark.slow
def test_active_set_preconditioner_inverts_its_hessian(rippled):
    # The factor is Woodbury's inverse of M_A = I + L^T W_A L (W on the annuli it keeps, scaled
    # by 1 / (1 - shift)); its products with L are in single precision, so the solve's relative
    # error is ~ cond(M_A) n eps32 (measured 2e-6 at most here, cond(M_A) <= 4e2, n = 76).
    sys_, states = rippled
    pre = sys_.prefix
    lo = pre.lower
    rng = np.random.default_rng(2)
    n_tested = 0
    for w in _weights(sys_, states)[::2]:
        for certify in (False, True):
            fac = pre.factor_active(w, certify=certify)
            if fac is None:
                continue
            keep = np.zeros(sys_.n, bool)
            keep[fac.idx] = True
            m_a = np.eye(sys_.n) + lo.T @ (np.where(keep, w / (1.0 - fac.shift), 0.0)[:, None] * lo)
            t = rng.standard_normal(sys_.n)
            out = np.empty(sys_.n)
            kern.apply_precondition(fac.kernel_args(), t, out)
            exact = np.linalg.solve(m_a, t)
            bound = np.linalg.cond(m_a) * sys_.n * EPS32
            assert np.linalg.norm(out - exact) <= bound * np.linalg.norm(exact)
            n_tested += 1
    assert n_tested > 20


# slow (issue 31, the default suite's time: two cycles, 8 s); the default suite keeps the active
# set's certificate and preconditioner checks above
@pytest.mark.slow
def test_active_set_factor_runs_the_same_cycle():
    """The dispatch: a cycle with every factor of the active set's kind (``N_ACTIVE = 0``) and
    with the prefix kind's gives the same pull-off and loop (Newton's steps are exact up to the
    inner tolerance whatever the preconditioner, and both certificates decide alike; measured:
    equal to 1e-13)."""
    from solver.params import Scene
    from solver.run import run_point

    scene = Scene(0.0, 0.0, 10.0)  # the moving mesh, ~190 annuli: the prefix kind by default
    ref = run_point(scene)
    saved = rh.N_ACTIVE
    try:
        rh.N_ACTIVE = 0
        act = run_point(scene)
    finally:
        rh.N_ACTIVE = saved
    assert ref.converged and act.converged
    # Newton's tolerance is 1e-7 in u against u ~ 1-10: F_c and W_d agree far inside 1e-6
    assert abs(act.pull_off_force - ref.pull_off_force) <= 1e-6 * abs(ref.pull_off_force)
    assert abs(act.dissipated_energy - ref.dissipated_energy) <= 1e-6 * abs(ref.dissipated_energy)
