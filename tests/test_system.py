"""The System protocol: both systems and the benchmark's baseline implement what the path follower
calls, and the baseline solves the same physics as the production corrector."""

import sys
from pathlib import Path

import numpy as np
import pytest

from solver.params import Scene, seed_case
from solver.run import run_point
from solver.settings import Grid2D, Settings
from solver.surface import Scene2D
from solver.system import System, SystemState
from solver.system.axisym import AxisymSystem
from solver.system.system2d import System2D

# the baseline lives with the benchmark that measures against it
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from baseline import DenseLUSystem, run_baseline


def _axisym(scene: Scene) -> AxisymSystem:
    return AxisymSystem.build(scene, Settings().resolve(scene).uniform_edges())


def test_every_system_declares_the_protocol():
    scene = seed_case("A2")
    ax = _axisym(scene)
    grid = Grid2D.choose(scene, Settings(grid_n=32, grid_h=0.4))
    for system in (ax, DenseLUSystem(ax), System2D.build(Scene2D(scene), grid)):
        assert isinstance(system, System), type(system).__name__


def test_states_of_both_systems_declare_the_protocol():
    scene = Scene(0.0, 0.0, 1.0)
    ax = _axisym(scene)
    d = -2.0  # outside contact: a unique, stable state
    st = ax.minimize(np.zeros(ax.n), d, 1e-10, 200)
    assert isinstance(st, SystemState)
    lu = DenseLUSystem(ax).newton(st.x, d, 1e-10, 50)
    assert isinstance(lu, SystemState) and lu.chol is None
    # the two correctors converge to the same state (Newton to 1e-10 on the same equations)
    np.testing.assert_allclose(lu.u, st.u, atol=1e-8)


@pytest.mark.parametrize("scene", [Scene(0.0, 0.0, 1.0), seed_case("A2")], ids=["smooth", "A2"])
def test_baseline_solves_the_same_physics(scene):
    fast, base = run_point(scene), run_baseline(scene)
    assert fast.converged and base.converged, (fast.message, base.message)
    # Both walk the same schedule to the same stable states (Newton tolerance 1e-10 in u), so
    # F_c, the largest tension recorded at a schedule point, agrees to round-off (measured:
    # 1e-15).  W_d is the loop over every recorded state: the baseline's branch test (no
    # prediction: a step may move u by at most 0.1 eps) refuses some steep steps near a fold that
    # the predictor accepts and records a few bisection states more (342 against 337 for the
    # smooth sphere), so the trapezoid loops differ at the fold-location resolution (measured:
    # 0.35% smooth, 0.09% A2; bound 0.5%).
    assert base.n_jumps == fast.n_jumps
    assert base.pull_off_force == pytest.approx(fast.pull_off_force, rel=1e-12)
    assert base.dissipated_energy == pytest.approx(fast.dissipated_energy, rel=5e-3)


def test_baseline_refuses_the_2d_model():
    with pytest.raises(ValueError, match="axisym"):
        run_baseline(Scene2D.waviness(seed_case("A2")))
