"""Phase diagram: the command writes a readable PNG; the condition curves are the right ones."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import toy_dataset, toy_points

from solver.params import BETA_STAR, jump_to_contact, monotonicity
from study.cli import main
from study.phase import default_mu_values, jump_curve, monotonicity_curve, phase_panels
from study.surrogate import fit_dataset


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    m = fit_dataset(toy_dataset(toy_points(32, seed=1)), cv_folds=0, n_restarts=1)
    path = tmp_path_factory.mktemp("phase") / "m.json"
    m.save(path)
    return path


@pytest.mark.parametrize("beta", [-1.0, BETA_STAR])
def test_monotonicity_curve_is_the_condition_boundary(beta):
    xi1 = np.array([0.5, 2.0, 10.0])
    for x1, x2 in zip(xi1, monotonicity_curve(xi1, beta), strict=True):
        assert monotonicity(x1, x2).value == pytest.approx(beta, rel=1e-12)


def test_jump_curve_is_johnsons_threshold():
    for x1 in (0.5, 3.0, 40.0):
        x2 = jump_curve(x1)
        # just inside |xi2| the troughs jump in (condition holds), just outside they do not
        assert jump_to_contact(x1, 0.999 * x2).holds
        assert not jump_to_contact(x1, 1.001 * x2).holds
        assert x1 * x2**2 == pytest.approx(16 / 3**1.5, rel=1e-12)


def test_phase_diagram_command_writes_png(model_file, tmp_path, capsys):
    import matplotlib.image as mpimg

    out = tmp_path / "pd.png"
    rc = main(
        ["phase-diagram", "--surrogate", str(model_file), "--out", str(out), "--mu", "1", "3"]
    )
    assert rc == 0 and out.stat().st_size > 0
    img = mpimg.imread(out)
    # two panels side by side: wider than tall, RGB(A), at least a few hundred pixels
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert img.shape[1] > img.shape[0] > 300
    # not a blank canvas: the colour map spans visibly different colours
    assert img[..., :3].std() > 0.05


def test_phase_diagram_defaults_and_errors(model_file, tmp_path, capsys):
    from study.surrogate import load

    mus = default_mu_values(load(model_file))
    assert len(mus) == 3 and all(0.5 <= m <= 6.0 for m in mus)
    out = tmp_path / "d.png"
    assert main(["phase-diagram", "--surrogate", str(model_file), "--out", str(out)]) == 0
    assert (
        main(["phase-diagram", "--surrogate", str(model_file), "--out", str(tmp_path / "x.pdf")])
        == 2
    )
    assert "png" in capsys.readouterr().err
    rc = main(["phase-diagram", "--surrogate", str(model_file), "--out", str(out), "--mu", "50"])
    assert rc == 0 and "outside the training range" in capsys.readouterr().err


def test_phase_panels_are_the_surrogates_numbers(model_file):
    from study.surrogate import load

    model = load(model_file)
    lo, hi = model.bounds["mu"]
    inside, beyond = phase_panels(model, [lo * (hi / lo) ** 0.5, 2 * hi], n_grid=12)
    assert inside.ratio.shape == inside.p_strengthening.shape == (12, 12)
    G1, G2 = np.meshgrid(inside.xi1, inside.xi2)  # rows follow xi2, as contour() expects
    p = model.predict(G1, G2, inside.mu)
    np.testing.assert_array_equal(inside.ratio, p.strengthening_ratio)
    np.testing.assert_array_equal(inside.p_strengthening, p.p_strengthening)
    # the grid spans the training box; a mu beyond the training range is flagged
    assert (inside.xi1[0], inside.xi1[-1]) == pytest.approx(model.bounds["xi1"])
    assert not inside.extrapolated and beyond.extrapolated
    # the training points drawn on a panel are those with mu near the panel's
    assert inside.train_xi1.size == inside.train_xi2.size > 0
    with pytest.raises(ValueError, match="must be finite and > 0"):
        phase_panels(model, [0.0])
