"""Every figure reads on its own: what its legends list is drawn, what is drawn with a label is
in a legend, its text lies inside the image, and the meanings shared by figures share a colour.

The figure commands (``ripple run --plot``, ``ripple phase-diagram``) run in-process through
:func:`study.cli.main`; the figure each writes is caught at ``savefig`` and inspected, and its PNG
is checked to exist.  The other figures are drawn from hand-made numbers, as in test_plots.py.
The checks here are written independently of :func:`study.plots._axes.figure_legend_entries`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import toy_dataset, toy_points
from matplotlib import colors as mcolors
from matplotlib.collections import Collection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from test_plots import _analytic_map, _bench, _refinement_map, synthetic_regime

from study.cli import main
from study.plots import _style as style
from study.plots import (
    phase_figure,
    plot_analytic_map,
    plot_refinement_map,
    work_precision_figure,
)
from study.plots._axes import plt


def _has_data(artist) -> bool:
    """Something of ``artist`` is on its axes: a line point inside the view, a scatter point, a
    contour path with vertices."""
    if isinstance(artist, Line2D):
        x, y = (np.asarray(v, float) for v in artist.get_data())
        (x0, x1), (y0, y1) = sorted(artist.axes.get_xlim()), sorted(artist.axes.get_ylim())
        return bool(np.any((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)))
    if isinstance(artist, Collection):
        paths = [p for p in artist.get_paths() if len(p.vertices)]
        return bool(paths) or (not hasattr(artist, "levels") and len(artist.get_offsets()) > 0)
    return True


def _legend_labels(fig: Figure) -> list[str]:
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    return [t.get_text() for lg in legends for t in lg.get_texts()]


def _labelled(fig: Figure) -> dict[str, list]:
    """Label -> the artists carrying it (labels starting with '_' are matplotlib's 'no label')."""
    out: dict[str, list] = {}
    for ax in fig.axes:
        for a in (*ax.lines, *ax.collections, *ax.patches):
            lab = a.get_label()
            if lab and not lab.startswith("_"):
                out.setdefault(lab, []).append(a)
    return out


def check_legends(fig: Figure) -> list[str]:
    """Every legend entry names a drawn artist, every drawn labelled artist is in a legend."""
    listed = _legend_labels(fig)
    assert listed, "a figure with labelled artists and no legend"
    assert len(listed) == len(set(listed)), f"an entry listed twice: {listed}"
    artists = _labelled(fig)
    for lab in listed:
        assert lab in artists, f"legend entry {lab!r} names no artist"
        assert any(_has_data(a) for a in artists[lab]), f"legend entry {lab!r}: nothing drawn"
    for lab, arts in artists.items():
        if any(_has_data(a) for a in arts):
            assert lab in listed, f"{lab!r} is drawn but not in a legend"
    return listed


def check_inside(fig: Figure) -> None:
    """Titles, axis labels, tick labels, legends and free text lie inside the figure (1 px)."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    items = list(fig.legends) + list(fig.texts)
    if fig._suptitle is not None:
        items.append(fig._suptitle)
    for ax in fig.axes:
        items += [ax.title, ax.xaxis.label, ax.yaxis.label, *ax.texts]
        # the tick labels drawn: those at a location inside the view (matplotlib keeps others)
        for axis, k in ((ax.xaxis, 0), (ax.yaxis, 1)):
            lo, hi = sorted(axis.get_view_interval())
            for t in axis.get_ticklabels():
                at = t.get_position()[k]
                if t.get_text() and lo - 1e-9 * abs(hi - lo) <= at <= hi + 1e-9 * abs(hi - lo):
                    items.append(t)
        if ax.get_legend():
            items.append(ax.get_legend())
    for it in items:
        if hasattr(it, "get_text") and not it.get_text():
            continue
        b = it.get_window_extent(r)
        name = it.get_text() if hasattr(it, "get_text") else type(it).__name__
        assert b.x0 >= -1 and b.y0 >= -1 and b.x1 <= W + 1 and b.y1 <= H + 1, (name, b, W, H)


@pytest.fixture
def caught(monkeypatch):
    """The figures the code under test saves, in order (they are closed after the test)."""
    figs: list[Figure] = []
    real, close = Figure.savefig, plt.close

    def savefig(self, *args, **kwargs):
        figs.append(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    monkeypatch.setattr(plt, "close", lambda *a, **k: None)  # keep them for the checks
    yield figs
    close("all")


def test_run_plot_command_legend_matches_its_artists(caught, tmp_path):
    png = tmp_path / "run.png"
    rc = main(
        ["run", "--xi1", "4", "--xi2", "0.05", "--mu", "1", "--refine", "0.35",
         "--pressure-at", "0.5", "--plot", str(png)]
    )  # fmt: skip
    assert rc == 0 and png.stat().st_size > 0
    (fig,) = caught
    listed = check_legends(fig)
    # the dots on the F-Delta curve and the dotted pull-off level are explained
    assert any(lab.startswith("pressure recorded on approach") for lab in listed)
    assert any(lab.startswith("Guduru's pull-off") for lab in listed)
    check_inside(fig)
    ax_f, ax_p = fig.axes
    # the force and the pressure beside it have one sign convention
    assert "compressive > 0" in ax_f.get_ylabel() and "compressive > 0" in ax_p.get_ylabel()
    # approach and retraction at one D are drawn in their branches' colours on both panels
    for lab, base in (
        ("approach at D = 0.5", style.APPROACH),
        ("retraction at D = 0.5", style.RETRACTION),
    ):
        (line,) = [ln for ln in ax_p.lines if ln.get_label() == lab]
        assert mcolors.to_rgb(line.get_color()) == pytest.approx(mcolors.to_rgb(base))


def test_invalid_guduru_curve_is_marked_invalid(caught, tmp_path):
    from solver.params import Scene
    from solver.run import run_point
    from solver.settings import Settings
    from study.plots import save_run_figure

    # A4's ripple (neither (12) nor (13) holds) on a coarse short run: the figure is what counts
    r = run_point(Scene(52.2, 0.39, 1.6, delta_max=0.3), Settings(refine=0.3))
    save_run_figure(r, tmp_path / "a4.png", dpi=40)
    (fig,) = caught
    listed = check_legends(fig)
    assert any("Guduru" in lab and "INVALID" in lab for lab in listed)
    assert "invalid" in fig.axes[0].get_title()
    # his pull-off is not drawn where his solution does not apply
    assert not any(lab.startswith("Guduru's pull-off") for lab in listed)


@pytest.fixture(scope="module")
def toy_model_file(tmp_path_factory):
    from study.surrogate import fit_dataset

    model = fit_dataset(toy_dataset(toy_points(32, seed=1)), cv_folds=0, n_restarts=1)
    return model, model.save(tmp_path_factory.mktemp("m") / "model.json")


@pytest.mark.parametrize("mus", [["1"], ["1", "3"], ["0.8", "1.5", "3"]])
def test_phase_diagram_command_legend_matches_and_fits(caught, tmp_path, toy_model_file, mus):
    _, path = toy_model_file
    png = tmp_path / "pd.png"
    argv = ["phase-diagram", "--surrogate", str(path), "--out", str(png), "--mu", *mus]
    assert main([*argv, "--grid", "30"]) in (0, 1) and png.stat().st_size > 0
    (fig,) = caught
    listed = check_legends(fig)
    # what the lines are is said: P is defined, the conditions say which side is Guduru's
    assert any("P(strengthening) = 0.5" in lab for lab in listed)
    assert any(lab.startswith("95% band: 0.025 < P(strengthening)") for lab in listed)
    assert "(12) or (13)" in fig.legends[0].get_title().get_text()
    # the legend and every label stay inside the image (the two-panel legend was cut off)
    check_inside(fig)


def test_phase_figure_with_guduru_legend_matches(toy_model_file):
    model, _ = toy_model_file
    fig = phase_figure(model, [2.0], n_grid=24, guduru=synthetic_regime())
    try:
        listed = check_legends(fig)
        assert {
            "Guduru (zero range): F_c = 1/2, valid",
            "Guduru invalid: neither (12) nor (13)",
        } <= set(listed)
        check_inside(fig)
        # Guduru's line has a white halo, not the black edge of the BEM's line
        (ax, *_) = fig.axes
        gold = [c for c in ax.collections if c.get_label().startswith("Guduru (zero")]
        (fx,) = gold[0].get_path_effects()
        assert mcolors.to_rgb(fx._gc["foreground"]) == (1.0, 1.0, 1.0)
    finally:
        plt.close(fig)


def test_phase_figure_of_straight_ripples_has_no_concentric_conditions(toy_model_file):
    # (12) and (13) are the concentric ripple's (Guduru's closed form): a model of straight
    # ripples is drawn without them and without the legend title that explains them, and its
    # legend still matches what is drawn.
    import copy

    model, _ = toy_model_file
    wavy = copy.copy(model)
    wavy.surface = {"kind": "waviness", "offset": [0.0, 0.0]}
    for m, concentric in ((model, True), (wavy, False)):
        fig = phase_figure(m, [2.0], n_grid=16)
        try:
            listed = check_legends(fig)
            has = any(lab in listed for lab in (style.LABEL_12_HIGH, style.LABEL_13))
            assert has == concentric, listed
            titles = [lg.get_title().get_text() for lg in fig.legends]
            assert (style.GUDURU_HOLDS in titles) == concentric
        finally:
            plt.close(fig)


def test_phase_panel_at_a_mu_no_run_had_says_interpolated(toy_model_file):
    model, _ = toy_model_file
    ran = float(model.X_raw[0, 2])
    fig = phase_figure(model, [ran, 1.2345], n_grid=16)
    try:
        t_ran, t_new = (ax.get_title() for ax in fig.axes[:2])
        assert "interpolated" not in t_ran and "(interpolated μ)" in t_new
    finally:
        plt.close(fig)


def test_failure_maps_legends_match_and_fit(tmp_path):
    ax = plot_analytic_map(_analytic_map())
    fig = ax.figure
    try:
        check_legends(fig)
        check_inside(fig)
        assert not ax.get_title().startswith("(a)")  # a lone panel has no tag
        # condition (13) has the phase diagram's colour
        (j,) = [ln for ln in ax.lines if ln.get_label() == style.LABEL_13]
        assert mcolors.to_rgb(j.get_color()) == mcolors.to_rgb(style.COND13)
        # numbers on dark cells are white
        dark = [t for t in ax.texts if t.get_text() in ("1.4", "2")]
        assert dark and all(mcolors.to_rgb(t.get_color()) == (1, 1, 1) for t in dark)
    finally:
        plt.close(fig)
    m = _refinement_map()
    grid = {"cost_mu": np.geomspace(0.7, 3.0, 5), "cost_xi1": np.geomspace(2.0, 60.0, 6)}
    fig = plot_refinement_map(m, **grid)
    try:
        check_legends(fig)
        check_inside(fig)
        titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
        assert not any(t.startswith("(b)") for t in titles)  # one tag per figure, not two "(b)"
        assert any("UR" in t.get_text() and "under-resolved" in t.get_text() for t in fig.texts)
    finally:
        plt.close(fig)


def test_work_precision_legend_matches_and_explains(tmp_path):
    fig = work_precision_figure(_bench())
    try:
        listed = check_legends(fig)
        assert "1% error" in listed
        assert any("numbers: refine" in lab for lab in listed)
        # scenes are named with where they are
        assert any(lab.startswith("S: ξ1 = 10") for lab in listed)
        check_inside(fig)
        # no error is drawn above the ceiling
        for ax in fig.axes:
            for ln in ax.lines:
                y = np.asarray(ln.get_ydata(), float)
                assert np.all(y[np.isfinite(y)] <= 10.0)
    finally:
        plt.close(fig)


def test_one_colour_per_meaning():
    # Guduru's solution is one colour in the run figure, the phase diagram and the bench
    from study.plots import phase, work_precision

    assert phase.GUDURU_COLOR == style.GUDURU
    assert work_precision._STYLE["guduru"]["color"] == style.GUDURU
    assert work_precision._STYLE["surrogate"]["color"] != style.COND13
    meanings = [
        style.APPROACH,
        style.RETRACTION,
        style.GUDURU,
        style.KESARI,
        style.COND12,
        style.COND13,
    ]
    # the meanings one figure can show together are told apart
    assert len({mcolors.to_rgb(c) for c in meanings}) == len(meanings)


def test_fit_curve_figure_legend_and_panels(caught, tmp_path):
    # the README's example: data and fitted cycle on top, residuals below, all explained
    png = tmp_path / "fit.png"
    example = str(Path(__file__).resolve().parents[1] / "examples" / "fit_curve_a2.csv")
    rc = main(["fit-curve", example, "--radius", "0.002", "--amplitude",
               "-5.823e-07", "--wavelength", "0.0002158", "--plot", str(png)])  # fmt: skip
    assert rc == 0 and png.stat().st_size > 0
    (fig,) = caught
    listed = check_legends(fig)
    check_inside(fig)
    assert {"measured, approach", "measured, retraction", "fitted Guduru, approach",
            "fitted Guduru, retraction", "fitted jumps"} <= set(listed)  # fmt: skip
    top, bot = fig.axes
    # approach and retraction in their branches' colours, as in every figure
    colours = {ln.get_label(): ln.get_color() for ln in top.lines}
    assert colours["measured, approach"] == style.APPROACH
    assert colours["fitted Guduru, retraction"] == style.RETRACTION
    assert bot.get_ylabel().startswith("residual")
