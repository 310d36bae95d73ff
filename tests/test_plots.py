"""Every figure of study.plots drawn into matplotlib's Agg canvas: the artists that carry the
numbers, the labels, and the written image (its size in pixels, not blank) are checked.

The numbers come from cheap sources: one coarse run (0.3 s), the toy surrogate of conftest.py and
hand-made maps and bench rows, so that what is drawn is known.  Units as in the modules drawn.
"""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest
from conftest import toy_dataset, toy_points
from matplotlib.collections import PathCollection, QuadMesh

from solver.params import Scene
from solver.run import run_point
from solver.settings import Settings
from study import accuracy as acc
from study import failure_maps as fm
from study.guduru_regime import JKR_PULL_OFF, GuduruRegime
from study.plots import (
    GUDURU_COLOR,
    draw_guduru_boundary,
    phase_figure,
    plot_analytic_map,
    plot_phase_diagram,
    plot_refinement_map,
    plot_surrogate_holdout,
    plot_work_precision,
    run_figure,
    save_run_figure,
    work_precision_figure,
)
from study.plots._axes import cell_edges, plain_log_ticks, plt
from study.plots._style import LABEL_12_HIGH, LABEL_12_LOW


def _image(path, fig_size_in, dpi):
    """The PNG at ``path``: its pixel size is the figure's size times ``dpi``, and it is not blank."""
    img = mpimg.imread(path)
    w, h = fig_size_in
    # within a pixel: Agg rounds a fractional size down
    assert abs(img.shape[0] - h * dpi) < 1 and abs(img.shape[1] - w * dpi) < 1, img.shape
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    # something is drawn: a few per cent of the pixels differ from the white background
    assert (img[..., :3] < 0.9).any(axis=-1).mean() > 0.01
    return img


def _labels(ax) -> list[str]:
    return [line.get_label() for line in ax.get_lines()]


# --- shared pieces -------------------------------------------------------------------------------


def test_cell_edges_bracket_the_values():
    np.testing.assert_allclose(cell_edges(np.array([1.0, 4.0, 16.0]), True), [0.5, 2, 8, 32])
    np.testing.assert_allclose(cell_edges(np.array([0.0, 1.0, 3.0]), False), [-0.5, 0.5, 2, 4])


def test_plain_log_ticks_label_plain_numbers_inside_the_limits():
    fig, ax = plt.subplots()
    try:
        ax.set_xscale("log")
        ax.set_xlim(2.5, 60.0)
        plain_log_ticks(ax, "x")
        fig.canvas.draw()
        assert list(ax.get_xticks()) == [3, 5, 10, 20, 30, 50]
        assert [t.get_text() for t in ax.get_xticklabels()] == ["3", "5", "10", "20", "30", "50"]
        assert not [t.get_text() for t in ax.get_xticklabels(minor=True) if t.get_text()]
    finally:
        plt.close(fig)


# --- one run -------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def coarse_run():
    return run_point(Scene(4.0, 0.05, 1.0), Settings(refine=0.35, pressure_at=(0.5,)))


def test_run_figure_draws_the_cycle_and_the_pressures(coarse_run, tmp_path):
    r = coarse_run
    fig = run_figure(r)
    try:
        ax_f, ax_p = fig.axes
        assert {"BEM approach", "BEM retraction", "Guduru (A1, A2)"} <= set(_labels(ax_f))
        (ret,) = [ln for ln in ax_f.get_lines() if ln.get_label() == "BEM retraction"]
        np.testing.assert_array_equal(ret.get_xdata(), r.retraction.delta)
        np.testing.assert_array_equal(ret.get_ydata(), r.retraction.force)
        assert "Delta" in ax_f.get_xlabel() and "3\\pi R w" in ax_f.get_ylabel()
        assert f"F_c = {r.pull_off_force:.3f}" in ax_f.get_title()
        assert {"approach at D = 0.5", "retraction at D = 0.5"} <= set(_labels(ax_p))
        assert "rho" in ax_p.get_xlabel()
    finally:
        plt.close(fig)
    path = save_run_figure(r, tmp_path / "run.png", dpi=50)
    _image(path, (12.0, 4.5), 50)


# --- the phase diagram ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_toy_model():
    from study.surrogate import fit_dataset

    return fit_dataset(toy_dataset(toy_points(32, seed=1)), cv_folds=0, n_restarts=1)


def synthetic_regime(valid_all: bool = False) -> GuduruRegime:
    """A field with a known zero line ``xi2 = 0.01 xi1`` and an invalid corner (xi1 > 20)."""
    x1 = np.geomspace(2.0, 40.0, 12)
    x2 = np.linspace(0.0, 0.4, 9)
    G1, G2 = np.meshgrid(x1, x2)
    s = G2 - 0.01 * G1
    valid = np.ones_like(s, bool) if valid_all else G1 < 20.0
    return GuduruRegime(x1, x2, JKR_PULL_OFF * np.exp(s), s, valid, 1.0)


def test_draw_guduru_boundary_draws_the_zero_contour_and_hatches_invalid():
    reg = synthetic_regime()
    fig, ax = plt.subplots()
    try:
        art = draw_guduru_boundary(ax, reg)
        for key in ("valid", "invalid"):
            segs = [s for s in art[key].allsegs[0] if len(s)]
            # the zero line crosses both the valid (xi1 < 20) and the invalid part of the grid
            assert segs, key
            pts = np.concatenate(segs)
            # and it is the field's zero: xi2 = 0.01 xi1 (linear field, exact up to interpolation
            # along a log-spaced xi1)
            np.testing.assert_allclose(pts[:, 1], 0.01 * pts[:, 0], atol=0.01)
            assert (pts[:, 0] < 20.0).all() if key == "valid" else (pts[:, 0] > 15.0).all()
        # the invalid region is hatched
        assert art["hatch"] is not None and art["hatch"].hatches == ["////"]
        # all three are on the axes (not drawn into a stray figure)
        assert {art["valid"], art["invalid"], art["hatch"]} <= set(ax.collections)
    finally:
        plt.close(fig)
    fig, ax = plt.subplots()
    try:
        # nothing to hatch where the whole grid is valid
        assert draw_guduru_boundary(ax, synthetic_regime(valid_all=True))["hatch"] is None
    finally:
        plt.close(fig)


def test_phase_figure_with_guduru_overlay_has_labelled_lines(small_toy_model):
    import matplotlib

    fig = phase_figure(small_toy_model, [2.0], n_grid=24, guduru=synthetic_regime())
    try:
        ax = fig.axes[0]
        assert ax.get_xlabel().startswith("ξ1") and ax.get_ylabel().startswith("ξ2")
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        # the reader can tell the BEM's boundary from Guduru's, and what the hatching means
        assert "BEM (its GP): P(strengthening) = 0.5" in labels
        assert "Guduru (zero range): F_c = 1/2, valid" in labels
        assert any("Guduru invalid" in t for t in labels)
        # gold contour lines are on the panel (Guduru's), besides the black BEM ones
        golds = [
            c
            for c in ax.collections
            if hasattr(c, "get_edgecolor")
            and len(c.get_edgecolor())
            and np.allclose(c.get_edgecolor()[0][:3], matplotlib.colors.to_rgb(GUDURU_COLOR))
        ]
        assert golds
        assert "Guduru" in fig._suptitle.get_text()
    finally:
        plt.close(fig)


def test_phase_figure_draws_the_surrogate_map(small_toy_model, tmp_path):
    from study.phase import phase_panels

    mus = [1.0, 3.0]
    fig = phase_figure(small_toy_model, mus, n_grid=20)
    try:
        panels = phase_panels(small_toy_model, mus, n_grid=20)
        maps = [ax for ax in fig.axes if ax.get_title().startswith("μ")]
        assert len(maps) == 2  # one panel per mu (the colour bar has axes of its own)
        for ax, p in zip(maps, panels, strict=True):
            (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
            # the colours are the surrogate's strengthening ratio on the panel's grid
            np.testing.assert_allclose(np.ravel(mesh.get_array()), p.ratio.ravel())
            assert ax.get_title().startswith(f"μ = {p.mu:.3g}")
            assert any(lab.startswith("(12) β = ") for lab in _labels(ax))
        # the colour scale is symmetric about 1 in log: halving and doubling get equal contrast
        norm = maps[0].collections[0].norm
        assert norm.vmin * norm.vmax == pytest.approx(1.0)
        size = fig.get_size_inches()
    finally:
        plt.close(fig)
    out = plot_phase_diagram(small_toy_model, tmp_path / "pd.png", mus, n_grid=20, dpi=40)
    _image(out, size, 40)


# --- where methods fail --------------------------------------------------------------------------


def _analytic_map() -> fm.AnalyticMap:
    xi1, xi2 = np.array([3.0, 10.0, 30.0]), np.array([0.05, 0.3])
    fc_bem = np.array([[0.60, 0.70, 0.50], [0.55, 0.40, 0.30]])
    fc_gud = np.array([[0.61, 0.75, 1.50], [0.60, 1.20, 1.40]])
    frac = np.array([[1.0, 0.98, 0.5], [0.97, 0.4, 0.3]])
    ones = np.ones((2, 3), bool)
    return fm.AnalyticMap(
        1.6, xi1, xi2, fc_bem, fc_gud, fc_bem / 10, fc_gud / 10, frac, frac > 0.9, ones, ones,
        np.full((2, 3), 0.5), {"refine": 0.5},
    )  # fmt: skip


def test_analytic_map_colours_the_error_and_marks_the_contact(tmp_path):
    m = _analytic_map()
    path = tmp_path / "a.png"
    ax = plot_analytic_map(m, path=path, dpi=50)
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    np.testing.assert_allclose(np.ravel(mesh.get_array()), np.maximum(m.rel_error, 1e-2).ravel())
    marks = {c.get_label(): c for c in ax.collections if isinstance(c, PathCollection)}
    partial = marks[f"BEM contact fraction < {fm.FULL_CONTACT:g} (partial)"]
    assert len(partial.get_offsets()) == m.partial.sum() == 3
    assert len(marks["BEM full contact"].get_offsets()) == 3
    texts = sorted(t.get_text() for t in ax.texts)
    assert texts == sorted(f"{e:.2g}" for e in m.rel_error.ravel())
    assert {LABEL_12_LOW, LABEL_12_HIGH} <= set(_labels(ax))
    assert ax.get_xscale() == "log" and ax.get_xlabel() == "ξ1 = k c_r"
    assert ax.get_title().startswith("Guduru's F_c error") and "μ = 1.6" in ax.get_title()
    _image(path, (6.4, 5.6), 50)


def _refinement_map() -> fm.RefinementMap:
    mu, xi1 = np.array([1.0, 2.0]), np.array([5.0, 20.0])
    ref = np.array([[0.56, 0.60], [0.54, 0.58]])
    fc = {2.0: ref, 1.0: ref * (1 + 1e-4), 0.5: ref * (1 + np.array([[1e-3, 2e-2], [5e-3, 4e-2]]))}
    t = {r: np.full((2, 2), r) for r in fc}
    n = {r: np.full((2, 2), 100.0 * r) for r in fc}
    ur = {r: np.array([[False, r < 1], [False, False]]) for r in fc}
    cost = fm.CostModel(a=1e-5, p=1.5, q=1.0, n_fit=12, rms_log_error=0.1)
    return fm.RefinementMap(mu, xi1, 0.1, (0.5, 1.0, 2.0), fc, fc, t, n, n, ur, cost)


def test_refinement_map_shows_the_changes_and_the_cost(tmp_path):
    m = _refinement_map()
    grid = {"cost_mu": np.geomspace(0.7, 3.0, 5), "cost_xi1": np.geomspace(2.0, 60.0, 6)}
    fig = plot_refinement_map(m, tmp_path / "b.png", **grid, dpi=40)
    try:
        panels = [ax for ax in fig.axes if ax.get_title()]
        assert len(panels) == 3  # refine 0.5 and 1 against 2, then the cost
        for ax, r in zip(panels[:2], (0.5, 1.0), strict=True):
            assert ax.get_title().startswith(f"|ΔF_c| / F_c, refine {r:g} against 2")
            (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
            np.testing.assert_allclose(
                np.ravel(mesh.get_array()), np.maximum(m.change(r), 1e-5).ravel()
            )
        # the under-resolved run is named in its cell
        assert any(t.get_text().endswith("UR") for t in panels[0].texts)
        (cost,) = [c for c in panels[2].collections if isinstance(c, QuadMesh)]
        c = fm.cost_map(m, grid["cost_mu"], grid["cost_xi1"])
        np.testing.assert_allclose(np.ravel(cost.get_array()), c.seconds.ravel())
        assert c.seconds.shape == (5, 6) and np.all(c.seconds > 0)
        assert str(m.cost) in panels[2].get_title()
        size = fig.get_size_inches()
    finally:
        plt.close(fig)
    _image(tmp_path / "b.png", size, 40)


def test_surrogate_holdout_plot_separates_extrapolated_points():
    h = fm.Holdout(
        np.array([3.0, 6.0, 40.0]), np.array([0.1, 0.15, 0.1]), np.array([1.2, 1.3, 1.2]),
        fc_bem=np.array([0.60, 0.55, 0.40]), fc_mean=np.array([0.62, 0.50, 0.60]),
        fc_std=np.array([0.03, 0.04, 0.10]), z=np.array([0.6, -1.3, 3.0]),
        extrapolated=np.array([False, False, True]),
    )  # fmt: skip
    ax = plot_surrogate_holdout(h)
    try:
        marks = {c.get_label(): c for c in ax.collections if isinstance(c, PathCollection)}
        inside = marks["inside training box"].get_offsets()
        np.testing.assert_allclose(inside[:, 0], [0.03, 0.04])
        np.testing.assert_allclose(inside[:, 1], [0.02, 0.05], rtol=1e-12)
        assert len(marks["extrapolated"].get_offsets()) == 1
        assert {"|error| = 1 std", "|error| = 2 std"} <= set(_labels(ax))
        # both inside points have |z| <= 1.96; the extrapolated one is not counted
        assert h.coverage() == 1.0 and "100% within |z| ≤ 1.96" in ax.get_title()
        assert ax.get_xscale() == ax.get_yscale() == "log"
    finally:
        plt.close(ax.figure)


# --- speed against accuracy ----------------------------------------------------------------------


def _bench() -> acc.BenchResult:
    rows = []
    for name, sc, ref in (("A2", Scene(10.0, -0.2, 1.0), 0.66), ("S", Scene(10.0, 0.1, 1.5), 0.6)):
        for model, rung, value, err, wall in (
            ("guduru", "analytic", 0.0, 3e-2, 1e-4),
            ("axisym", "refine=0.5", 0.5, 1e-2, 0.2),
            ("axisym", "refine=1", 1.0, 1e-3, 0.8),
            ("surrogate", "n_train=8", 8, 5e-2, 1e-3),
        ):
            fc = ref * (1 + err)
            numbers = (fc, 0.1, ref, 0.1, err, 2 * err, wall)
            rows.append(acc.Row(model, rung, value, name, sc.xi1, sc.xi2, sc.mu, *numbers))
    return acc.BenchResult(rows, {}, {"fft2d": "not requested", "axisym-dD": "not requested"})


def test_work_precision_chart_has_a_line_per_model_and_the_scenes(tmp_path):
    bench = _bench()
    fig = work_precision_figure(bench)
    try:
        ax_fc, ax_wd, ax_sc = fig.axes
        for ax in (ax_fc, ax_wd):
            labels = _labels(ax)
            for m in ("guduru", "axisym", "surrogate"):
                assert any(lab.startswith(f"{acc.MODEL_LABELS[m]} (2 scenes") for lab in labels)
            assert ax.get_xscale() == ax.get_yscale() == "log"
        # the worst case over the scenes of the refine ladder, coarse to fine
        (ladder,) = [ln for ln in ax_fc.get_lines() if ln.get_label().startswith("axisym BEM")]
        np.testing.assert_allclose(ladder.get_ydata(), [1e-2, 1e-3])
        np.testing.assert_allclose(ladder.get_xdata(), [0.2, 0.8])
        assert ax_fc.get_ylabel() == "relative error of F_c"
        assert {"A2", "S"} <= {lab.split(":")[0] for lab in _labels(ax_sc)}
        assert "not requested" in " ".join(t.get_text() for t in fig.texts)
        size = fig.get_size_inches()
    finally:
        plt.close(fig)
    assert tuple(size) == (15.0, 4.6)
    out = plot_work_precision(bench, tmp_path / "wp.png", dpi=40)
    _image(out, size, 40)
