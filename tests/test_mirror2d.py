"""The 2D grid's mirror-symmetric quarter (solver/substrate/mirror2d.py): the operator against the
whole grid's, a reduced run against the whole grid's on a symmetric scene, and the refusals."""

import numpy as np
import pytest

from solver.params import Scene, seed_case
from solver.run import run_point
from solver.settings import Grid2D, Settings
from solver.substrate.fft2d import FreeFFTOperator
from solver.substrate.mirror2d import MirrorFFTOperator, is_mirror_symmetric
from solver.surface import Scene2D
from solver.system.system2d import System2D


@pytest.mark.parametrize(
    ("n", "h"), [(2, 0.3), (8, 0.3), (20, 0.3), (32, 0.3), (202, 0.3), ((24, 8), (0.1, 0.35)),
                 ((220, 46), (0.05, 0.24))],
)  # fmt: skip
def test_quarter_operator_is_the_whole_grid_operator_on_symmetric_fields(n, h):
    # The DCT-II convolution and the zero-padded FFT one sum the same kernel values: round-off
    # (1e-15 of the largest displacement, measured 9e-16 at n = 54) separates them.  Square
    # grids, and the rectangular cells of straight ripples (nx != ny, hx != hy, PRUNE_FROM on X).
    full, quarter = FreeFFTOperator(n, h, 1.3), MirrorFFTOperator(n, h, 1.3)
    a = np.random.default_rng(full.nx).standard_normal(quarter.size)
    q = quarter.unfold(a)
    assert is_mirror_symmetric(q.reshape(full.shape))
    assert np.array_equal(quarter.reduce(q), a)
    ref = full.apply(q)
    assert np.max(np.abs(quarter.unfold(quarter.apply(a)) - ref)) < 1e-13 * np.max(np.abs(ref))
    # with threads it takes scipy.fft's normalized DCTs, with one scipy.fftpack's: the same
    # pocketfft kernels, the normalization applied at another place (round-off, as above)
    threaded = MirrorFFTOperator(n, h, 1.3, workers=2)
    assert np.max(np.abs(threaded.apply(a) - quarter.apply(a))) < 1e-13 * np.max(np.abs(ref))
    # its dense matrix: the whole grid's summed over each cell's four mirror images, symmetric
    # (block sums four kernel values per entry, the DCT round-off is the apply's: 1e-13; the
    # transpose sums the same four values in another order: a few ulp, 1e-15)
    if quarter.size <= 400:
        dense = quarter.dense()
        e = np.eye(quarter.size)
        cols = np.stack([quarter.apply(e[j]) for j in range(quarter.size)], axis=1)
        assert np.max(np.abs(dense - cols)) < 1e-13 * np.max(dense)
        assert np.max(np.abs(dense - dense.T)) < 1e-15 * np.max(dense)


def test_quarter_operator_refuses_an_odd_grid():
    with pytest.raises(ValueError, match="grid_n = 7 must be an even integer"):
        MirrorFFTOperator(7, 0.3, 1.0)


def _pair(scene2d, **kw):
    return {sym: run_point(scene2d, Settings(symmetry=sym, **kw)) for sym in ("none", "mirror")}


def test_reduced_run_equals_the_whole_grid_run_on_a_symmetric_scene():
    # Straight ripples under a centred sphere on a coarse 16^2 grid: the quarter's CG and Newton
    # iterates are the whole grid's restricted to symmetric fields (each quarter cell stands for
    # four, so every inner product is 4x and every ratio the same): the same steps, jumps and
    # states to round-off (measured 2e-16 relative on F_c at 54^2), except where round-off flips
    # one of Newton's stop tests: that state then moves within Newton's tolerance (1e-7 eps on
    # u; measured 1.2e-9 of the largest force at one state here).  Hence 1e-7 of the largest
    # value; the step sequence (D values, jumps, patch counts) must be identical.
    s2 = Scene2D.waviness(Scene(3.27, 0.2, 1.0, delta_max=0.3))
    runs = _pair(s2, grid_n=16, grid_h=0.5, d_d=0.2)
    full, red = runs["none"], runs["mirror"]
    assert full.converged and red.converged
    assert full.resolution["symmetry"] == "none" and red.resolution["symmetry"] == "mirror"
    assert red.resolution["n_nodes"] == full.resolution["n_nodes"] == 256
    assert full.n_jumps == red.n_jumps >= 2
    for br in ("approach", "retraction"):
        a, b = getattr(full, br), getattr(red, br)
        assert np.array_equal(a.d, b.d)
        for name in ("force", "energy", "contact_area", "extent_x", "extent_y"):
            x, y = getattr(a, name), getattr(b, name)
            assert np.max(np.abs(x - y)) <= 1e-7 * max(np.max(np.abs(x)), 1e-300), name
        assert np.array_equal(a.n_patches, b.n_patches)
    assert red.pull_off_force == pytest.approx(full.pull_off_force, rel=1e-7)
    assert red.dissipated_energy == pytest.approx(full.dissipated_energy, rel=1e-6)
    assert full.fields.keys() == red.fields.keys()
    for label, f in full.fields.items():
        p_red = red.fields[label]["pressure"]
        assert np.max(np.abs(p_red - f["pressure"])) <= 1e-7 * np.max(np.abs(f["pressure"]))


def test_a_scene_without_the_symmetry_is_refused_by_the_quarter():
    # The sphere off a crest of straight ripples (or off the centre of concentric ones) breaks
    # X -> -X: the quarter refuses it, and the automatic choice runs it on the whole grid.
    scene = Scene(3.27, 0.2, 1.0, delta_max=0.3)
    off = Scene2D.waviness(scene, offset=0.6)
    with pytest.raises(ValueError, match="symmetry = 'mirror' needs a scene symmetric in X and Y"):
        run_point(off, Settings(symmetry="mirror", grid_n=16, grid_h=0.5))
    with pytest.raises(ValueError, match="mirror-symmetric quarter grid needs a scene symmetric"):
        System2D.build(off, Grid2D.choose(scene, Settings(grid_n=16, grid_h=0.5)), mirror=True)
    conc = Scene2D(seed_case("A2").with_(delta_max=0.3), "concentric", (0.0, 0.4))
    with pytest.raises(ValueError, match="symmetry = 'mirror' needs"):
        run_point(conc, Settings(symmetry="mirror", grid_n=16, grid_h=0.5))
    with pytest.raises(ValueError, match=r"needs an even grid_n .* got grid_n = 15"):
        run_point(Scene2D.waviness(scene), Settings(symmetry="mirror", grid_n=15, grid_h=0.5))
    r = run_point(off, Settings(grid_n=16, grid_h=0.5, d_d=0.2))
    assert r.converged and r.resolution["symmetry"] == "none"


def test_the_automatic_choice():
    # auto: centred straight ripples on the quarter of an even grid; concentric scenes (the
    # radial solver's check scenes) and odd grids asked for on the whole grid.
    scene = Scene(3.27, 0.2, 1.0)
    grid = Grid2D.choose(scene, Settings(), even=True)
    assert grid.n % 2 == 0 and Grid2D.choose(scene, Settings()).n % 2 == 1
    # the sphere off a crest: the whole grid, but an even one like the centred point's, so that
    # the points of an offset axis share one discretization
    off = run_point(
        Scene2D.waviness(scene.with_(delta_max=0.3), offset=0.3), Settings(grid_h=0.5, d_d=0.2)
    )
    assert off.resolution["symmetry"] == "none" and off.resolution["grid_n"] % 2 == 0
    with pytest.raises(ValueError, match="symmetry = 'half' is not one of auto, mirror, none"):
        Settings(symmetry="half")
    assert "symmetry" not in Settings().to_dict()  # old records' settings stay as they were
    s = Settings(symmetry="none")
    assert Settings.from_dict(s.to_dict()) == s
