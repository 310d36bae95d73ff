"""The flattening edge's diagnostic (``benchmarks/bench_prior.py --edge``) on solver-free data.

Each scene's "solver" s is Guduru's s at a known amplitude factor (a smooth trend times a
flattening factor, both on the diagnostic's 0.025 steps), so :func:`edge_factors` must find that
factor again and put each scene on the side of the edge it was made on.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

# the diagnostic lives with the benchmark that prints it
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_prior import DELTA_MAX, edge_factors

from solver.reference.cycle import pull_off_at_depths


def _scenes():
    """(xi1, xi2, mu, amplitude factor): far from the edge (q > 1.5) a trend near 0.9; near it
    (q < 1.5, mu in [2, 2.3)) the ripple held (0.9) above q = 0.45 and flattened (0.05) below."""
    far = [(3.0, 0.1, 2.0), (4.0, 0.1, 3.0), (5.0, 0.12, 5.0), (6.0, 0.15, 7.0), (3.5, 0.2, 6.0),
           (4.5, 0.14, 4.0)]  # fmt: skip
    near = [(8.0, 0.3, 2.1), (10.0, 0.35, 2.2), (15.0, 0.35, 2.05), (18.0, 0.3, 2.2),
            (20.0, 0.35, 2.25)]  # fmt: skip
    rows = [(*x, 0.9) for x in far]
    rows += [(a, b, m, 0.9 if m / (a * b) > 0.45 else 0.05) for a, b, m in near]
    return rows


def test_the_edge_diagnostic_finds_the_amplitude_factor_and_the_edge_it_was_made_with():
    rows = _scenes()
    X = np.array([r[:3] for r in rows])
    g = np.array([r[3] for r in rows])
    # s = ln(F_G(xi1, g xi2) / F_G(smooth)); the smooth sphere's Guduru pull-off is 0.5
    fc = np.array([pull_off_at_depths(a, t * b, [DELTA_MAX])[0]
                   for (a, b, _m), t in zip(X, g, strict=True)])  # fmt: skip
    d = {"test": {"X": X, "fc": fc, "smooth_fc": np.full(len(X), 0.5)}}
    r = edge_factors(d)
    assert r["n"] == len(rows)
    assert r["n_far"] == 6  # every far scene feeds the trend (its factor inside (0.05, 1))
    band = r["bands"][0]  # mu in [2, 2.3): the near scenes
    assert band["n"] == 5
    q = X[6:, 2] / (X[6:, 0] * X[6:, 1])
    flat = g[6:] < 0.5
    # the sides of the edge are the ones the scenes were made on (exact: the factors lie on the
    # diagnostic's steps, so each scene's own factor matches its s to round-off)
    assert band["q_flattened_max"] == float(q[flat].max())
    assert band["q_held_min"] == float(q[~flat].min())
    assert all(b["n"] == 0 for b in r["bands"][1:])
    assert r["n_near"] == 5 and r["split"]["q"] == 1.0  # made on q's side of the edge


def test_the_compact_table_prints_each_designs_scores_and_its_w_d_noise():
    """``bench_prior.py --compact`` (docs/benchmarks.md's side-by-side tables) prints the numbers
    of the ``--json`` output it is given, in their columns, and each prior fit's W_d noise."""
    from bench_prior import format_compact

    def fit(fc, z, noise):
        cal = {n: {"coverage95": 0.95, "max_abs_z": z} for n in
               ("log_pull_off_force", "asinh_dissipated_energy", "s")}  # fmt: skip
        return {"fc_median": fc, "fc_worst": 10 * fc, "regime": 0.99, "wd_median": 0.05,
                "z_worst": z, "calibration": cal, "depth_kappa": 1.0, "wd_noise": noise}  # fmt: skip

    grow = {"growing": True, "rmse_single": 0.1, "rmse_growing": 0.08}
    newer = {**fit(0.0015, 4.9, None), "fc_p95": 0.0123, "fc_over": 2}  # since fc_p95 / fc_over
    cols = [("grid", {"n_runs": 100, "plain": fit(0.2, 7.5, None), "prior": newer}),
            ("sobol", {"n_runs": 150, "plain": fit(0.0135, 5.5, None), "prior": fit(0.0012, 4.46, grow)})]  # fmt: skip
    lines = format_compact(cols).splitlines()
    assert "grid (100 runs)" in lines[0] and "sobol (150 runs)" in lines[0]
    row = dict((ln[:23].strip(), ln[23:].split()) for ln in lines[2:])
    assert row["F_c median error"] == ["20.00%", "0.15%", "1.35%", "0.12%", "0.50%"]
    assert row["worst |z|"] == ["7.50", "4.90", "5.50", "4.46", "4.00"]
    assert row["W_d noise"] == ["-", "growing"]
    # rows an older output lacks read "-"; these rows have no goal column
    assert row["F_c error, 95th pct"] == ["-", "1.23%", "-", "-"]
    assert row["scenes over 3%"] == ["-", "2", "-", "-"]


def test_the_bench_times_the_w_d_noise_choice_and_passes_its_answer_through(monkeypatch):
    """``wd_noise_s`` in ``bench_prior.py --json``: the wrapper the bench puts around the fit's
    W_d noise choice returns the choice's own answer and records one duration per call."""
    from bench_prior import _timed_wd_noise

    import study.surrogate.fit as fit_module

    real = fit_module.choose_wd_noise
    monkeypatch.setattr(fit_module, "choose_wd_noise", real)  # restored after the test
    spent = _timed_wd_noise()
    rng = np.random.default_rng(0)
    U = rng.uniform(0.0, 1.0, (30, 2))
    y = np.sin(3.0 * U[:, 0]) + 0.01 * rng.standard_normal(30)
    kw = {"folds": 5, "n_restarts": 0, "seed": 0}
    assert fit_module.choose_wd_noise(U, y, None, 0.0, **kw) == real(U, y, None, 0.0, **kw)
    assert len(spent) == 1 and spent[0] > 0.0
    # wrapping again wraps the real choice, not the wrapper (one record per call, not two)
    spent2 = _timed_wd_noise()
    fit_module.choose_wd_noise(U, y, None, 0.0, **kw)
    assert len(spent2) == 1 and len(spent) == 1


def test_the_demo_box_is_the_demo_studys_grid():
    """``bench_prior.py --box demo`` scores designs of the demo study's box: its grid is the
    preset's own (the same 252 points, to round-off of the log spacing), its bounds the preset's."""
    from bench_prior import BOXES, grid_spec

    from study.spec import SweepSpec, load_preset

    ours = SweepSpec.from_dict(grid_spec("demo")).points()
    demo = load_preset("demo").points()
    assert ours.shape == demo.shape == (252, 3)
    order = lambda p: p[np.lexsort(p.T[::-1])]  # noqa: E731
    np.testing.assert_allclose(order(ours), order(demo), rtol=1e-12)
    for j, name in enumerate(("xi1", "xi2", "mu")):
        assert BOXES["demo"]["bounds"][name] == (demo[:, j].min(), demo[:, j].max())


def test_the_demo_box_refuses_a_refine_design(monkeypatch):
    """``--box demo --refine``: refused in one argparse line (exit 2) before any solver run (the
    data step is replaced by one that fails, so the test fails fast without the refusal)."""
    import bench_prior

    def reached(*_a, **_k):
        raise AssertionError("--box demo --refine reached the solver runs")

    monkeypatch.setattr(bench_prior, "data", reached)
    with pytest.raises(SystemExit) as e:
        bench_prior.main(["--box", "demo", "--refine", "unused.npz"])
    assert e.value.code == 2
