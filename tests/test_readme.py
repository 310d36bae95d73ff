"""The README's worked examples are what the package does: its spec file is the example file the
sweep runs, and its run's figures are a run's (the sweep's, fit's and query's figures take a
cluster and half a minute: ``benchmarks/readme_figures.py`` re-measures them)."""

import re
from pathlib import Path

import pytest

from solver import run_point, seed_case
from solver.reference import analytic_cycle
from study.spec import SweepSpec

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_readme_spec_block_is_the_example_file_and_loads():
    block = re.search(r"```toml\n(.*?)```", README, re.S).group(1)
    assert block == (ROOT / "examples" / "study.toml").read_text()
    # the README says it runs 64 points (8 x 4 x 2) and 2 smooth references (xi2 = 0 at each mu)
    assert SweepSpec.from_toml(ROOT / "examples" / "study.toml").n_points == 64


def test_readme_run_figures():
    # README ("A run"): F_c = 0.5542, W_d = 0.0536, 3 jumps, no warnings; smooth 0.5248; Guduru
    # 0.5706.  Four printed digits: half a unit of the last one.
    scene = seed_case("A3")
    r = run_point(scene)
    assert r.converged and not r.warnings and r.n_jumps == 3
    assert r.pull_off_force == pytest.approx(0.5542, abs=5e-5)
    assert r.dissipated_energy == pytest.approx(0.0536, abs=5e-5)
    assert run_point(scene.smooth()).pull_off_force == pytest.approx(0.5248, abs=5e-5)
    assert analytic_cycle(scene.xi1, scene.xi2).pull_off_force == pytest.approx(0.5706, abs=5e-5)
