"""Each stability guard docs/solver.md (and the README) call proved refuses a state known to be unstable.

A guard that always said "stable" would pass the path tests: on the path Newton's conjugate
gradients meet the negative curvature of an unstable iterate first (``INDEFINITE``), so the
certificate at the converged state is rarely the one that refuses.  Here each guard is handed an
unstable state directly; "known to be unstable" is decided independently of the solver, by a dense
eigen-decomposition of the Hessian ``S + diag(A P')``.  Each test fails with its guard switched
off (checked by hand: ``AxisymSystem._certified`` not raising, ``stable_by_bound`` returning True,
``System2D.certified`` returning True,
the active block's tail shift set to 0 (either kind of factor), ``System2D._accept`` accepting, the spring's
``StageFollower.slope`` returning a positive number, ``PathFollower._off_branch`` returning False).
"""

import numpy as np
import pytest

from solver.params import Scene, seed_case
from solver.path.follower import PathFollower
from solver.path.loading import StageFollower
from solver.path.tracer import trace
from solver.path.track import schedule
from solver.settings import Grid2D, Settings
from solver.status import UNSTABLE, NotConverged
from solver.surface import Scene2D
from solver.system.axisym import AxisymSystem
from solver.system.reduced_hessian import CERT_TAIL, TAIL
from solver.system.system2d import System2D
from solver.units import stiffness_to_bem

_cache: dict = {}


def a2_saddle():
    """A2's radial system on the path's uniform mesh and a state of its curve's unstable stretch
    between the two folds near D = -2 (the middle one of the stretch), with its own index."""
    if "a2" not in _cache:
        scene, s = seed_case("A2"), Settings()
        res = s.resolve(scene)
        system = AxisymSystem.build(scene, res.uniform_edges())
        tr = trace(system, res.d_start, res.d_max, res.d_d, s.tol, scene.mu, keep=True)
        assert tr.complete, tr.message
        unstable = np.flatnonzero(np.asarray(tr.n_negative) > 0)
        i = int(unstable[unstable.size // 2])
        _cache["a2"] = (system, tr, i, int(unstable[0]))
    return _cache["a2"]


def dense_lowest(system: AxisymSystem, dp: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(system.hessian(dp))[0])


def test_the_saddle_is_an_unstable_equilibrium():
    system, tr, i, _ = a2_saddle()
    u, d = tr.u[i], tr.d[i]
    p, dp, _psi = system.law(system.gap(u, d))
    # an equilibrium: the corrector's tolerance is 1e-7 on u (the stiffness is O(1-10) per
    # annulus), measured residual 9e-10
    assert np.max(np.abs(system.stiff @ u - system.area * p)) < 1e-6
    # unstable, independently of the solver: measured lowest eigenvalue -0.049 (the next +0.071)
    assert dense_lowest(system, dp) < -0.01


def test_radial_certificate_refuses_the_saddle():
    system, tr, i, _ = a2_saddle()
    with pytest.raises(NotConverged) as exc:
        system.state(tr.u[i], tr.d[i])
    assert exc.value.code == UNSTABLE


def test_perron_frobenius_bound_does_not_vouch_for_the_saddle():
    # a sufficient condition of stability: it may fail on stable states, never hold on an unstable
    system, tr, i, _ = a2_saddle()
    _p, dp, _psi = system.law(system.gap(tr.u[i], tr.d[i]))
    assert not system.stable_by_bound(dp)
    # and it holds where it should: the separated start, far outside the force range
    _p, dp0, _psi = system.law(system.gap(tr.u[0], tr.d[0]))
    assert system.stable_by_bound(dp0) and dense_lowest(system, dp0) > 0.0


def test_newton_accepts_no_state_at_the_saddle():
    # Newton started on the saddle with a stable neighbour's factor (the path's situation)
    system, tr, i, first_unstable = a2_saddle()
    k = first_unstable - 4  # four states before the fold: stable, certified
    neighbour = system.state(tr.u[k], tr.d[k])
    with pytest.raises(NotConverged):
        system.newton(tr.u[i], tr.d[i], 1e-7, 30, chol=neighbour.chol)


def test_active_block_certificate_counts_the_tail_it_leaves_out():
    """A Hessian whose leading block alone is positive definite but whose whole is not: the
    negative weight beyond the block (within the tail bound TAIL, so the block is what the
    certificate factors) makes it indefinite, and only the shift ``eps_F`` sees it."""
    system, tr, i, _ = a2_saddle()
    pre = system.prefix
    _p, dp, _psi = system.law(system.gap(tr.u[i], tr.d[i]))
    w = system.area * dp
    # the saddle's weights rescaled so that the leading block K is barely positive definite,
    # then the five annuli just beyond it given a negative weight whose trace bound is 0.9 TAIL
    m = pre.prefix(w) + 1
    lower = pre.lower
    k_of = lambda ww: np.eye(m) + lower[:m, :m].T @ (ww[:m, None] * lower[:m, :m])  # noqa: E731
    lo, hi = 0.0, 1.0  # scale of w[:m]: K(0) = I is definite, K(1) is not (the saddle)
    assert np.linalg.eigvalsh(k_of(w))[0] < 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lam = np.linalg.eigvalsh(k_of(mid * w))[0]
        lo, hi = (mid, hi) if lam > 2e-3 else (lo, mid)
    w2 = np.zeros_like(w)
    w2[:m] = lo * w[:m]
    tail = np.arange(m, m + 5)
    w2[tail] = -0.9 * TAIL / (tail.size * pre.cf_diag[tail])
    assert pre.prefix(w2) <= m  # the certificate's first block leaves those annuli out
    lam_block = np.linalg.eigvalsh(k_of(w2))[0]
    lam_whole = float(np.linalg.eigvalsh(np.eye(pre.n) + lower.T @ (w2[:, None] * lower))[0])
    assert 0.0 < lam_block < 0.01  # measured 2e-3: the block alone is positive definite ...
    assert lam_whole < -1e-3  # ... the whole is not (dense, measured -4.3e-3)
    assert pre.factor(w2, certify=True) is None


def test_active_set_certificate_counts_the_tail_it_leaves_out():
    """As the prefix factor's tail test, for the active set: the annuli of A2's saddle with a
    weight (score ``|w| Cf_ii`` above 1e-3) scaled until ``M_A`` is barely positive definite
    (lambda_min 1e-5), and five annuli beyond them given a negative weight whose trace bound is
    0.9 CERT_TAIL (so the certificate's first try leaves them out): the whole is indefinite, and
    only the shift ``eps_F`` sees it.  It fails with the shift set to 0 (checked by hand)."""
    system, tr, i, _ = a2_saddle()
    pre = system.prefix
    _p, dp, _psi = system.law(system.gap(tr.u[i], tr.d[i]))
    w = system.area * dp
    active = np.abs(w) * pre.cf_diag > 1e-3
    w_a = np.where(active, w, 0.0)
    lower = pre.lower
    lam_of = lambda ww: np.linalg.eigvalsh(np.eye(pre.n) + lower.T @ (ww[:, None] * lower))[0]  # noqa: E731
    lo, hi = 0.0, 1.0  # scale: M_A(0) = I is definite, M_A(1) is the saddle's (not)
    assert lam_of(w_a) < 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lam_of(mid * w_a) > 1e-5 else (lo, mid)
    w2 = lo * w_a
    tail = np.flatnonzero(active)[-1] + 1 + np.arange(5)
    w2[tail] = -0.9 * CERT_TAIL / (tail.size * pre.cf_diag[tail])
    # the tail's scores are the smallest with a weight, so the first try leaves them out
    assert (np.abs(w2) * pre.cf_diag)[tail].max() < (np.abs(w2) * pre.cf_diag)[active].min()
    block_only = np.where(active, w2, 0.0)
    assert 0.0 < lam_of(block_only) < 1e-4  # measured 1e-5: the active set alone is definite ...
    assert lam_of(w2) < -1e-5  # ... the whole is not (dense, measured -3.0e-5)
    assert pre.factor_active(block_only, certify=True) is not None
    assert pre.factor_active(w2, certify=True) is None


def test_2d_certificate_refuses_an_indefinite_hessian():
    """The 2D grid's certificate (the M-matrix test, else Lanczos) on the undeformed surface
    at a rigid gap of 1.3 at its lowest, where the LJ law's negative stiffness (P' < 0 beyond
    H = 3^(1/6)) over the central cells outweighs the elastic stiffness: not an equilibrium, but
    a Hessian known to be indefinite, which a state's certificate must refuse."""
    scene = Scene(0.0, 0.0, 1.0)
    system = System2D.build(Scene2D(scene), Grid2D.choose(scene, Settings(grid_n=15, grid_h=0.3)))
    d = float(system.g0.min()) - 1.3
    x = np.zeros(system.n)
    u = system.displacement(x)
    _p, dp, _psi = system.law(system.gap(u, d))
    cf = system.op.dense()
    stiff = np.linalg.inv(0.5 * (cf + cf.T))
    hess = stiff + np.diag(system.area * dp)
    # measured -0.015; dense on 225 cells, independent of the FFT operator's Lanczos
    assert np.linalg.eigvalsh(0.5 * (hess + hess.T))[0] < -0.005
    # The M-matrix test cannot pass on an indefinite Z-matrix, whatever vector it is handed:
    # the tangent's, none (the flat punch alone) or random non-negative ones.
    w = system.area * dp
    _du, dq_tangent, _neg = system.solve(w, -w, rtol=1e-3)
    rng = np.random.default_rng(3)
    for dq in (dq_tangent, np.zeros(system.n), *rng.uniform(0.0, 0.05, (3, system.n))):
        assert not system.certified(w, dq)
    assert system.lowest_eigenvalue(dp)[0] < 0.0
    with pytest.raises(NotConverged) as exc:
        system._accept(x, u, d, 1, 0.0)
    assert exc.value.code == UNSTABLE


@pytest.mark.parametrize(
    ("n", "h"),
    [(5, 0.24), (9, 0.24), (16, 0.24), (24, 0.24), (33, 0.24), ((24, 8), (0.05, 0.24)),
     ((40, 8), (0.024, 0.24)), ((60, 6), (0.02, 0.24)), ((30, 12), (0.1, 0.24)),
     pytest.param(64, 0.24, marks=pytest.mark.slow),
     pytest.param((64, 32), (0.0341, 0.0868), marks=pytest.mark.slow)],
)  # fmt: skip
def test_the_grid_stiffness_is_a_z_matrix(n, h):
    """What the 2D certificate rests on (``System2D.certified``): ``S = C_f^-1`` has negative
    off-diagonal entries, so ``S + diag(w)`` is a Z-matrix for every ``w``.  Dense inverses on
    grids of 5^2 to 64^2 square cells (the sign does not depend on h or mu, which only scale
    C_f), and on the rectangular cells of straight ripples, aspect 2.4 to 12 (the sign depends
    on the aspect only).  Measured: the entry nearest to 0, relative to the diagonal, is -3e-3
    (5^2) ... -7.5e-6 (33^2) ... -1.0e-6 (64^2, slow: a 4096^2 inverse), falling like the
    continuum's -1/r^3; the largest -0.21 (nearest neighbours); on the rectangles -6.7e-5
    (24 x 8, aspect 4.8) ... -1.6e-5 (60 x 6, aspect 12) ... -2.4e-6 (64 x 32, aspect 2.5,
    slow).  The flat punch ``S 1`` is positive on every cell (it is the certificate's base
    vector)."""
    from solver.substrate.fft2d import FreeFFTOperator

    op = FreeFFTOperator(n, h, 1.0)
    cf = op.dense()
    stiff = np.linalg.inv(0.5 * (cf + cf.T))
    off = stiff[~np.eye(op.size, dtype=bool)]
    # a round-off margin of 1e-9 of the diagonal: the inverse's error is ~cond * 1e-16 ~ 1e-14
    assert off.max() < -1e-9 * np.diag(stiff).min()
    assert (stiff.sum(axis=1) > 0.0).all()


def _small_grid(n: int = 10):
    """A 10^2 grid's system on a flat surface and its dense stiffness ``S = C_f^-1``."""
    from solver.substrate.fft2d import FreeFFTOperator

    op = FreeFFTOperator(n, 0.4, 1.0)
    cf = op.dense()
    return n, op, System2D(op, np.full(n * n, 2.0)), np.linalg.inv(0.5 * (cf + cf.T))


def test_the_2d_certificate_passes_at_stable_states_and_proves_them():
    """Random diagonal springs ``w`` on a 10^2 grid, from weak to strong attraction: where the
    tangent's M-matrix test passes the dense Hessian is positive definite, and it does pass at
    the weakly attractive and the contact-like (stiff, mostly repulsive) ones."""
    n, op, system, stiff = _small_grid()
    rng = np.random.default_rng(1)
    passed = {}
    for label, mean, spread in (("weak", 0.0, 0.1), ("contact", 6.0, 6.5), ("strong", 0.0, 5.0)):
        w = (mean + spread * rng.uniform(-1.0, 1.0, n * n)) * op.area
        _du, dq, _neg = system.solve(w, -w, rtol=1e-3)
        passed[label] = system.certified(w, dq)
        if passed[label]:
            assert np.linalg.eigvalsh(stiff + np.diag(w))[0] > 0.0
    assert passed["weak"] and passed["contact"]


def test_the_widened_2d_certificate_proves_what_the_tangent_alone_cannot():
    """Where the tangent's CG residual exceeds the flat punch's forces the M-matrix test on
    ``v = 1 + du/dD`` fails at a definite Hessian; the widened candidate ``v + b v_z``
    (``System2D.certified``, :func:`solver.system.system2d._widening`) then certifies some of
    them. On 10^2 grids with random springs and loose tangents (rtol 1e-2 to 1e-1): every
    state it passes has a positive lowest eigenvalue (dense), and it passes states the first
    candidate alone does not (of this test's 66 definite draws the first candidate certifies 47,
    the widened one 19 more)."""
    n, op, system, stiff = _small_grid()
    rng = np.random.default_rng(1)
    widened = 0
    for _ in range(120):
        mean, spread = rng.choice([0.0, 3.0, 6.0]), rng.choice([0.1, 1.0, 3.0, 6.5])
        w = (mean + spread * rng.uniform(-1.0, 1.0, n * n)) * op.area
        _du, dq, negative = system.solve(w, -w, rtol=rng.choice([1e-1, 3e-2, 1e-2]))
        if negative:
            continue
        y = system.flat_punch() + dq
        v = system.displacement(y)
        first = system._passes(v, y, y + w * v, w)
        if system.certified(w, dq):
            # a proof: the dense Hessian's lowest eigenvalue (exact to ~1e-12 here) is positive
            assert np.linalg.eigvalsh(stiff + np.diag(w))[0] > 0.0
            widened += not first
    assert widened > 0


def test_stage_spring_certificate_refuses_a_state_unstable_with_the_spring():
    """With a soft spring a state stable under displacement control is unstable once the sphere
    may move: on A2's curve the separated state four before the approach's jump-in fold (stable,
    certified; its attraction grows with D) under K = 0.05.  Independently: the dense Hessian of
    the combined energy in (u, D), ``[[S + W, W 1], [1^T W, K' + 1^T W 1]]`` (``W = diag(A P')``,
    from ``H = g0 - D - u``), has a negative eigenvalue."""
    system, tr, _i, first_unstable = a2_saddle()
    k = first_unstable - 4
    st = system.state(tr.u[k], tr.d[k])
    scene, s = seed_case("A2"), Settings()
    res = s.resolve(scene)
    k_bem = stiffness_to_bem(0.05, scene.mu)
    follower = StageFollower(system, schedule(res), s, res.d_min_step, k_bem, res.d_d,
                             float(np.min(system.g0)), mu=scene.mu)  # fmt: skip
    w = system.area * st.dp
    n = system.n
    big = np.zeros((n + 1, n + 1))
    big[:n, :n] = system.hessian(st.dp)
    big[:n, n] = big[n, :n] = w
    big[n, n] = k_bem + w.sum()
    assert np.linalg.eigvalsh(big)[0] < 0.0
    assert follower.slope(st) <= 0.0


def test_branch_test_refuses_a_state_of_another_branch():
    """The path's branch test (a converged state must lie near the prediction): between A2's two
    folds near D = -2 two stable states coexist, separated and in contact.  From a separated
    state, the contact state at the next D is refused (it lies on the other branch), the
    separated branch's own next state is not."""
    system, tr, _i, first_unstable = a2_saddle()
    scene, s = seed_case("A2"), Settings()
    res = s.resolve(scene)
    follower = PathFollower(system, schedule(res), s, res.d_min_step, mu=scene.mu)
    neg = np.asarray(tr.n_negative)
    k = first_unstable - 4
    cur, same = (system.state(tr.u[j], tr.d[j]) for j in (k, k + 1))
    # the contact branch: the stable states past the unstable stretch, the one nearest in D
    after = np.flatnonzero((np.arange(neg.size) > first_unstable) & (neg == 0))
    j = int(after[np.argmin(np.abs(np.asarray(tr.d)[after] - same.d))])
    other = system.state(tr.u[j], tr.d[j])
    assert abs(other.d - same.d) < res.d_d  # the two branches at (nearly) one D
    for new, refused in ((same, False), (other, True)):
        _x, u_pred, move, _t = follower._predict(cur, new.d)
        assert follower._off_branch(cur, new, u_pred, move) is refused
