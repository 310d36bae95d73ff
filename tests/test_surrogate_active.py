"""Adaptive sampling (``study.surrogate.active``): the straddle rule finds the regime boundary;
refine spends its budget."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from conftest import toy_dataset, toy_points, toy_s

import study.surrogate.active as active
from study.surrogate import fit_dataset
from study.surrogate.active import is_variance_pick, select_batch, sobol_candidates, straddle


@pytest.fixture(scope="module")
def coarse_model():
    # A coarse model (few points) has a wide uncertain band: a fair test of where picks go.
    return fit_dataset(toy_dataset(toy_points(24, seed=2)), cv_folds=0, n_restarts=2)


def test_straddle_formula():
    # kappa is the exact 97.5% normal quantile 1.959964, hence the 1e-4 absolute tolerance
    got = straddle([0.0, 1.0, -2.0], [1.0, 1.0, 1.0])
    np.testing.assert_allclose(got, [1.96, 0.96, -0.04], atol=1e-4)
    assert straddle(0.5, 0.1, threshold=0.5) == pytest.approx(1.959964 * 0.1, rel=1e-6)


def test_variance_picks_are_spread_evenly():
    picks = [is_variance_pick(i, 0.25) for i in range(12)]
    assert sum(picks) == 3 and picks[3] and picks[7] and picks[11]
    assert not any(is_variance_pick(i, 0.0) for i in range(10))
    assert all(is_variance_pick(i, 1.0) for i in range(10))


def test_sobol_candidates_fill_the_unit_cube():
    C = sobol_candidates(1000, seed=1)
    assert C.shape == (1024, 3) and C.min() >= 0 and C.max() <= 1


def test_straddle_selection_picks_points_near_the_boundary(coarse_model):
    pts = select_batch(coarse_model, 8, variance_fraction=0.0, n_candidates=2048, seed=1)
    assert pts.shape == (8, 3)
    cand = coarse_model.from_unit(sobol_candidates(2048, seed=1))
    s_pick = np.abs(toy_s(*pts.T))
    s_cand = np.abs(toy_s(*cand.T))
    # The boundary is s = 0.  Picks should sit far closer to it than a typical candidate: the
    # median |s| of the picks below a third of the candidates' median (measured ~0.1).
    assert np.median(s_pick) < np.median(s_cand) / 3
    # and inside the training box
    lo, hi = coarse_model.X_train.min(0), coarse_model.X_train.max(0)
    U = coarse_model.to_unit(pts)
    assert np.all(U >= lo - 1e-12) and np.all(U <= hi + 1e-12)


def test_believer_batch_spreads_points(coarse_model):
    pts = select_batch(coarse_model, 6, variance_fraction=0.0, seed=4)
    U = coarse_model.to_unit(pts)
    d = np.linalg.norm(U[:, None] - U[None], axis=-1) + np.eye(len(U))
    # Without the believer update all 6 picks would crowd at the acquisition maximum; with it
    # they are separated by a fair fraction of the unit cube.
    assert d.min() > 0.02


def test_select_batch_rejects_bad_arguments(coarse_model):
    with pytest.raises(ValueError, match="q ="):
        select_batch(coarse_model, 0)
    with pytest.raises(ValueError, match="variance_fraction"):
        select_batch(coarse_model, 2, variance_fraction=1.5)


def test_refine_spends_budget_in_batches(coarse_model, monkeypatch, tmp_path):
    """refine with a fake sweep (the toy oracle) and a fake store in memory."""
    state = {"X": coarse_model.X_raw.copy(), "calls": []}

    def fake_extend(store_path, points, **kw):
        state["calls"].append(len(points))
        state["X"] = np.vstack([state["X"], points])
        return {"n_appended": len(points)}

    def fake_fit_store(path, **kw):
        state["kw"] = kw
        return fit_dataset(toy_dataset(state["X"]), **{**kw, "n_restarts": 1})

    monkeypatch.setattr(active, "fit_store", fake_fit_store)
    model, added = active.refine(tmp_path, coarse_model, 7, batch=3, extend=fake_extend, cv_folds=3)
    assert state["calls"] == [3, 3, 1]
    # refits keep the model's own options, the smooth-sphere limit of the regime GP included
    assert state["kw"]["smooth_limit"] is True and state["kw"]["log_inputs"]["xi2"] is False
    assert added.shape == (7, 3) and len(model.X_train) == 24 + 7
    assert "targets" in model.validation  # cross-validated after the last batch only


@pytest.mark.slow
@pytest.mark.cluster
def test_refine_cli_on_a_real_store(tmp_path, capsys, dask_client):
    """``ripple refine`` through study.sweep.extend_sweep on a tiny real store (~1 min)."""
    from study.cli import main
    from study.store import open_store
    from study.sweep import run_sweep

    spec = {
        "axes": {
            "xi1": {"min": 3.0, "max": 6.0},
            "xi2": {"min": -0.15, "max": 0.15},
            "mu": [1.0],
        },
        "sample": {"method": "sobol", "n": 16, "seed": 0},
        "run": {"delta_max": 1.0},
        "solver": {"refine": 0.5},
    }
    store = tmp_path / "s.zarr"
    run_sweep(spec, store, client=dask_client, progress=False)
    m0, m1 = tmp_path / "m0.json", tmp_path / "m1.json"
    assert main(["fit", "--store", str(store), "--out", str(m0), "--folds", "0"]) == 0
    argv = [
        "refine",
        "--store",
        str(store),
        "--surrogate",
        str(m0),
        "--budget",
        "4",
        "--batch",
        "2",
    ]
    # through --scheduler: the CLI connects to the session's cluster instead of starting one
    sched = dask_client.scheduler.address
    assert main([*argv, "--out", str(m1), "--scheduler", sched]) == 0
    assert "added 4 points" in capsys.readouterr().out
    ds: xr.Dataset = open_store(store, grid=False)
    assert ds.sizes["point"] == 20 and (ds["status"].values == "done").sum() >= 18


def test_constant_input_stays_constant():
    """A study at one mu: candidates keep that mu and other mu values count as extrapolation."""
    X = toy_points(20, seed=3)
    X[:, 2] = 1.0
    model = fit_dataset(toy_dataset(X), cv_folds=0, n_restarts=1)
    pts = select_batch(model, 4, seed=0)
    np.testing.assert_array_equal(pts[:, 2], 1.0)
    p = model.predict(3.0, 0.1, [1.0, 1.5])
    assert p.outside["mu"].tolist() == [False, True]


def test_candidate_box_follows_the_given_bounds(coarse_model):
    """``bounds`` replaces the training box per input; picks stay inside it."""
    lo, hi = active.candidate_box(coarse_model)
    np.testing.assert_array_equal(lo, 0.0)
    np.testing.assert_array_equal(hi, [s.u_max for s in coarse_model.inputs])
    b = {"xi2": (-0.5, 0.25)}
    pts = select_batch(coarse_model, 6, bounds=b, variance_fraction=0.5, seed=2)
    assert np.all((pts[:, 1] >= -0.5 - 1e-12) & (pts[:, 1] <= 0.25 + 1e-12))
    U = coarse_model.to_unit(pts)  # the other inputs keep the training box
    assert np.all((U[:, [0, 2]] >= -1e-12) & (U[:, [0, 2]] <= 1 + 1e-12))
    with pytest.raises(ValueError, match="finite interval"):
        active.candidate_box(coarse_model, {"xi2": (0.3, -0.3)})


def test_study_bounds_reads_the_spec(tmp_path):
    from study.spec import SweepSpec
    from study.store import create_store

    spec = SweepSpec.from_dict(
        {
            "axes": {
                "xi1": {"min": 2.0, "max": 10.0},
                "xi2": {"min": -0.25, "max": 0.25},
                "mu": [1.0],
            },
            "sample": {"method": "sobol", "n": 8, "seed": 0},
        }
    )
    create_store(
        tmp_path / "s.zarr",
        spec_json=spec.canonical_json(),
        settings=spec.settings().to_dict(),
        points=spec.points(),
        smooth_mu=np.array([1.0]),
        smooth_kind="exact",
        delta_max=spec.delta_max,
    )
    b = active.study_bounds(tmp_path / "s.zarr")
    # the declared domain, not the extent of the 8 points (which stay inside it)
    assert b["xi1"] == (2.0, 10.0) and b["xi2"] == (-0.25, 0.25)
    assert b["mu"] == (1.0, 1.0)
    assert np.all((spec.points()[:, 1] > -0.25) & (spec.points()[:, 1] < 0.25))
