"""What a 2D contact is (solver/contact2d.py): area, extents and patches, on synthetic fields with
known answers and on one tiny 2D run's states; the 2D run's figure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.contact2d import CONTACT_GAP, contact_mask, contact_metrics
from solver.params import Scene, jump_to_contact
from solver.run import run_point
from solver.settings import Settings
from solver.surface import Scene2D

# --- synthetic fields: exact answers (counting cells, no tolerance needed) -----------------------


def test_three_stripes_are_three_patches_with_exact_area_and_extents():
    # Partial contact on straight ripples: three crest lines along Y, troughs between them.
    h = np.full((10, 10), 2.0)
    h[1, 2:8] = h[4:6, 0:10] = h[8, 3:5] = 0.5
    c = contact_metrics(h, cell=0.25)
    assert c.n_patches == 3
    assert c.area == (6 + 20 + 2) * 0.25**2
    assert c.extent_x == (8 - 1 + 1) * 0.25  # rows 1 to 8
    assert c.extent_y == 10 * 0.25  # the middle stripe spans the grid


def test_corner_neighbours_are_one_patch_and_the_level_is_the_lj_zero():
    h = np.full((6, 6), 1.5)
    h[1, 1] = h[2, 2] = CONTACT_GAP  # touching at a corner; H = 1 itself is in contact
    h[4, 4] = np.nextafter(CONTACT_GAP, 2.0)  # just above: P(H) > 0, attraction, not contact
    c = contact_metrics(h.ravel(), cell=1.0)  # the flat layout of the solver's states
    assert c.n_patches == 1 and c.area == 2.0
    assert (c.extent_x, c.extent_y) == (2.0, 2.0)
    # the LJ traction H^-3 - H^-9 is zero at CONTACT_GAP and compressive (< 0) below it
    hs = np.array([0.9, CONTACT_GAP, 1.1])
    assert np.array_equal(hs**-3 - hs**-9 <= 0.0, contact_mask(hs))


def test_no_contact_is_zero_and_lengths_scale_with_c_r():
    assert contact_metrics(np.full((5, 5), 3.0), cell=0.5).n_patches == 0
    h = np.full((5, 5), 3.0)
    h[1:4, 2] = 0.0
    c = contact_metrics(h, cell=0.5, c_r=2.0)
    assert (c.area, c.extent_x, c.extent_y) == (3 * 0.0625, 0.75, 0.25)


def test_rectangular_cells_count_their_own_sides():
    # Straight ripples' cells are rectangles (solver/grid2d.py): hx across the crests, hy along.
    h = np.full((8, 3), 2.0)
    h[2:5, 0:2] = 0.5  # 3 cells along X by 2 along Y
    c = contact_metrics(h, cell=(0.1, 0.4))
    assert c.n_patches == 1 and c.area == pytest.approx(6 * 0.1 * 0.4, rel=1e-15)
    assert (c.extent_x, c.extent_y) == (pytest.approx(0.3, rel=1e-15), 0.8)


@pytest.mark.parametrize(
    ("h", "kw", "name"),
    [
        (np.ones(10), {"cell": 1.0}, "h"),
        (np.ones((2, 2, 2)), {"cell": 1.0}, "h"),
        (np.ones((3, 3)), {"cell": 0.0}, "cell"),
        (np.ones((3, 4)), {"cell": (1.0, -0.5)}, "cell"),
        (np.ones((3, 3)), {"cell": 1.0, "c_r": -1.0}, "c_r"),
    ],
)
def test_bad_input_names_the_parameter(h, kw, name):
    with pytest.raises(ValueError, match=rf"^{name}"):
        contact_metrics(h, **kw)


# --- one tiny real 2D run ------------------------------------------------------------------------

#: Straight ripples with a central trough deep enough that the sphere touches the two crest lines
#: beside it first (the undeformed gap at D = 0: 1 on the axis, 1 + lambda^2/8 - 2|A_hat| = 0.20
#: on the crests), and short enough that Johnson's criterion says the trough closes.  Grid of
#: 21 x 21 cells of 0.35: coarse (flagged under-resolved), ~3 s on the shared machine.
TROUGH = Scene(3.27, -0.8, 1.0, delta_max=0.5)
TINY = Settings(grid_n=21, grid_h=0.35, d_d=0.3, d_start=-2.0)


@pytest.fixture(scope="module")
def trough_run():
    return run_point(Scene2D.waviness(TROUGH), TINY)


def test_a_2d_runs_states_carry_their_contact(trough_run):
    r = trough_run
    assert r.converged and r.model == "2d"
    for br in (r.approach, r.retraction):
        n = len(br)
        assert n > 0
        for name in ("contact_area", "extent_x", "extent_y", "n_patches"):
            assert getattr(br, name).shape == (n,)
        # the same cells as the record's equivalent radius sqrt(A / pi): equal to round-off
        np.testing.assert_allclose(br.contact_area, math.pi * br.contact_radius**2, rtol=1e-12)
        touching = br.contact_area > 0.0
        assert np.all((br.n_patches >= 1) == touching)
        # the bounding box holds the area (extents in c_r, area in c_r^2; a cell's quantum)
        assert np.all(br.extent_x * br.extent_y >= br.contact_area * (1.0 - 1e-12))
    out = r.to_dict()["approach"]
    assert out["n_patches"] == r.approach.n_patches.tolist()


def test_trough_contact_starts_on_the_two_crests_and_merges(trough_run):
    app = trough_run.approach
    first = int(np.flatnonzero(app.n_patches > 0)[0])
    # the crests are closer than the trough: two patches, one per crest line, whose bounding box
    # spans the crest spacing (one wavelength, here in c_r)
    assert app.n_patches[first] == 2
    assert app.extent_x[first] >= TROUGH.wavelength / TROUGH.c_r
    # alpha_J > 3^(3/4)/4: the trough jumps into contact; at delta_max one patch is left
    assert jump_to_contact(TROUGH.xi1, TROUGH.xi2).holds
    assert app.n_patches[-1] == 1
    assert np.all(np.diff(app.n_patches[first:]) <= 0)  # 2 -> 1, never back on approach


def test_the_2d_run_keeps_fields_and_draws_them(trough_run, tmp_path):
    r = trough_run
    assert {"deepest", "pull-off"} <= set(r.fields)
    po = r.fields["pull-off"]
    assert po["force"] == pytest.approx(-r.pull_off_force, abs=0.0)  # the most tensile state
    assert po["pressure"].shape == po["gap"].shape == (21, 21)
    assert "fields" not in r.to_dict()  # n x n arrays stay out of the JSON
    from study.plots._axes import plt
    from study.plots.run import run_figure

    fig = run_figure(r)  # a 2D run's figure: study.plots.field2d
    images = [ax for ax in fig.axes if ax.images]
    assert len(images) == 2  # deepest and pull-off: one pressure map each
    fig.savefig(tmp_path / "run2d.png", dpi=40)
    plt.close(fig)
    assert (tmp_path / "run2d.png").stat().st_size > 0


# slow (issue 31, the default suite's time on 2 cores: 2.6 s); the default suite keeps the 2D
# run's fields and their figure (test_the_2d_run_keeps_fields_and_draws_them)
@pytest.mark.slow
def test_ripple_run_prints_the_contact_and_plots_the_fields(tmp_path, capsys):
    from study.cli import main

    png = tmp_path / "trough.png"
    # (coarse and short: 15 x 15 cells of 0.5, steps of 0.5 eps; the printing is tested here)
    argv = ["run", "--xi1", "3.27", "--xi2", "-0.8", "--mu", "1", "--surface", "waviness",
            "--delta-max", "0.2", "--grid-n", "15", "--grid-h", "0.5", "--d-d", "0.5",
            "--plot", str(png)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("contact at D_max"))
    assert "patch(es)" in line and png.stat().st_size > 0
