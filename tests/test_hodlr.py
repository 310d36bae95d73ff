"""The compressed (HODLR) stiffness and its factorization: the error bound, the positive-definite
decision, the certificate's guard, the solve, and large meshes' runs against the dense path."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl

from solver.params import Scene
from solver.substrate.axisym import AxisymOperator, radial_mesh
from solver.system import compressed
from solver.system.hodlr import Hodlr


def stiffness(n_fine: int = 300) -> tuple[np.ndarray, float]:
    """A radial stiffness on a graded mesh (fine, then geometric: the moving mesh's shape) and the
    lower bound of its lowest eigenvalue that sets the compression's tolerance."""
    op = AxisymOperator.build(radial_mesh(0.02, 0.02 * n_fine, 12.0, 1.05), 10.0)
    return op.stiffness, 1.0 / float(np.max(np.sum(op.compliance, axis=1)))


def dense_of(h: Hodlr) -> np.ndarray:
    return np.column_stack([h.matvec(e) for e in np.eye(h.n)])


def is_pd(a: np.ndarray) -> bool:
    return sl.lapack.dpotrf(a, lower=1)[1] == 0


@pytest.mark.parametrize("tol", [1e-2, 1e-4])
def test_error_bound_holds(tol):
    """The measured bound ``err`` bounds ``||S - S~||_2`` (a theorem: each level's error is block
    diagonal, its norm the largest block's, below that block's Frobenius residual); the ranks stay
    small (the 1D geometry's off-diagonal blocks)."""
    s, lam = stiffness()
    h = Hodlr.compress(s, tol * lam, leaf=32)
    # (1e-6: the rounding of the two norms, each computed to ~1e-15 relative of its own size)
    assert np.linalg.norm(s - dense_of(h), 2) <= h.err * (1.0 + 1e-6)
    # measured 8-16 on the 2041-annulus mesh of (50, 0.4, mu = 10) at 1e-4; at 30 the factor's
    # cost, ~r^2, would be four times that and the compression no longer worth it
    assert max(r for _size, r in h.ranks()) <= 30


def test_factor_decides_like_dense_away_from_the_error():
    """Shifts of ``S`` by more than ``err`` past its lowest eigenvalue: the compressed factor exists
    exactly where the dense Cholesky factorization does (Weyl: ``|lambda(S~) - lambda(S)| <= err``)."""
    s, lam = stiffness()
    h = Hodlr.compress(s, 1e-4 * lam, leaf=32)
    lam_min = float(np.linalg.eigvalsh(s)[0])
    rng = np.random.default_rng(3)
    for _ in range(40):
        w = rng.uniform(-0.5, 0.5, h.n) * lam_min  # a diagonal of the law's size and both signs
        lo = float(np.linalg.eigvalsh(s + np.diag(w))[0])
        for c in (lo - 10.0 * h.err, lo + 10.0 * h.err):
            assert (h.factor(w - c) is not None) == is_pd(s + np.diag(w - c))


def test_certificate_refuses_what_the_compression_hides():
    """The guard: at a shift between ``lambda_min(S)`` and ``lambda_min(S~)`` the compressed matrix
    is positive definite and the exact one is not; the plain factor accepts it, the certificate
    (shifted by ``err + margin``) must not.  Fails with the certificate's shift switched off."""
    s, lam = stiffness()
    h = Hodlr.compress(s, 0.3 * lam, leaf=32)  # a coarse compression: a wide window
    exact, approx = np.linalg.eigvalsh(s)[0], np.linalg.eigvalsh(dense_of(h))[0]
    assert approx > exact  # (the window exists for this matrix: the test is not vacuous)
    c = 0.5 * (exact + approx)
    diag = np.full(h.n, -c)
    assert not is_pd(s + np.diag(diag))
    assert h.factor(diag) is not None  # the compressed matrix alone would pass
    assert h.factor(diag, certify=True) is None
    # and a clearly definite matrix is certified
    assert h.factor(np.full(h.n, -exact + 2.0 * (h.err + h.margin(diag))), certify=True) is not None


def test_solve_accuracy():
    """``(S~ + W)^-1 b`` against the dense solve: relative error within ``err / lambda_min``
    (the perturbation bound of a positive definite solve), times 10 for rounding."""
    s, lam = stiffness()
    h = Hodlr.compress(s, 1e-4 * lam, leaf=32)
    w = np.linspace(0.0, 1.0, h.n)
    a = s + np.diag(w)
    b = np.random.default_rng(0).standard_normal((h.n, 3))
    x = h.factor(w).solve(b)
    exact = np.linalg.solve(a, b)
    bound = h.err / float(np.linalg.eigvalsh(a)[0])
    assert np.linalg.norm(x - exact) / np.linalg.norm(exact) <= 10.0 * bound
    assert h.factor(w).solve(b[:, 0]).shape == (h.n,)


def test_large_mesh_run_matches_dense(monkeypatch):
    """A scene with ring contacts run with the compressed path on every mesh (``N_HODLR`` set low)
    against the dense path: the equilibria are those of the exact gradient, so F_c and W_d agree
    to what Newton's tolerance leaves (the compressed path's chord steps contract linearly, so a
    converged state is within ~tol / 3 of the root instead of ~tol^2: measured 2e-7 relative in
    W_d here, 1e-14 in F_c); 1e-5 is a hundred times the issue's F_c goal below 1e-3."""
    from solver.run import run_point

    scene = Scene(10.0, 0.4, 3.0)
    monkeypatch.setattr(compressed, "N_HODLR", 10**9)
    dense = run_point(scene)
    monkeypatch.setattr(compressed, "N_HODLR", 100)
    comp = run_point(scene)
    assert dense.converged and comp.converged
    assert comp.pull_off_force == pytest.approx(dense.pull_off_force, rel=1e-5)
    assert comp.dissipated_energy == pytest.approx(dense.dissipated_energy, rel=1e-5)


def test_compliance_reuse_is_the_matrix_computed_anew(monkeypatch):
    """A large mesh's compliance copies the entries between the annuli it shares with a recent
    mesh (:data:`solver.substrate.axisym.REUSE_MIN`): the same arithmetic on the same numbers, so
    the matrix must equal the one computed from scratch bit for bit."""
    from solver.substrate import axisym as sa

    edges = radial_mesh(0.02, 10.0, 14.0, 1.05)  # ~520 annuli
    moved = edges.copy()
    moved[200:230] = np.linspace(edges[200], edges[230], 31)[:-1] * (1.0 + 1e-3)  # a shifted zone
    moved[200] = edges[200]
    monkeypatch.setattr(sa, "REUSE_MIN", 10**9)
    fresh = sa.AxisymOperator.build(moved, 10.0).compliance
    monkeypatch.setattr(sa, "REUSE_MIN", 400)
    monkeypatch.setattr(sa._LAST, "meshes", [], raising=False)
    sa.AxisymOperator.build(edges, 10.0)  # the mesh it shares annuli with
    reused = sa.AxisymOperator.build(moved, 10.0).compliance
    _k, same = sa._shared_annuli(edges, moved)
    # both kinds of entry were exercised: copied, and fresh rows (fewer than half: above that
    # the whole matrix is computed, :func:`solver.substrate.axisym._compliance`)
    assert 0 < 2 * int((~same).sum()) < same.size
    assert np.array_equal(reused, fresh)
    # most annuli new: the whole matrix anew, the same numbers
    monkeypatch.setattr(sa._LAST, "meshes", [], raising=False)
    sa.AxisymOperator.build(edges, 10.0)
    shifted = edges * (1.0 + 1e-3)
    whole = sa.AxisymOperator.build(shifted, 10.0).compliance
    monkeypatch.setattr(sa, "REUSE_MIN", 10**9)
    assert np.array_equal(whole, sa.AxisymOperator.build(shifted, 10.0).compliance)


def test_certificate_falls_back_to_the_dense_decision(monkeypatch):
    """Within the compression's error of a fold the compressed certificate cannot decide; the
    dense (exact) certificate does (``CompressedSteps._certify_u``): a Hessian ``S - c I`` just
    positive definite (``lambda_min = margin / 10``, far above the dense factorization's rounding,
    ~1e-13 here) is accepted although the compressed certificate fails, and one just indefinite
    is refused.  Fails with the fallback switched off (the compressed failure taken as final)."""
    from solver.status import UNSTABLE, NotConverged
    from solver.surface import initial_gap
    from solver.system.axisym import AxisymSystem

    monkeypatch.setattr(compressed, "N_HODLR", 100)
    op = AxisymOperator.build(radial_mesh(0.02, 10.0, 14.0, 1.05), 10.0)
    system = AxisymSystem(op, initial_gap(Scene(0.0, 0.0, 10.0), op.rho))
    assert system.compressed
    h = system.hodlr
    lam = float(np.linalg.eigvalsh(system.stiff)[0])
    w = np.full(system.n, -(lam - 0.1 * h.margin(np.full(system.n, lam))))
    assert h.factor(w, certify=True) is None  # (Weyl: lambda_min(S~) <= lambda_min(S) + err)
    assert system._certify_u(w) is not None
    with pytest.raises(NotConverged) as info:
        system._certify_u(np.full(system.n, -lam * (1.0 + 1e-6)))
    assert info.value.code == UNSTABLE


def test_kept_stiffness_product_is_never_stale():
    """``stiff_mv`` keeps its last product for a repeated ``u`` (the line search's energy, then
    the gradient): after ``u`` changes in place, or the returned array is written to, it must
    still return ``S u`` (dsymv against the dense product: rounding of sums of ~700 terms,
    1e-12 relative to ``|S| |u|``)."""
    from solver.surface import initial_gap
    from solver.system.axisym import AxisymSystem

    op = AxisymOperator.build(radial_mesh(0.02, 12.0, 14.0, 1.05), 10.0)
    system = AxisymSystem(op, initial_gap(Scene(0.0, 0.0, 10.0), op.rho))
    u = np.linspace(0.0, 1.0, system.n)
    scale = float(np.abs(system.stiff).sum(axis=1).max()) * float(np.abs(u).max())
    first = system.stiff_mv(u)
    first[:] = 0.0  # the caller's array is its own
    assert np.max(np.abs(system.stiff_mv(u) - system.stiff @ u)) < 1e-12 * scale
    u *= 2.0  # in place, as Newton's update
    assert np.max(np.abs(system.stiff_mv(u) - system.stiff @ u)) < 1e-12 * scale


def test_window_energy_is_the_energy_of_the_moved_state():
    """The descent's edge moves on a large mesh change ``u`` on a window only, and their energy is
    the base's plus the window's terms (``axisym._WindowEnergy``): it must be the full energy of
    the moved state (both sums of ~10^3 terms of either sign, rounding ~1e-13 relative to the
    elastic energy's scale ``|u| |S| |u|``), whatever the window, and infinite where a gap closes."""
    import math

    from solver.surface import initial_gap
    from solver.system.axisym import AxisymSystem, _WindowEnergy

    op = AxisymOperator.build(radial_mesh(0.02, 12.0, 14.0, 1.05), 10.0)
    system = AxisymSystem(op, initial_gap(Scene(0.0, 0.0, 10.0), op.rho))
    assert system.compressed
    d = -2.0
    u_b = system.g0 - d - 1.5  # the gap 1.5 everywhere: every annulus attracted
    near = _WindowEnergy(system, u_b, d)
    rng = np.random.default_rng(0)
    scale = float(np.abs(u_b) @ (np.abs(system.stiff) @ np.abs(u_b)))
    for i0, i1 in [(0, 40), (200, 330), (system.n - 50, system.n)]:
        u = u_b.copy()
        u[i0:i1] += 0.2 * rng.standard_normal(i1 - i0)
        assert abs(near.energy(u, i0, i1) - system.energy(u, d)) < 1e-13 * scale
    u = u_b.copy()
    u[10:20] += 10.0  # through the wall
    assert near.energy(u, 10, 20) == math.inf == system.energy(u, d)
