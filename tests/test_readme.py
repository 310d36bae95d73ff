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


# slow (issue 31, the default suite's time: 3.5 s, a closed-form fit of the example file)
@pytest.mark.slow
def test_readme_fit_curve_example():
    # README ("Fitting a measured curve"): the shipped example file, fitted by the command the
    # README prints, gives its quoted numbers (to half a unit of their last digit) and the
    # truth (w = 0.05 J/m^2, E* = 1 MPa) lies inside the printed intervals.
    from study.fit_curve.fit import fit_curve

    cmd = re.search(
        r"ripple fit-curve (\S+) --radius (\S+) --amplitude (\S+) \\\n\s+--wavelength (\S+)", README
    )
    path, r, a, lam = cmd.groups()
    fit = fit_curve(ROOT / path, radius_m=float(r), amplitude_m=float(a), wavelength_m=float(lam))
    assert fit.model == "guduru" and fit.converged
    assert fit.value("w") == pytest.approx(0.05018, abs=5e-6)
    assert fit.value("E") == pytest.approx(1.0014e6, abs=50.0)
    w, e = fit.parameters["w"], fit.parameters["E"]
    assert w["low"] == pytest.approx(0.04978, abs=5e-6) and w["high"] == pytest.approx(
        0.05059, abs=5e-6
    )
    assert w["low"] < 0.05 < w["high"] and e["low"] < 1e6 < e["high"]
    assert fit.misfit["misfit_over_noise"] == pytest.approx(1.09, abs=5e-3)
    assert [round(j["z_m"] * 1e6, 3) for j in fit.jumps] == [3.002, -0.789]
