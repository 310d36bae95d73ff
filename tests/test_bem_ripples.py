"""The seed's rippled cases through the BEM, the sign convention, and the failure flags."""

import itertools
import json
import math

import numpy as np
import pytest

from solver import status
from solver.params import Scene, seed_case
from solver.reference import guduru_pull_off_load_control
from solver.run import run_point
from solver.settings import Settings
from solver.surface import initial_gap
from study.cli import main


def case_json(name, capsys):
    assert main(["case", name, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_seed_case_a2_strengthens_and_matches_guduru(capsys):
    out = case_json("A2", capsys)
    # the command reports the library's run (same settings, same arithmetic: equal to rounding)
    assert out["pull_off_force"] == pytest.approx(run_point(seed_case("A2")).pull_off_force,
                                                  rel=1e-12)  # fmt: skip
    assert out["converged"] and out["pull_off_force"] > 0.5
    # Monotonic gap, troughs in contact: Guduru's zero-range solution holds up to the LJ law's
    # finite range at mu = 1, which only raises F_c (the smooth sphere: 0.557 against JKR's 0.5):
    # above Guduru's, by less than 5% (measured 3.4%; the value itself is pinned at 0.1% in
    # tests/test_convergence.py).
    g = guduru_pull_off_load_control(out["xi1"], out["xi2"])
    assert 1.0 < out["pull_off_force"] / g < 1.05
    for key in ("xi1", "xi2", "mu", "delta_max", "dissipated_energy", "n_jumps", "wall_time_s"):
        assert key in out


def test_seed_case_a3(capsys):
    out = case_json("A3", capsys)
    # the seed's published value 0.55, to its two printed digits (half a unit: 0.005); the
    # converged value is pinned at 0.1% in tests/test_convergence.py
    assert out["converged"] and out["pull_off_force"] == pytest.approx(0.55, abs=5e-3)


def test_seed_case_a4_weakens(capsys):
    out = case_json("A4", capsys)
    # the seed's 0.31 within 2.5% (measured +2.1%; pinned at 0.1% in tests/test_convergence.py);
    # partial contact: far below the smooth sphere's 0.53 at mu = 1.6 and Guduru's (invalid) 3.3
    assert out["converged"] and out["pull_off_force"] == pytest.approx(0.31, rel=0.025)
    assert out["pull_off_guduru"] > 3.0


def test_central_trough_is_flatter_at_the_centre():
    # g0''(0) = 1 + A k^2 R / (R ...) = 1 + 4 xi1^2 xi2 / (3 pi): case A2 is 0.013 of the sphere's
    s = seed_case("A2")
    h = 1e-4
    g = initial_gap(s, np.array([0.0, h, 2 * h]))
    curv = (g[2] - 2 * g[1] + g[0]) / h**2
    # second difference at h = 1e-4: truncation ~ h^2 g''''/12 ~ 1e-6, round-off ~ 1e-16/h^2 ~ 1e-8
    assert curv == pytest.approx(1.0 + 4 * s.xi1**2 * s.xi2 / (3 * math.pi), abs=1e-4)
    # in the seed's a's: xi1^2 xi2 = 3 pi^3 a1 / a2, so 1 + beta = 1 + 4 pi^2 a1 / a2 with
    # a1 = -0.005, a2 = 0.2 (the seed's A2): 0.013040
    assert curv == pytest.approx(1.0 + 4 * math.pi**2 * (-0.005) / 0.2, abs=1e-4)


def test_opposite_ripple_sign_weakens_case_a2():
    # With the opposite sign (a central asperity, curvature 1 + 0.987 instead of 0.013: a sharper
    # centre and the troughs next to it deeper) case A2 falls below the smooth sphere, where the
    # seed's A2 rises above it; this catches a sign error in the ripple term.
    s = seed_case("A2")
    flipped = run_point(s.with_(xi2=-s.xi2), Settings(refine=0.5))
    smooth = run_point(s.smooth(), Settings(refine=0.5))
    assert flipped.pull_off_force < smooth.pull_off_force


def test_pressures_recorded_at_requested_d_in_both_directions():
    r = run_point(seed_case("A2"), Settings(pressure_at=(-2.0, 1.0)))
    assert set(r.pressures) == {"approach@-2", "approach@1", "retraction@-2", "retraction@1"}
    # the seed: two different equilibria coexist at D = -2 (Delta = -0.54) for A2
    fa = r.approach.force[r.approach.d == -2.0][0]
    fr = r.retraction.force[r.retraction.d == -2.0][0]
    # separated (F ~ -0.2) against in contact (F ~ -0.6): a margin of 0.1 is far above the
    # solver tolerance and far below the gap between the branches
    assert fr < fa - 0.1


# --- where the method fails: flags, never silent numbers -----------------------------------------


def test_under_resolved_mesh_is_flagged():
    r = run_point(Scene(0.0, 0.0, 3.0), Settings(d_rho=0.3))
    assert status.UNDER_RESOLVED_ZONE in r.warning_codes, r.warnings


def test_ripple_under_resolved_is_flagged():
    s = seed_case("A3")
    r = run_point(s, Settings(d_rho=s.wavelength / 4))
    assert status.UNDER_RESOLVED_RIPPLE in r.warning_codes, r.warnings


def test_d_step_that_skips_folds_is_flagged():
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(d_d=1.0, bisect_levels=0))
    assert status.COARSE_STEP in r.warning_codes, r.warnings


def test_solve_that_cannot_converge_is_reported_not_stored():
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(max_iter=1, max_descent_iter=1))
    assert not r.converged and r.status == "failed" and r.code == status.NOT_CONVERGED
    assert "not converged" in r.message
    assert math.isnan(r.pull_off_force) and math.isnan(r.dissipated_energy)


def test_mesh_too_large_is_refused():
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(d_rho=0.001, max_nodes=500))
    assert r.status == "failed" and r.code == status.TOO_LARGE
    assert "max_nodes" in r.message  # the message names the setting to change


@pytest.mark.parametrize(
    "kw, name",
    [({"d_rho": 0.0}, "d_rho"), ({"refine": 100.0}, "refine"), ({"tol": float("nan")}, "tol")],
)
def test_bad_settings_name_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        Settings(**kw)


def test_bad_scene_names_the_parameter():
    with pytest.raises(
        ValueError, match=r"mu = -1 is outside the allowed range \(0, \d+(\.\d*)?\]"
    ):
        run_point({"xi1": 1.0, "xi2": 0.0, "mu": -1.0})


# The mesh convergence of the seed cases (F_c 0.1%, W_d 3%) is pinned in tests/test_convergence.py.


# --- a multi-fold rippled scene: every state a minimum, energy balance along each branch --------


def test_every_recorded_state_of_a_multi_fold_scene_is_a_stable_minimum(recorded_min_eigenvalues):
    # Independent of the solver's certificate (Cholesky of the active block with a tail bound, or
    # Perron-Frobenius): the smallest eigenvalue of the dense Hessian S + diag(A P') of every
    # recorded state is positive.  A3 at refine 0.5 (72 annuli) folds five times: the ripple
    # troughs jump in and out one by one, each fold a chance to accept a saddle.
    seen = recorded_min_eigenvalues
    r = run_point(seed_case("A3"), Settings(refine=0.5))
    assert r.converged and len(seen) == r.n_steps
    assert r.n_jumps >= 4, "a multi-fold scene"
    assert min(seen) > 0.0


def test_energy_balance_on_a_multi_fold_scene():
    # dPi/dD = (9 pi / 8) F on each stable branch between folds: the trapezoid integral of F dD
    # over the recorded states equals the energy change.  Error ~ dD^2 F'' per step: at dD = 0.01
    # 1e-4 relative holds on the smooth sphere; on A3 (12 folds at refine 0.5 with this step) the
    # ripple's larger F'' gives up to 1.1e-4 measured (a 12-state segment between two folds), so
    # 3e-4.  At each jump the energy drops.
    r = run_point(seed_case("A3"), Settings(refine=0.5, d_d=0.01))
    assert r.converged and r.n_jumps >= 4
    k = 9.0 * np.pi / 8.0
    n_segments = 0
    for direction, br in (("approach", r.approach), ("retraction", r.retraction)):
        jumps = [j for j in r.jumps if j.direction == direction]
        d, f, e = br.d, br.force, br.energy
        cuts = [0] + [int(np.flatnonzero(d == j.d)[0]) for j in jumps] + [len(d)]
        for a, b in itertools.pairwise(cuts):
            if b - a < 3:
                continue
            seg = slice(a, b)
            work = k * np.trapezoid(f[seg], d[seg])
            assert e[b - 1] - e[a] == pytest.approx(work, rel=3e-4, abs=1e-6)
            n_segments += 1
        for j in jumps:
            assert j.energy_after < j.energy_before + k * j.force_before * (j.d - j.d_before) - 1e-6
    assert n_segments >= 4
