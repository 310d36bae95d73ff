"""The 2D (non-axisymmetric) BEM: operator, linear algebra and stability, agreement with the radial
solver, anisotropic scenes, model choice and the CLI."""

import json
import math
import os

import numpy as np
import pytest
from scipy.integrate import dblquad
from scipy.sparse.linalg import LinearOperator, cg

from solver import status
from solver.params import PhysicalScene, Scene, seed_case
from solver.run import choose_model, run_point
from solver.settings import Grid2D, Settings
from solver.status import NotConverged
from solver.substrate.fft2d import FreeFFTOperator, love_square
from solver.surface import GAP_OFFSET, Scene2D
from solver.system import system2d
from solver.system.system2d import LANCZOS_SETTLED, System2D
from solver.units import d_to_delta
from study.cli import main
from study.failure_maps import contact_fraction_at_max

_cache = {}


def cached(scene, **kw):
    key = (repr(scene), tuple(sorted(kw.items())))
    if key not in _cache:
        _cache[key] = run_point(scene, Settings(**kw))
    return _cache[key]


# --- operator ------------------------------------------------------------------------------------


def test_love_formula_against_quadrature():
    # Love's closed form against adaptive 2D quadrature of 1/r over the square (quadrature
    # tolerance 1e-11; the singular self-term is checked against 8 a asinh(1)).
    a = 0.5
    assert love_square(0.0, 0.0, a) == pytest.approx(8 * a * math.asinh(1.0), rel=1e-14)
    for x, y in [(1.3, 0.4), (3.0, -2.0), (0.0, 2.5)]:
        ref, _ = dblquad(
            lambda yy, xx, x=x, y=y: 1.0 / math.hypot(x - xx, y - yy), -a, a, -a, a, epsabs=1e-12,
            epsrel=1e-12,
        )  # fmt: skip
        assert love_square(x, y, a) == pytest.approx(ref, rel=1e-10)


def test_love_formula_on_rectangles():
    # A rectangle's integral is additive: the 2a x 2b cell is two 2a x b halves (exact identity,
    # round-off only), and it matches adaptive quadrature (tolerance as above).
    a, b = 0.1, 0.35
    for x, y in [(0.0, 0.0), (0.05, 0.2), (1.3, -0.4), (0.0, 2.5)]:
        halves = love_square(x, y - 0.5 * b, a, 0.5 * b) + love_square(x, y + 0.5 * b, a, 0.5 * b)
        assert love_square(x, y, a, b) == pytest.approx(halves, rel=1e-13)
    ref, _ = dblquad(
        lambda yy, xx: 1.0 / math.hypot(1.3 - xx, -0.4 - yy), -a, a, -b, b, epsabs=1e-12,
        epsrel=1e-12,
    )  # fmt: skip
    assert love_square(1.3, -0.4, a, b) == pytest.approx(ref, rel=1e-10)


@pytest.mark.parametrize(("n", "h"), [(7, 0.3), (12, 0.3), ((9, 4), (0.1, 0.4))])
def test_fft_application_equals_dense_sum(n, h):
    # The kernel summed directly (dense() reads it at the absolute offsets, the FFT at signed
    # ones: Love's formula is even, so only round-off separates them, 1e-12 relative).
    op = FreeFFTOperator(n, h, 1.3)
    q = np.random.default_rng(op.nx).standard_normal(op.size)
    dense = op.dense()
    ref = dense @ q
    assert np.max(np.abs(op.apply(q) - ref)) < 1e-12 * np.max(np.abs(ref))
    # reciprocity: symmetric, and positive definite (the elastic energy is positive)
    assert np.max(np.abs(dense - dense.T)) < 1e-14 * np.max(dense)
    assert np.linalg.eigvalsh(dense)[0] > 0.0


def test_hertz_pressure_reproduces_the_hertz_displacement():
    # P = sqrt(1 - r^2/a^2) gives int P dA/|x - x'| = (pi^2 / 4a)(2a^2 - r^2) inside the disc.
    # Piecewise-constant cells cut the square-root edge: the error falls like h^1.3 (3.6e-3,
    # 1.5e-3, 6.0e-4 of the peak at h = 0.1, 0.05, 0.025); 2.5e-3 at h = 0.05 leaves a margin.
    a, h = 1.0, 0.05
    op = FreeFFTOperator(round(2.4 / h), h, 1.0)
    xx, yy = op.coordinates()
    r2 = xx**2 + yy**2
    u = op.influence(np.sqrt(np.clip(1.0 - r2 / a**2, 0.0, None)))
    exact = math.pi**2 / (4 * a) * (2 * a**2 - r2)
    inside = r2 < a**2
    assert np.max(np.abs(u - exact)[inside]) < 2.5e-3 * exact.max()


def test_padding_is_free_space_not_periodic():
    # A point force's displacement at the far corner equals coef / r: no periodic image adds to it.
    n, h = 16, 0.5
    op = FreeFFTOperator(n, h, 1.0)
    q = np.zeros((n, n))
    q[0, 0] = 1.0
    u = op.apply(q)
    r = math.hypot(*(op.x[-1] - op.x[0],) * 2)
    # far field of a uniform square: 1/r up to O((h/r)^2) (relative 1e-4 here)
    assert u[-1, -1] == pytest.approx(op.coef / r, rel=1e-3)


# --- linear algebra and stability ------------------------------------------------------------------


def _small_system(w_scale, n=10, h=0.4, mu=1.0, w_mean=0.0):
    op = FreeFFTOperator(n, h, mu)
    g0 = np.full(n * n, 2.0)
    s = System2D(op, g0, lanczos_steps=n * n)
    cf = op.dense()
    stiff = np.linalg.inv(cf)
    stiff = 0.5 * (stiff + stiff.T)
    rng = np.random.default_rng(1)
    w = (w_mean + w_scale * rng.uniform(-1.0, 1.0, n * n)) * op.area
    return s, stiff, w


def test_preconditioned_cg_solves_the_hessian_system():
    # With C_f as preconditioner CG solves (S + W) du = b without forming S; dq is S du.
    # a contact-like W: mostly stiff (P' ~ 6 at H = 1), partly attractive (P' >= -0.47)
    s, stiff, w = _small_system(6.5, w_mean=6.0)
    assert np.linalg.eigvalsh(stiff + np.diag(w))[0] > 0
    b = np.random.default_rng(2).standard_normal(s.n)
    du, dq, neg = s.solve(w, b, rtol=1e-12)
    ref = np.linalg.solve(stiff + np.diag(w), b)
    assert not neg
    assert np.max(np.abs(du - ref)) < 1e-8 * np.max(np.abs(ref))
    assert np.max(np.abs(dq - stiff @ ref)) < 1e-7 * np.max(np.abs(stiff @ ref))


def test_contact_preconditioner_solves_the_same_system_in_fewer_iterations(monkeypatch):
    # A contact patch of stiff springs (w C_ii ~ 10 over a third of the cells, the rest weakly
    # attractive) on a 16^2 grid: CG preconditioned with C_f plus the patch's springs (Woodbury)
    # solves (S + W) du = b as the dense solve does, to the CG tolerance, in fewer iterations than
    # C_f alone.  Measured: 9 against 38 iterations at rtol 1e-10 (60 stiff cells); the bound
    # 0.5x leaves margin.
    n = 16
    s, stiff, w = _small_system(0.1, n=n, h=0.3)
    xx, yy = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    patch = ((xx - 7.5) ** 2 + (yy - 7.5) ** 2 < 20.0).ravel()
    w = np.where(patch, 10.0 / s._c_self, w)
    b = np.random.default_rng(3).standard_normal(s.n)
    ref = np.linalg.solve(stiff + np.diag(w), b)
    counts = {}
    monkeypatch.setattr(system2d, "PRECOND_BLOCKS", False)
    for name, max_cells in (("contact", s.n), ("plain", 0)):
        monkeypatch.setattr(system2d, "PRECOND_MAX_CELLS", max_cells)
        fresh = System2D(s.op, s.g0)
        du, dq, neg = fresh.solve(w, b, rtol=1e-10)
        assert not neg
        assert (fresh._pre is not None) == (name == "contact")
        assert np.max(np.abs(du - ref)) < 1e-7 * np.max(np.abs(ref))
        assert np.max(np.abs(dq - stiff @ du)) < 1e-7 * np.max(np.abs(stiff @ du))
        counts[name] = fresh.n_cg
    assert counts["contact"] < 0.5 * counts["plain"], counts


@pytest.mark.parametrize("mirror", [False, True])
def test_block_preconditioner_is_the_inverse_of_stiffness_plus_block_springs(monkeypatch, mirror):
    # A contact patch too large for the cell springs (PRECOND_MAX_CELLS lowered to 40) on a grid
    # of rectangular cells, whole or its mirror quarter: the springs go on blocks of cells.  The
    # preconditioner is exactly M^-1, M = S + Z D Z^T (dense inverse: round-off, 1e-9 of the
    # largest entry at this conditioning), positive definite; CG with it solves (S + W) du = b
    # as the dense solve does, in fewer iterations than C_f alone (measured 37 against 48 on
    # the whole grid, 22 against 39 on the quarter, at rtol 1e-10; on another host of the same
    # class, 2026-12-24 17:40 UTC, 37 against 46 and 22 against 39: the plain count moves by a
    # few iterations with the round-off of the FFTs at rtol 1e-10; bound 0.85x, well below the
    # 1.0x of a preconditioner that does not help).
    from solver.substrate.blocks2d import block_sums
    from solver.substrate.mirror2d import MirrorFFTOperator

    shape, cell = (32, 16), (0.08, 0.2)
    op = (MirrorFFTOperator if mirror else FreeFFTOperator)(shape, cell, 1.0)
    lx, ly = op.lattice
    sysm = System2D(op, np.full(op.size, 2.0))
    cf = op.dense()
    stiff = np.linalg.inv(cf)
    stiff = 0.5 * (stiff + stiff.T)
    xx, yy = np.meshgrid(np.arange(lx), np.arange(ly), indexing="ij")
    c = (0.0, 0.0) if mirror else (0.5 * (lx - 1), 0.5 * (ly - 1))
    patch = (((xx - c[0]) * cell[0]) ** 2 + ((yy - c[1]) * cell[1]) ** 2 < 0.8).ravel()
    rng = np.random.default_rng(4)
    w = np.where(patch, 10.0 / sysm._c_self, 0.1 * rng.uniform(-1.0, 1.0, op.size) * op.area)
    assert np.count_nonzero(patch) > 40
    monkeypatch.setattr(system2d, "PRECOND_MAX_CELLS", 40)
    pre = sysm._contact_preconditioner(w)
    assert isinstance(pre, system2d._BlockSprings) and pre.bx * pre.by > 1
    z = np.zeros((op.size, pre.cells.size))  # Z on the kept blocks, and D
    for k in range(pre.cells.size):
        z[:, k] = pre.spread(np.eye(pre.cells.size)[k], op.size)
    d = 1.0 / block_sums(1.0 / np.abs(w), op.lattice, pre.bx, pre.by)[pre.cells]
    m = stiff + z @ np.diag(d) @ z.T
    assert np.linalg.eigvalsh(m)[0] > 0.0
    r = rng.standard_normal(op.size)
    got, s_got = sysm._precondition(r, pre)
    want = np.linalg.solve(m, r)
    assert np.max(np.abs(got - want)) < 1e-9 * np.max(np.abs(want))
    assert np.max(np.abs(s_got - stiff @ want)) < 1e-9 * np.max(np.abs(r))
    b = rng.standard_normal(op.size)
    ref = np.linalg.solve(stiff + np.diag(w), b)
    counts = {}
    for name, blocks in (("blocks", True), ("plain", False)):
        monkeypatch.setattr(system2d, "PRECOND_BLOCKS", blocks)
        fresh = System2D(op, sysm.g0)
        du, _dq, neg = fresh.solve(w, b, rtol=1e-10)
        assert not neg
        assert np.max(np.abs(du - ref)) < 1e-7 * np.max(np.abs(ref))
        counts[name] = fresh.n_cg
    assert counts["blocks"] < 0.85 * counts["plain"], counts


def test_stability_checks_agree_with_dense_eigenvalues():
    # Lanczos on J = I + C_f W (S-inner product) gives the lowest eigenvalue of
    # (S + W) v = lambda S v; a negative one means an unstable state, and CG reports the
    # negative curvature.  Scan W through the loss of definiteness (lowest eigenvalue of S + W:
    # 0.016, 0.0015, -0.041, -0.63 for these scales).
    for scale in (0.1, 0.5, 1.0, 5.0):
        s, stiff, w = _small_system(scale)
        dense = np.linalg.eigvals(np.eye(s.n) + s.op.dense() @ np.diag(w)).real.min()
        lam, _ = s.lowest_eigenvalue(w / s.area)
        assert lam == pytest.approx(dense, abs=1e-8 * max(1.0, abs(dense)))
        pd = np.linalg.eigvalsh(stiff + np.diag(w))[0] > 0
        assert (lam > 0) == pd
        if not pd:
            _, _, neg = s.solve(w, np.ones(s.n), rtol=1e-14)
            assert neg, "CG must meet the negative curvature"


# slow (issue 31, the default suite's time on 2 cores: 2.3 s; CI runs -m slow too)
@pytest.mark.slow
def test_newton_refuses_a_saddle_that_energy_descent_leaves():
    # Smooth sphere mu = 1 on a coarse grid, between jump-in and jump-out: Newton from the
    # midpoint of the two stable states fails (the CG/Lanczos checks), descent ends on a minimum.
    scene = Scene(0.0, 0.0, 1.0, delta_max=0.3)
    grid = Grid2D.choose(scene, Settings(grid_h=0.3))
    s = System2D.build(Scene2D(scene), grid)
    r = cached(scene, model="2d", grid_h=0.3)
    j_in = next(j for j in r.jumps if j.direction == "approach")
    j_out = next(j for j in r.jumps if j.direction == "retraction")
    d = 0.5 * (j_in.d + j_out.d)
    far = s.minimize(np.zeros(s.n), d, 1e-8, 500)
    # the contact state: descend from a guess that closes the gap to H = 1 inside rho < 1 (its
    # unknown, the nodal force S u, from C_f q = u by CG on the positive definite C_f)
    u_guess = far.u + np.clip(far.h - 1.0, 0.0, None) * (s.rc < 1.0)
    cf = LinearOperator((s.n, s.n), matvec=s.op.apply, dtype=float)
    q_guess, info = cg(cf, u_guess, rtol=1e-10, maxiter=2000)
    assert info == 0
    near = s.minimize(q_guess, d, 1e-8, 500)
    assert abs(near.force - far.force) > 0.05, "two stable states coexist at this D"
    # Both are minima by a check independent of the solver's (the M-matrix test or Lanczos):
    # the dense Hessian S + diag(A P') on this 33^2 grid (1089 unknowns, half a second) has a
    # positive lowest eigenvalue (measured 2.2e-3 and 2.1e-3: small, the soft far-field modes).
    cf_dense = s.op.dense()
    stiff = np.linalg.inv(0.5 * (cf_dense + cf_dense.T))
    for st in (far, near):
        hess = stiff + np.diag(s.area * st.dp)
        assert np.linalg.eigvalsh(0.5 * (hess + hess.T))[0] > 0.0
        if math.isnan(st.min_eig):
            # NaN means the M-matrix test on the tangent certified the state without Lanczos
            w = s.area * st.dp
            assert s.certified(w, s.tangent(st))
        else:
            # Lanczos's value is the lowest Ritz value of (S + W) v = lambda S v, i.e. of
            # I + C_f W: an upper bound of the dense lowest eigenvalue (Rayleigh-Ritz), and the
            # check stops once its residual bound is below LANCZOS_SETTLED of it, so it lies
            # within a factor 1 / (1 - LANCZOS_SETTLED) of that eigenvalue.
            dense = np.linalg.eigvals(np.eye(s.n) + cf_dense @ np.diag(s.area * st.dp)).real.min()
            assert dense * (1.0 - 1e-9) <= st.min_eig <= dense / (1.0 - LANCZOS_SETTLED)
    # Plain Newton from between the two branches meets the saddle's negative curvature and is
    # refused for that reason (CG's negative curvature, or Lanczos on the converged state), not
    # for running out of iterations or closing a gap.
    with pytest.raises(NotConverged, match=r"Hessian indefinite|unstable state"):
        s.newton(0.5 * (far.x + near.x), d, 1e-8, 200)


def test_bounded_newton_gives_up_only_on_states_out_of_bounds():
    # System2D.newton(bounds=...) may give up early, but only where the converged state would
    # lie out of bounds: bounds around the state Newton converges to leave it unchanged (the
    # same state), bounds it cannot meet end it with code off_branch before it
    # converges (fewer operator applications than the unbounded solve).
    scene = Scene(0.0, 0.0, 1.0, delta_max=0.3)
    s = System2D.build(Scene2D(scene), Grid2D.choose(scene, Settings(grid_h=0.3)))
    d = -1.5
    free = s.minimize(np.zeros(s.n), d, 1e-9, 500)  # separated, close to the jump-in
    x0 = free.x
    n0 = s.n_apply
    ref = s.newton(x0, d - 0.05, 1e-9, 50)
    cost = s.n_apply - n0
    # within bounds, and as tight as 1e-4 around the answer: the same state, to 10x Newton's
    # tolerance (the guard only reads the iterates; the system's kept contact preconditioner
    # makes the second solve's round-off differ).  Its first update moves u by 0.065 and ends
    # 0.024 from the answer: a guard that trusted a rate before two updates gave up there.
    same = s.newton(x0, d - 0.05, 1e-9, 50, bounds=[(ref.u, 1e-4), (free.u, 10.0)])
    assert np.max(np.abs(same.u - ref.u)) < 1e-8
    # out of bounds by far more than Newton's last updates: refused, and sooner
    n0 = s.n_apply
    with pytest.raises(NotConverged) as err:
        s.newton(x0, d - 0.05, 1e-9, 50, bounds=[(ref.u + 1e-2, 1e-3)])
    assert err.value.code == status.OFF_BRANCH
    assert s.n_apply - n0 < cost


def test_the_followers_early_refusals_change_no_decision(monkeypatch):
    # The path follower passes its branch and step tests to the 2D Newton as bounds; the run
    # with them takes the same steps to the same states as the run without (F_c, W_d bitwise,
    # the step count), with fewer operator applications: straight ripples at mu = 1 on the
    # automatic grid (58 x 50 cells), whose path refuses steps for both reasons (measured: 8
    # for the step test, 5 off the branch).
    scene = {"xi1": 6.0615, "xi2": 0.2, "mu": 1.0, "surface": "waviness"}
    fired = []
    newton = System2D.newton

    def counted(self, *a, bounds=None, **kw):
        try:
            return newton(self, *a, bounds=bounds, **kw)
        except NotConverged as exc:
            fired.append(exc.code)
            raise

    monkeypatch.setattr(System2D, "newton", counted)
    guarded = run_point(scene)
    assert fired.count(status.OFF_BRANCH) > 0  # the bounds were used

    def ignore_bounds(self, *a, bounds=None, **kw):
        return newton(self, *a, **kw)

    monkeypatch.setattr(System2D, "newton", ignore_bounds)
    plain = run_point(scene)
    assert plain.converged and guarded.converged
    assert plain.n_steps == guarded.n_steps and plain.n_jumps == guarded.n_jumps
    # The accepted states agree to Newton's tolerance, not bitwise: the contact preconditioner
    # kept from a refused solve serves later ones, and the refused solves end elsewhere.
    assert guarded.pull_off_force == pytest.approx(plain.pull_off_force, rel=1e-8)
    assert guarded.dissipated_energy == pytest.approx(plain.dissipated_energy, rel=1e-5)
    assert guarded.resolution["n_fft"] < plain.resolution["n_fft"]


def test_every_recorded_2d_state_is_a_stable_minimum(monkeypatch):
    # Independent of the solver's checks (CG curvature, bound, Lanczos): the dense Hessian
    # S + diag(A P') of every recorded state on a small grid is positive definite.  The coarse
    # grid (h = 0.5, two thirds of a cohesive zone) makes the edge snap cell by cell: many small
    # folds, each a chance to accept a saddle.
    import solver.path.follower as path

    seen = []
    orig = path.PathFollower._record

    def record(self, track, st, direction):
        if not hasattr(self.sys, "_stiff"):
            cf = self.sys.op.dense()
            self.sys._stiff = np.linalg.inv(0.5 * (cf + cf.T))
        hess = self.sys._stiff + np.diag(self.sys.area * st.dp)
        seen.append(np.linalg.eigvalsh(0.5 * (hess + hess.T))[0])
        return orig(self, track, st, direction)

    monkeypatch.setattr(path.PathFollower, "_record", record)
    r = run_point(
        Scene(0.0, 0.0, 1.0, delta_max=0.3), Settings(model="2d", grid_n=15, grid_h=0.5, d_d=0.1)
    )
    assert r.converged and len(seen) == r.n_steps and r.n_jumps >= 2
    assert min(seen) > 0.0


# --- against the radial solver -------------------------------------------------------------------


def test_smooth_sphere_pull_off_matches_the_radial_solver():
    # mu = 1, coarse grid h = 0.3 (2.5 cells per cohesive zone): the 2D F_c is -0.33% off the
    # radial solver's (measured; it falls to -0.05% at h = 0.12, slow test below).  The bound 0.5%
    # is that discretization error of the cell-by-cell edge plus the radial run's own 0.1%.
    scene = Scene(0.0, 0.0, 1.0, delta_max=0.3)
    ax = cached(scene)
    r2 = cached(scene, model="2d", grid_h=0.3)
    assert ax.model == "axisym" and r2.model == "2d" and r2.converged
    assert r2.pull_off_force == pytest.approx(ax.pull_off_force, rel=5e-3)
    assert {j.direction for j in r2.jumps} == {"approach", "retraction"}
    assert r2.resolution["grid_n"] ** 2 == r2.resolution["n_nodes"]


def test_energy_balance_on_the_2d_branches():
    # dPi/dD = (9 pi / 8) F along a stable branch (far field included): trapezoid over the
    # recorded states, error ~ dD^2 F'' per step.
    r = cached(Scene(0.0, 0.0, 1.0, delta_max=0.3), model="2d", grid_h=0.3)
    k = 9.0 * np.pi / 8.0
    br = r.approach
    cut = int(np.flatnonzero(br.d == next(j.d for j in r.jumps if j.direction == "approach"))[0])
    d, f, e = br.d[:cut], br.force[:cut], br.energy[:cut]
    assert e[-1] - e[0] == pytest.approx(k * np.trapezoid(f, d), rel=2e-3, abs=1e-5)


# --- anisotropic scenes --------------------------------------------------------------------------


def _deep_contact(scene2d, h=0.15, delta=0.6):
    scene = scene2d.scene.with_(delta_max=delta)
    s2 = Scene2D(scene, scene2d.surface, scene2d.offset)
    grid = Grid2D.choose(scene, Settings(grid_h=h), *s2.length_scales())
    s = System2D.build(s2, grid)
    # walk in by energy descents (jump-in included): each start keeps every gap open
    x = np.zeros(s.n)
    for d in np.linspace(float(s.g0.min()) - 1.5, scene.d_max, 7):
        st = s.minimize(x, d, 1e-8, 800)
        x = st.x
    return s, st


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_waviness_elongates_the_contact(sign):
    # U = -A_hat (1 - cos K X): the gap's curvature along X is 1 + A_hat K^2 (1.90 and 0.10 for
    # A_hat = +-0.31, K = 1.70) against 1 along Y.  On a crest line (A_hat > 0) the contact is
    # narrower across the waves, i.e. it spreads along the crest (Y); over a trough line the
    # neighbouring crests (2 |A_hat| higher at X = +-1.85) stop it across the waves, so the
    # elongation along X is weaker.  Measured at h = 0.15 and delta = 0.6: Y/X = 1.17 and 0.93
    # (adhesion rounds the contact; Hertz ellipses would be more eccentric).  Each extent is
    # quantized by a cell (~4%): require 10% and 5%.
    scene = Scene(seed_case("A2").xi1, sign * 0.2, 1.0)
    s, st = _deep_contact(Scene2D.waviness(scene))
    ex, ey = s.contact_extents(st.h)
    if sign > 0:
        assert ey > 1.1 * ex
    else:
        assert ex > 1.05 * ey


def test_waviness_reduces_to_the_smooth_sphere():
    # As the amplitude goes to 0 the 2D waviness force at fixed D tends to the 2D smooth sphere's
    # linearly in A_hat (measured 0.040, 0.011, 0.003 at xi2 = 0.08, 0.02, 0.005), and that one
    # agrees with the radial solver within the grid's discretization (measured 0.2%; 1% allowed:
    # contact counted cell by cell at h = 0.2).
    base = Scene(seed_case("A2").xi1, 0.0, 1.0)
    forces = []
    for xi2 in (0.04, 0.01, 0.0):
        _s, st = _deep_contact(Scene2D.waviness(base.with_(xi2=xi2)), h=0.2)
        forces.append(st.force)
    diffs = [abs(f - forces[-1]) for f in forces[:-1]]
    assert diffs[1] < 0.4 * diffs[0]  # ~ linear: a quarter of the amplitude, a quarter off
    # radial solver at the same D, walked in the same way
    from solver.substrate.axisym import AxisymOperator, radial_mesh
    from solver.surface import initial_gap
    from solver.system.axisym import AxisymSystem

    sc = base.with_(delta_max=0.6)
    op = AxisymOperator.build(radial_mesh(0.05, 6.0, 30.0), 1.0)
    ax = AxisymSystem(op, initial_gap(sc, op.rho))
    u = np.zeros(op.n)
    for d in np.linspace(GAP_OFFSET - 1.5, sc.d_max, 7):
        st = ax.minimize(u, d, 1e-9, 500)
        u = st.u
    assert forces[-1] == pytest.approx(st.force, rel=1e-2)


def test_offset_sphere_is_mirror_symmetric():
    # Concentric ripples with the sphere off-centre by +X or -X: mirror images, equal forces.
    # The mirror symmetry is exact on any grid centred on the sphere, so a coarse one (21^2 at
    # h = 0.5, 0.4 s) tests it as well as a fine one (35^2 at h = 0.3 took 10 s for the same
    # check: issue 31's suite time); the solves stop at 1e-9, hence rel 1e-6.
    scene = seed_case("A2").with_(delta_max=0.3)
    f = []
    for ox in (0.8, -0.8):
        s2 = Scene2D(scene, "concentric", (ox, 0.0))
        grid = Grid2D.choose(scene, Settings(grid_h=0.5))
        s = System2D.build(s2, grid)
        f.append(s.minimize(np.zeros(s.n), 0.5, 1e-9, 500).force)
    assert f[0] == pytest.approx(f[1], rel=1e-6)


def test_height_map_interpolates_the_surface():
    # A concentric ripple sampled at spacing 0.02 and interpolated bilinearly onto cells: error
    # ~ (spacing K)^2 A_hat / 8 ~ 2e-5; in physical units the same map normalizes identically.
    scene = seed_case("A2")
    sp = 0.02
    ax = (np.arange(801) - 400) * sp
    xx, yy = np.meshgrid(ax, ax, indexing="ij")
    ref = Scene2D(scene)
    hmap = ref.surface_height(xx, yy)
    s2 = Scene2D(Scene(0.0, 0.0, scene.mu), "height_map", height_map=hmap, map_spacing=sp)
    pts = np.random.default_rng(0).uniform(-7.0, 7.0, (2, 500))
    assert np.max(np.abs(s2.surface_height(*pts) - ref.surface_height(*pts))) < 1e-4
    ph = PhysicalScene(1e-6, 1e9, 0.05, 1e-9)  # mu = 1.36
    scale = math.sqrt(ph.radius_m * ph.spacing_m)
    s3 = Scene2D(
        Scene(0.0, 0.0, ph.mu), "height_map", height_map=hmap * ph.spacing_m,
        map_spacing=sp * scale, map_units="physical", physical=ph,
    )  # fmt: skip
    assert np.allclose(s3.surface_height(*pts), s2.surface_height(*pts), atol=1e-12)
    assert not s2.map_covers(9.0) and s2.map_covers(7.0)


# --- model choice, settings, validation ----------------------------------------------------------


def test_scene_decides_the_model():
    sc = seed_case("A2")
    assert choose_model(Scene2D(sc), Settings())[0] == "axisym"
    assert choose_model(Scene2D(sc), Settings(model="2d"))[0] == "2d"
    assert choose_model(Scene2D(sc, offset=(0.5, 0.0)), Settings())[0] == "2d"
    m, why = choose_model(Scene2D.waviness(sc), Settings())
    assert m == "2d" and "waviness" in why
    # zero amplitude waviness is the smooth sphere: axisymmetric
    assert choose_model(Scene2D.waviness(sc.smooth()), Settings())[0] == "axisym"
    with pytest.raises(ValueError, match="model = 'axisym' cannot run"):
        run_point(Scene2D.waviness(sc), Settings(model="axisym"))


def test_settings_round_trip_and_validation():
    s = Settings(model="2d", grid_n=32, grid_h=0.2)
    assert Settings.from_dict(s.to_dict()) == s
    assert s.refined(2.0).grid_n == 64 and s.refined(2.0).grid_h == pytest.approx(0.1)
    with pytest.raises(ValueError, match="model"):
        Settings(model="3d")
    with pytest.raises(ValueError, match="grid_h"):
        Settings(grid_h=-1.0)
    with pytest.raises(ValueError, match="grid_n"):
        Settings(grid_n=2)


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"surface": "spiral"}, "surface"),
        ({"offset": (200.0, 0.0)}, "offset_x"),
        ({"surface": "height_map"}, "height_map"),
        ({"surface": "height_map", "height_map": np.zeros((4, 4))}, "map_spacing"),
        ({"surface": "height_map", "height_map": np.zeros(4), "map_spacing": 1.0}, "height_map"),
        (
            {"surface": "height_map", "height_map": np.zeros((4, 4)), "map_spacing": 1.0,
             "map_units": "physical"},
            "physical",
        ),
    ],
)  # fmt: skip
def test_bad_surface_names_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        Scene2D(Scene(1.0, 0.1, 1.0), **kw)


def test_grid_cap_and_under_resolution_are_flagged():
    # A3 at mu = 2.2 wants h = 0.046 over a ~19 wide square: more than a 64-cell grid
    g = Grid2D.choose(seed_case("A3"), Settings(max_grid_n=64))
    codes = [w.code for w in g.warnings]
    assert g.n == 63 and status.GRID_CAPPED in codes  # odd: a cell on the axis
    assert status.UNDER_RESOLVED_ZONE in codes
    r = run_point(Scene2D.waviness(seed_case("A3")), Settings(grid_n=300, max_grid_n=256))
    assert r.status == "failed" and r.code == status.TOO_LARGE and r.model == "2d"
    assert "max_grid_n" in r.message  # the message names the setting to change


def test_cli_runs_a_waviness_scene_in_2d(capsys, tmp_path):
    argv = ["run", "--xi1", "3.27", "--xi2", "0.05", "--mu", "1", "--surface", "waviness",
            "--grid-n", "20", "--delta-max", "0.1", "--d-d", "0.15", "--json"]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "2d" and "waviness" in out["model_reason"]
    assert out["resolution"]["grid_n"] == 20
    assert main([*argv[:-3], "--model", "axisym", "--json"]) == 2
    assert "cannot run" in capsys.readouterr().err
    # a height map file goes to the 2D solver too
    f = tmp_path / "map.npy"
    np.save(f, np.zeros((50, 50)))
    argv = ["run", "--mu", "1", "--height-map", str(f), "--map-spacing", "0.5", "--grid-n", "16",
            "--delta-max", "0.1", "--d-d", "0.15", "--json"]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "2d" and out["resolution"]["surface"] == "height_map"


# --- convergence to the radial solver (slow) -----------------------------------------------------


def _sequence(scene, hs):
    """2D runs on grids ``hs`` against the radial solver refined 2x; relative errors of F_c, W_d."""
    ref = cached(scene, refine=2.0)
    out = []
    for h in hs:
        r = cached(scene, model="2d", grid_h=h)
        assert r.converged, r.message
        ef = r.pull_off_force / ref.pull_off_force - 1.0
        ew = r.dissipated_energy / ref.dissipated_energy - 1.0
        print(f"{scene.label or 'smooth'} h = {h}: n = {r.resolution['grid_n']}, F_c = "
              f"{r.pull_off_force:.5f} ({ef:+.2e}), W_d = {r.dissipated_energy:.5f} ({ew:+.2e}), "
              f"{r.wall_time_s:.0f} s")  # fmt: skip
        out.append((abs(ef), abs(ew)))
    return out


@pytest.mark.slow
def test_seed_case_a2_agrees_with_the_radial_solver_and_converges():
    # 2D F_c and W_d against the radial solver refined 2x on grids h = 0.36 .. 0.12 (the automatic
    # one), and the F_c disagreement shrinks as the grid is refined.  Measured F_c: +0.9%,
    # +0.024%, -0.037%, -0.019%: below h = 0.24 it sits at the radial reference's own level, so
    # the bound at the finest grid is that level, 0.1% (the radial refine-2 F_c is within 4e-5 of
    # refine 3; the claim is 0.1%).  W_d (measured -0.2% from h = 0.24 on): 0.5%, the radial W_d's
    # own refine-2-to-3 change (0.14%) plus the 2D grid's measured 0.2%, with a margin.
    errs = _sequence(seed_case("A2"), (0.36, 0.24, 0.16, 0.12))
    assert errs[-1][0] < 1e-3 and errs[-1][1] < 5e-3
    assert errs[-1][0] < 0.1 * errs[0][0]


def _fold_share(r) -> float:
    """The share of ``r``'s W_d that the jumps' locations leave open: a fold is found between
    the last stable state (``d_before``) and the first D past it (one ``d_min_step`` apart), and
    the loop's area there is known to that strip, ``|delta - delta_before| |F_after - F_before|``
    per jump (units 3 pi w c_r^2, as W_d)."""
    strip = sum(
        abs(j.delta - d_to_delta(j.d_before, r.mu)) * abs(j.force_after - j.force_before)
        for j in r.jumps
    )
    return strip / abs(r.dissipated_energy)


@pytest.mark.slow
def test_smooth_sphere_2d_converges_to_the_radial_solver():
    # measured F_c: -0.33%, -0.047%, -0.057% at h = 0.3, 0.2, 0.12; W_d -2.9%, -1.2%, -1.1%.
    # At the finest grid: F_c within 0.1% (the radial reference's own level, as for A2).  W_d:
    # the loop at mu = 1 is small (0.0072), and its two jumps are folds found to one d_min_step
    # (9.4e-4 eps), whose strips of the loop are 1.5% of it at h = 0.12 (_fold_share; the
    # jump-in's alone ~0.8%): W_d takes one of two values 0.73% apart as the domain side changes
    # (h = 0.16: -0.5% or -1.2% over sides 10.1-12.6, not monotone in the side: the jump-in falls
    # one step earlier or later).  So W_d within 0.6% (the grid's error at h = 0.12 on the fold's
    # better side, -0.39%, with a margin) plus those strips.
    errs = _sequence(Scene(0.0, 0.0, 1.0), (0.3, 0.2, 0.12))
    assert errs[-1][0] < 1e-3 and errs[-1][0] < errs[0][0]
    fine = cached(Scene(0.0, 0.0, 1.0), model="2d", grid_h=0.12)
    assert errs[-1][1] < 6e-3 + _fold_share(fine)


#: A rippled scene in partial contact that a small grid resolves: xi1 = 5 (wavelength 2.41, 10
#: cells at h = 0.24), xi2 = 0.6, mu = 1, delta_max = 0.6.  (13) holds, yet the troughs stay open:
#: the radial solver's contact fraction at delta_max is 0.59 (the 2D's 0.49-0.54 counts cells).
PARTIAL = Scene(5.0, 0.6, 1.0, delta_max=0.6)


def _partial_contact_check(h, tol_fc, tol_wd):
    ref = cached(PARTIAL, refine=2.0)
    r = cached(PARTIAL, model="2d", grid_h=h)
    assert ref.converged and r.converged and r.model == "2d"
    for res in (ref, r):  # the point of the scene: the troughs out of contact at delta_max
        assert contact_fraction_at_max(res) < 0.9
    assert r.pull_off_force == pytest.approx(ref.pull_off_force, rel=tol_fc)
    assert r.dissipated_energy == pytest.approx(ref.dissipated_energy, rel=tol_wd)


#: Straight ripples, the bench's scene (bench_2d.py --straight-mu 1) at a smaller preload (a
#: smaller contact: a 43^2 automatic grid).
STRAIGHT = Scene2D.waviness(Scene(3.27, 0.2, 1.0, delta_max=0.3))


def _like(x: float, n: int) -> int:
    """The cell count near ``x`` with the parity of ``n`` (a centred sphere on straight ripples
    runs on the quarter of an even grid; an odd one would be another discretization)."""
    return int(x) // 2 * 2 + n % 2


#: Short straight ripples (wavelength 0.99: 10 cells across at hx = 0.099) at a small preload:
#: the automatic grid's cells are rectangles, 0.099 across the crests by the cohesive zone's
#: resolution (the 0.24 cap at mu = 1) along them.
SHORT = Scene2D.waviness(Scene(12.2, 0.4, 1.0, delta_max=0.3))


# slow (the default suite's time): a convergence check, two 2D cycles (7 s)
@pytest.mark.slow
def test_rectangular_cells_agree_with_square_ones_on_short_ripples():
    # The same domain and the same side across the crests, rectangles against squares: the
    # contact's resolution along the crests is the cohesive zone's (3 cells per zone, as any
    # grid), so F_c moves by the grid's own error along Y.  Measured at delta_max 1 (122 x 52
    # against 122^2): -0.045%; 24.66 / 50 at mu = 1 and 1.5: -0.005% to -0.04%
    # (benchmarks/bench_2d.py --cells); 0.3% is the 2D grid's F_c budget against the radial
    # solver (tests above) with a margin.  The rectangles are the fewer cells by the aspect.
    r = cached(SHORT)
    res = r.resolution
    assert res["grid_hy"] > 2.0 * res["grid_h"] and res["grid_ny"] < res["grid_n"] / 2
    sq = cached(SHORT, grid_h=res["grid_h"], grid_n=res["grid_n"])
    assert sq.resolution["grid_ny"] == sq.resolution["grid_n"] == res["grid_n"]
    assert r.converged and sq.converged
    assert r.pull_off_force == pytest.approx(sq.pull_off_force, rel=3e-3)


# slow (issue 31, the default suite's time): a convergence check, two 2D cycles (9 s)
@pytest.mark.slow
def test_straight_ripples_converged_in_the_domain():
    # The automatic grid against one 1.5x larger at the same h: the domain holds the contact
    # and its force range.  Measured F_c -0.02% (W_d +1.2%: the small loop, 0.0025, sums two
    # nearly equal curves), on even grids (44^2 and 66^2, the mirror-symmetric quarter; -0.02%
    # and +1.1% on odd ones before it); 0.1% and 3% leave a margin.
    r = cached(STRAIGHT)
    n = r.resolution["grid_n"]
    big = cached(STRAIGHT, grid_h=r.resolution["grid_h"], grid_n=_like(1.5 * n, n))
    assert r.converged and big.converged
    assert r.pull_off_force == pytest.approx(big.pull_off_force, rel=1e-3)
    assert r.dissipated_energy == pytest.approx(big.dissipated_energy, rel=3e-2)


@pytest.mark.slow
def test_straight_ripples_converged_in_h():
    # The automatic grid (h = 0.24, 3 cells per cohesive zone) against the grid refined 2x
    # (h = 0.12, 100^2 cells, and half the displacement step): issue 26's goal is F_c within
    # 0.5%.  Measured +0.06%, W_d +0.44% (even grids, the mirror-symmetric quarter; odd ones:
    # -0.24% and -0.5%; delta_max 1: +0.06%, bench_2d.py); 0.5% and 2%.
    r = cached(STRAIGHT)
    fine = cached(STRAIGHT, refine=2.0)
    assert r.converged and fine.converged
    assert r.pull_off_force == pytest.approx(fine.pull_off_force, rel=5e-3)
    assert r.dissipated_energy == pytest.approx(fine.dissipated_energy, rel=2e-2)


# slow (issue 31, the default suite's time): a cross-check of two solvers' cycles (6.5 s)
@pytest.mark.slow
def test_partial_contact_ripple_agrees_with_the_radial_solver():
    # The automatic 2D grid (59^2 at h = 0.24: 3 cells per cohesive zone, 10 per wavelength)
    # against the radial solver refined 2x; issue 26 asks for F_c within 0.3% on a concentric
    # scene.  Measured F_c -0.13%, W_d +0.15% (F_c +0.32%, -0.13%, -0.05%, -0.06% at h = 0.3,
    # 0.24, 0.16, 0.12): the error is the grid's cell-by-cell edge on the rings.  W_d: 0.5%, the
    # h = 0.3 grid's measured error (+0.33%) with a margin.
    _partial_contact_check(0.24, 3e-3, 5e-3)


@pytest.mark.slow
def test_partial_contact_ripple_converges_to_the_radial_solver():
    # The automatic 2D grid (117^2, h = 0.12, ~15 s): F_c and W_d within 0.2%.  Two errors of
    # the same size meet here: the radial reference's own (0.1%, the convergence claim) and the
    # grid's (0.05% on A2 and the smooth sphere at this h): 0.2% is their sum with a margin.
    _partial_contact_check(0.12, 2e-3, 2e-3)


@pytest.mark.slow
@pytest.mark.skipif(
    os.environ.get("RIPPLE_EXPENSIVE", "") in ("", "0"),
    reason="~25 min on 2 cores (255^2 grid): set RIPPLE_EXPENSIVE=1 to run it",
)
def test_seed_case_a3_on_the_largest_grid():
    # A3 (mu = 2.2, wavelength 0.65) wants h = 0.046 on a side of 17: more than the 256 cap; on
    # the capped grid (255, h = 0.066: 2.9 cells per cohesive zone, 9.8 per wavelength) F_c agrees
    # with the radial solver within 2% and better than on a 101-grid (h = 0.167, lattice trapping:
    # many small jumps).  Measured: +0.8% (n = 101), -0.015% (n = 255); ~25 min on 2 cores.
    sc = seed_case("A3")
    ref = cached(sc, refine=2.0)
    coarse = cached(sc, model="2d", max_grid_n=101)
    fine = cached(sc, model="2d")
    e = [abs(r.pull_off_force / ref.pull_off_force - 1.0) for r in (coarse, fine)]
    assert fine.converged and e[1] < 0.02 and e[1] < e[0]
    assert abs(fine.dissipated_energy / ref.dissipated_energy - 1.0) < 0.02
