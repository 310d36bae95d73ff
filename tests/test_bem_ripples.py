"""The seed's rippled cases through the BEM, the sign convention, and the failure flags."""

import json
import math

import numpy as np
import pytest

from solver.analytic import guduru_pull_off_load_control
from solver.params import Scene, seed_case
from solver.run import initial_gap, run_point
from solver.settings import Settings
from study.cli import main


def case_json(name, capsys):
    assert main(["case", name, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_seed_case_a2_strengthens_and_matches_guduru(capsys):
    out = case_json("A2", capsys)
    assert out["converged"] and out["pull_off_force"] > 0.5
    # monotonic gap, troughs in contact: Guduru's JKR-limit solution should hold within 5% (the LJ
    # law at mu = 1 is not the JKR limit; the smooth sphere sits 11% above JKR at mu = 1)
    g = guduru_pull_off_load_control(out["xi1"], out["xi2"])
    assert out["pull_off_force"] == pytest.approx(g, rel=0.05)
    for key in ("xi1", "xi2", "mu", "delta_max", "dissipated_energy", "n_jumps", "wall_time_s"):
        assert key in out


def test_seed_case_a3(capsys):
    out = case_json("A3", capsys)
    # the seed's published value 0.55 with the issue's +-0.02 (discretization of both codes)
    assert out["converged"] and out["pull_off_force"] == pytest.approx(0.55, abs=0.02)


def test_seed_case_a4_weakens(capsys):
    out = case_json("A4", capsys)
    # the seed's 0.31 +- 0.03; partial contact: far below Guduru's (invalid) 3.3
    assert out["converged"] and out["pull_off_force"] == pytest.approx(0.31, abs=0.03)
    assert out["pull_off_guduru"] > 3.0


def test_central_trough_is_flatter_at_the_centre():
    # g0''(0) = 1 + A k^2 R / (R ...) = 1 + 4 xi1^2 xi2 / (3 pi): case A2 is 0.013 of the sphere's
    s = seed_case("A2")
    h = 1e-4
    g = initial_gap(s, np.array([0.0, h, 2 * h]))
    curv = (g[2] - 2 * g[1] + g[0]) / h**2
    # second difference at h = 1e-4: truncation ~ h^2 g''''/12 ~ 1e-6, round-off ~ 1e-16/h^2 ~ 1e-8
    assert curv == pytest.approx(1.0 + 4 * s.xi1**2 * s.xi2 / (3 * math.pi), abs=1e-4)
    assert curv == pytest.approx(0.013, abs=1e-3)  # physics.md's 1 + beta = 0.013 (3 digits)


def test_opposite_ripple_sign_weakens_case_a2():
    # physics.md §2.3: with the opposite sign (a central asperity) case A2 falls below the smooth
    # sphere; this catches a sign error in the ripple term.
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
    assert any("under-resolved" in w and "cohesive zone" in w for w in r.warnings)


def test_ripple_under_resolved_is_flagged():
    s = seed_case("A3")
    r = run_point(s, Settings(d_rho=s.wavelength / 4))
    assert any("per ripple wavelength" in w for w in r.warnings)


def test_d_step_that_skips_folds_is_flagged():
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(d_d=1.0, bisect_levels=0))
    assert any("folds are located only" in w for w in r.warnings)


def test_solve_that_cannot_converge_is_reported_not_stored():
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(max_iter=1, max_descent_iter=1))
    assert not r.converged and r.status == "failed" and "not converged" in r.message
    assert math.isnan(r.pull_off_force) and math.isnan(r.dissipated_energy)


def test_mesh_too_large_is_refused():
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(d_rho=0.001, max_nodes=500))
    assert r.status == "failed" and "max_nodes" in r.message


@pytest.mark.parametrize(
    "kw, name",
    [({"d_rho": 0.0}, "d_rho"), ({"refine": 100.0}, "refine"), ({"tol": float("nan")}, "tol")],
)
def test_bad_settings_name_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        Settings(**kw)


def test_bad_scene_names_the_parameter():
    with pytest.raises(ValueError, match=r"mu = -1 is outside the allowed range \(0, 10\]"):
        run_point({"xi1": 1.0, "xi2": 0.0, "mu": -1.0})


@pytest.mark.slow
@pytest.mark.parametrize("name", ["A2", "A3", "A4"])
def test_seed_cases_mesh_converged(name):
    # automatic resolution within 1% (F_c) of a run refined 2x in every setting
    a = run_point(seed_case(name))
    b = run_point(seed_case(name), Settings(refine=2.0))
    assert a.pull_off_force == pytest.approx(b.pull_off_force, rel=0.01)
