"""The JKR side of the study: the `jkr` preset, Guduru's regime field and the map's `--guduru`
overlay (its drawing is checked in test_plots.py).

No BEM runs here: the field is analytic (a few cycles of Guduru's curve) and the map's model is the
toy surrogate of conftest.py.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from conftest import toy_dataset, toy_points

from solver.params import seed_case
from solver.reference import guduru_validity
from study.cli import main
from study.guduru_regime import JKR_PULL_OFF, guduru_pull_off, guduru_regime
from study.spec import load_preset, preset_names
from study.surrogate import fit_dataset


@pytest.fixture(scope="module")
def toy_model():
    return fit_dataset(toy_dataset(toy_points(32, seed=1)), cv_folds=0, n_restarts=1)


def test_jkr_preset_parses_and_spans_the_jkr_side():
    assert "jkr" in preset_names()  # found by `ripple sweep --preset jkr` like demo
    spec = load_preset("jkr")
    demo = load_preset("demo").grid_axes()
    ax = spec.grid_axes()
    mu = ax["mu"]
    # it starts where the demo stops (mu = 2), holds the mu of the phase diagram, 10, as a grid
    # value (the mu = 10 panel interpolates rather than extrapolates the surrogate) and reaches
    # the solver's supported limit, 20
    assert mu.min() == 2.0 and 10.0 in mu and mu.max() == 20.0
    # log-spaced in mu: consecutive ratios within a factor 1.2 of each other
    r = mu[1:] / mu[:-1]
    assert r.max() / r.min() < 1.2
    # the demo's ripples: the same xi2 and xi1 ranges (xi1 stopped at 28.5 while (50, 0.4) took
    # 7-11 min at mu = 20 on the dense path; the compressed stiffness of issue 29 reaches 50)
    assert ax["xi1"].min() == demo["xi1"].min() and ax["xi1"].max() == demo["xi1"].max()
    assert (ax["xi2"].min(), ax["xi2"].max()) == (demo["xi2"].min(), demo["xi2"].max())
    # xi2 = 0 included: the smooth sphere at each mu, the regime's zero
    assert 0.0 in ax["xi2"]
    assert spec.delta_max == 1.0  # Guduru's overlay assumes the presets' delta_max


def test_guduru_pull_off_of_seed_case_a2_is_strengthening():
    a2 = seed_case("A2")
    fc = guduru_pull_off(a2.xi1, a2.xi2, points_per_period=64)
    # docs/physics.md §4.4: 0.6618 for A2 (displacement and load control agree there)
    assert fc == pytest.approx(0.6618, abs=1e-4)
    assert fc > JKR_PULL_OFF


def test_guduru_regime_sign_follows_pull_off_against_one_half():
    reg = guduru_regime([3.0, 10.0], [0.0, 0.05, 0.2])
    assert reg.s.shape == (3, 2)  # rows follow xi2, as contour() expects
    # the smooth sphere is the boundary itself: s = 0 exactly, not a traced 0.5 +- 1e-12
    assert np.all(reg.s[0] == 0.0) and np.all(reg.pull_off[0] == 0.5)
    # hand-checked with analytic_cycle: (3, 0.2) pulls off at 0.351 (weakening), (10, 0.2) at
    # 0.835 (strengthening), (10, 0.05) at 0.4955, just below 1/2 (weakening by a hair)
    assert reg.pull_off[2, 0] == pytest.approx(0.3509, abs=2e-4) and reg.s[2, 0] < 0
    assert reg.pull_off[2, 1] == pytest.approx(0.8354, abs=2e-4) and reg.s[2, 1] > 0
    assert reg.pull_off[1, 1] == pytest.approx(0.4955, abs=2e-4) and reg.s[1, 1] < 0
    # s is ln(F_c / 1/2) everywhere, so its sign is that of F_c - 1/2
    np.testing.assert_allclose(reg.s, np.log(reg.pull_off / 0.5), atol=1e-15)
    assert np.array_equal(reg.strengthening, reg.pull_off > 0.5)
    # all these ripples are in Guduru's domain (monotonic gap or troughs that jump in)
    assert reg.valid.all()


def test_guduru_regime_validity_mask_is_guduru_validity():
    reg = guduru_regime([10.0, 50.0], [0.05, 0.4])
    for i, b in enumerate(reg.xi2):
        for j, a in enumerate(reg.xi1):
            assert reg.valid[i, j] == guduru_validity(a, b).valid
    # (50, 0.4): neither (12) nor (13), ring contact: the field is computed but marked invalid
    assert not reg.valid[1, 1] and np.isfinite(reg.pull_off[1, 1])


@pytest.mark.parametrize(
    "xi1, xi2, match",
    [
        ([10.0, 3.0], [0.0, 0.1], "xi1 must be strictly increasing"),
        ([3.0], [0.0, 0.1], "xi1 must be a 1-D array of at least 2"),
        ([3.0, 10.0], [0.0, 3.0], r"xi2\[1\]"),
        ([-1.0, 10.0], [0.0, 0.1], r"xi1\[0\]"),
    ],
)
def test_guduru_regime_bad_axes_name_the_parameter(xi1, xi2, match):
    with pytest.raises(ValueError, match=match):
        guduru_regime(xi1, xi2)


def test_phase_diagram_command_guduru_flag(toy_model, tmp_path, capsys):
    model = toy_model.save(tmp_path / "m.json")
    out = tmp_path / "g.png"
    # a 4 x 4 field: 16 analytic cycles over the toy's box, ~1-2 s
    args = ["phase-diagram", "--surrogate", str(model), "--out", str(out), "--mu", "2"]
    assert main([*args, "--guduru", "--guduru-grid", "4", "4", "--grid", "16"]) == 0
    assert out.stat().st_size > 0
    # --delta-max only means something for the overlay: refused without it, naming the flag
    assert main([*args, "--delta-max", "0.5"]) == 2
    assert "--delta-max" in capsys.readouterr().err
    # a field grid too small to contour is refused with the parameter's name
    assert main([*args, "--guduru", "--guduru-grid", "2", "4"]) == 2
    assert "n_xi1" in capsys.readouterr().err


def test_a_log_spaced_axis_of_the_spec_is_a_log_input_of_the_fit():
    # The jkr preset's xi1 spanned 3 to 28.5, under the range rule's factor 10 that would keep it
    # linear; its spec spaces it logarithmically, and so does the fit (on a linear input the ln F_c
    # GP's xi1 length scale sat at its lower bound and the map showed stripes between columns).
    from study.surrogate.fit import _spec_log_axes

    spec = load_preset("jkr")
    assert _spec_log_axes(spec.canonical_json()) == {"xi1": True}
    assert _spec_log_axes(None) == {} and _spec_log_axes("not json") == {}
