"""The whole equilibrium curve (solver.path.curve): through the folds, unstable branches
included, against the displacement-controlled path, the energy balance and Guduru's curve."""

import numpy as np
import pytest

from solver.params import Scene, seed_case
from solver.path.follower import schedule
from solver.path.splice import trace_from_path
from solver.path.states import RecordingFollower
from solver.path.tracer import inertia, trace
from solver.reference.guduru import guduru_delta, guduru_force, guduru_pull_off_load_control
from solver.run import run_point
from solver.settings import Settings
from solver.status import NotConverged
from solver.substrate.axisym import radial_mesh
from solver.system.axisym import AxisymSystem
from solver.threads import single_thread
from solver.units import ENERGY_PER_FD

_cache: dict = {}


def curve_and_path(scene, how="trace", **kw):
    """The path (run_point) and the curve on the path's own mesh, states kept: by continuation
    all the way (``how="trace"``) or from the path's states (``"path"``: the path run again as
    RecordingFollower on that mesh, as run_point does with branches="all")."""
    key = (repr(scene), how, tuple(sorted(kw.items())))
    if key not in _cache:
        s = Settings(**kw)
        res = s.resolve(scene)
        path = run_point(scene, s)
        system = AxisymSystem.build(scene, radial_mesh(res.d_rho, res.rho_fine, res.rho_max, 1.05))
        if how == "trace":
            tr = trace(system, res.d_start, res.d_max, res.d_d, s.tol, scene.mu, keep=True)
        else:
            follower = RecordingFollower(system, schedule(res), s, res.d_min_step, mu=scene.mu)
            with single_thread():  # (as run_point: the same rounding)
                out = follower.run()
                tr = trace_from_path(follower.runs, res.d_max, res.d_d, s.tol, scene.mu,
                                     s.max_iter, keep=True)  # fmt: skip
            # the same path as run_point's (same mesh and steps; bit-identity is checked through
            # run_point in test_branches_all_through_run_point_and_json, here the last bit of a
            # force may differ), to Newton's tolerance
            assert out.converged
            assert out.approach.force == pytest.approx(list(path.approach.force), abs=1e-9)
            assert out.retraction.force == pytest.approx(list(path.retraction.force), abs=1e-9)
            assert tr.n_path_states > 0
        _cache[key] = (path, system, tr, s)
    return _cache[key]


def test_inertia_from_the_symmetric_indefinite_factor():
    # Sylvester: the factor's block diagonal has the matrix's inertia, 2x2 pivots included
    import scipy.linalg as sl

    rng = np.random.default_rng(3)
    for n, k in ((6, 0), (30, 1), (30, 7), (80, 40)):
        q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        lam = np.concatenate([-rng.uniform(0.1, 2.0, k), rng.uniform(1e-3, 2.0, n - k)])
        a = (q * lam) @ q.T
        ldu, ipiv, info = sl.lapack.dsytrf(a, lower=1)
        assert info == 0 and inertia(ldu, ipiv) == k


@pytest.mark.parametrize("how", ["trace", "path"])
@pytest.mark.parametrize(
    "case", ["A2", *(pytest.param(c, marks=pytest.mark.slow) for c in ("A3", "A4", "smooth"))]
)
def test_curve_holds_every_state_of_the_path_and_folds_where_it_jumps(case, how):
    # Both ways of tracing (continuation all the way; the path's stable states with continuation
    # across the rest, what run_point does) must hold every state of the path and fold at its
    # jumps: from the path, a run's states not taken (the other direction's on the same branch)
    # are checked by Newton as the continuation's are.
    scene = Scene(0.0, 0.0, 1.0) if case == "smooth" else seed_case(case)
    path, system, tr, s = curve_and_path(scene, how)
    assert path.converged and tr.complete
    d, neg = np.asarray(tr.d), np.asarray(tr.n_negative)
    # Every recorded state lies on a stable stretch of the curve: Newton at its D from the
    # nearest curve state of a stable segment around that D lands on it to the solver's
    # tolerance (u to 1e-7 eps: F to ~1e-8; 1e-6 leaves room for the two corrector tolerances).
    for br in (path.approach, path.retraction):
        for di, fi in zip(br.d, br.force, strict=True):
            seg = np.flatnonzero(
                (np.minimum(d[:-1], d[1:]) <= di) & (di <= np.maximum(d[:-1], d[1:]))
                & (neg[:-1] == 0) & (neg[1:] == 0)
            )  # fmt: skip
            assert seg.size, f"no stable segment of the curve at D = {di}"
            w = (di - d[seg]) / np.where(d[seg + 1] != d[seg], d[seg + 1] - d[seg], 1.0)
            f_lin = (1 - w) * np.asarray(tr.force)[seg] + w * np.asarray(tr.force)[seg + 1]
            i = int(np.argmin(np.abs(f_lin - fi)))
            k = seg[i]
            # Newton from the segment's chord at D, else from its nearer end (a long chord
            # across a curved stretch can start it where the Hessian is indefinite)
            starts = [(1 - w[i]) * tr.u[k] + w[i] * tr.u[k + 1], tr.u[k + round(w[i])]]
            st = None
            for u0 in starts:
                try:
                    st = system.newton(u0, di, s.tol, s.max_iter)
                    break
                except NotConverged:
                    continue
            assert st is not None, f"no stable state from the curve at D = {di}"
            assert st.force == pytest.approx(fi, abs=1e-6)
    # Unstable stretches begin and end at folds (where dD/ds = 0), and each jump of the path
    # lies at one: the fold is bracketed by the jump's [d_before, d] (to the fold's location,
    # 1e-7 of a step, and the bracket's own width d_d / 64).
    folds = np.array([f[0] for f in tr.folds])
    assert len(folds) == np.count_nonzero(np.diff(neg))
    assert set(neg) <= {0, 1}
    for j in path.jumps:
        lo, hi = min(j.d, j.d_before), max(j.d, j.d_before)
        assert np.any((folds >= lo - 1e-6) & (folds <= hi + 1e-6)), (j.direction, lo, hi, folds)


def test_energy_balance_along_the_whole_curve_unstable_branches_included():
    # dPi/dD = (9 pi / 8) F at every equilibrium, stable or not: per step the energy change is the
    # trapezoid of F dD up to the rule's O(h^3) error (h the step; largest beside the folds), so
    # the summed error is O(h^2).  Halving the schedule step (and so the arc-length steps it
    # bounds) must shrink the largest error on the unstable steps by >= 3x (8x for a smooth
    # integrand) and the summed absolute error by >= 2.5x (4x); measured 6.7x and 3.1x.
    scene = seed_case("A2")
    base = Settings().resolve(scene).d_d
    out = []
    for f in (1.0, 0.5):
        c = run_point(scene, Settings(branches="all", d_d=f * base)).equilibrium
        assert c.info["complete"] and np.any(c.n_negative > 0)
        res = np.diff(c.energy) - ENERGY_PER_FD * 0.5 * (c.force[1:] + c.force[:-1]) * np.diff(c.d)
        unstable = (c.n_negative[1:] > 0) | (c.n_negative[:-1] > 0)
        assert np.max(np.abs(res)) < 1e-3 * np.sum(np.abs(np.diff(c.energy)))
        out.append((np.max(np.abs(res[unstable])), np.sum(np.abs(res))))
    assert out[1][0] < out[0][0] / 3.0
    assert out[1][1] < out[0][1] / 2.5


def test_branches_all_through_run_point_and_json():
    r = run_point(seed_case("A2"), Settings(branches="all"))
    c = r.equilibrium
    assert c is not None and c.info["complete"] and not r.warning_codes
    j = r.to_dict()["equilibrium"]
    assert {"delta", "force", "contact_radius", "stable"} <= set(j)
    assert len(j["stable"]) == len(c) and not all(j["stable"]) and any(j["stable"])
    plain = run_point(seed_case("A2"))
    assert "equilibrium" not in plain.to_dict()
    # the path that keeps its states for the curve is the path: identical records
    assert r.pull_off_force == plain.pull_off_force
    assert r.dissipated_energy == plain.dissipated_energy
    assert list(r.approach.force) == list(plain.approach.force)
    assert list(r.retraction.force) == list(plain.retraction.force)
    assert c.info["n_path_states"] > 0
    # the curve's ends: the path's separated start and the first crossing of delta_max
    assert c.d[0] == pytest.approx(r.approach.d[0], abs=1e-12)
    assert c.delta[-1] == pytest.approx(r.approach.delta[-1], abs=1e-9)
    assert c.force[-1] == pytest.approx(r.approach.force[-1], abs=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("mu", [10.0, 20.0])
def test_curve_lies_on_gudurus_folded_curve_at_the_largest_mu(mu):
    # Zero range is the limit mu -> inf; the solver reaches mu = 20 (the curve on the moving mesh
    # as the path: ~3 s at mu = 10, ~20 s at mu = 20).  The finite range's offset is measured
    # by the path's own pull-off against Guduru's (mu = 10: 0.6641 against 0.6618, 0.0023;
    # mu = 20: 0.6626, 0.0008).  Where the contact is formed (C > 0.3) and on the unstable branch
    # below F = -0.2 (above it the neck forms, where the finite range's jump-in distance sets the
    # BEM's branch apart), every state of the BEM's curve lies within 3 such offsets of Guduru's
    # folded curve (A1, A2) in the (Delta, F) plane and half of them within one (measured, formed
    # contact / unstable branch, largest: 0.0015 / 0.0020 at mu = 10, 0.00048 / 0.00073 at 20;
    # with the formed contact the path's states and issue 16's path: offsets 0.0021 and 0.00053,
    # largest 0.0013 / 0.0019 and 0.00026 / 0.00063, medians at mu = 20 0.00010 / 0.00046).
    a2 = seed_case("A2")
    scene = Scene(a2.xi1, a2.xi2, mu)
    r = run_point(scene, Settings(branches="all"))
    c = r.equilibrium
    assert c.info["complete"] and c.info["mesh"] == "adaptive" and c.info["n_remesh"] > 0
    assert c.info["n_path_states"] > 0
    assert not r.warning_codes
    # The stable stretches are the path's own states: continuation bridges only from a fold
    # until the tangent's D rate lets it meet the path (the steep stable branch next to the
    # pull-off fold).  Measured: 18 of 218 stable states by continuation at mu = 10, 155 of 554 at
    # mu = 20; before the tangent's prediction was tried at the splice, 1873 of 2214 at mu = 20.
    n_stable = int(np.count_nonzero(c.stable))
    assert n_stable - c.info["n_path_states"] < 0.5 * c.info["n_path_states"]
    # From the path's states the curve folds at each of the path's jumps: within a tenth of the
    # schedule step of the jump's bracket [d_before, d].  (The path's bracket is its smallest
    # step on its own meshes, or a jump found where a rebuilt mesh no longer holds the branch;
    # the curve's fold lies on the curve's mesh, refined also where the neck forms: two
    # discretizations, whose pull-off folds differ by O(their difference); measured: inside the
    # bracket at mu = 10; at mu = 20, where the path detaches in three jumps 0.035 apart, each
    # found by a rebuild, 0.006 to 0.040 beside them, against the step's 1.1.)
    folds = np.array([f["d"] for f in c.info["folds"]])
    tol_d = 0.1 * Settings().resolve(scene).d_d
    for j in r.jumps:
        lo, hi = min(j.d, j.d_before), max(j.d, j.d_before)
        assert np.any((folds >= lo - tol_d) & (folds <= hi + tol_d)), (j.direction, lo, hi, folds)
    offset = abs(r.pull_off_force - guduru_pull_off_load_control(scene.xi1, scene.xi2))
    cc = np.linspace(0.001, 1.8, 60000)
    gd, gf = guduru_delta(cc, scene.xi1, scene.xi2), guduru_force(cc, scene.xi1, scene.xi2)
    unstable = ~c.stable & (c.force < -0.2)
    assert np.count_nonzero(unstable) > 20
    for m in (c.contact_radius > 0.3, unstable):
        dist = np.array(
            [np.min(np.hypot(gd - x, gf - y)) for x, y in zip(c.delta[m], c.force[m], strict=True)]
        )
        assert np.max(dist) < 3.0 * offset
        assert np.median(dist) < offset
