"""The preload (delta_max) and the stage stiffness as dimensions of a study (issue 17): the spec, the
store's columns and gridded view, the surrogate's fourth input, ``ripple query --delta-max`` and
``ripple phase-diagram --delta-max``.  Tiny data: an analytic toy for the surrogate, no solver
runs (the sweep through the real solver is tests/test_sweep.py::test_delta_max_axis_sweep)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.stats import qmc

from study.spec import SweepSpec
from study.surrogate import eval as ev
from study.surrogate import fit_arrays, load

BASE = {"xi1": [4.0], "xi2": [0.0, 0.1], "mu": [1.0]}


# --- the spec -------------------------------------------------------------------------------------


def test_delta_max_axis_points_and_canonical_form():
    spec = SweepSpec.from_dict({"axes": {**BASE, "delta_max": [0.5, 2.0]}})
    assert spec.point_axes == ("xi1", "xi2", "mu", "delta_max")
    assert spec.delta_max is None and spec.n_points == 4
    # delta_max the fastest axis (after mu), as the store's grid_index says
    np.testing.assert_array_equal(spec.points()[:, 3], [0.5, 2.0, 0.5, 2.0])
    assert spec.grid_index().shape == (4, 4)
    canon = json.loads(spec.canonical_json())
    assert canon["axes"]["delta_max"] == [0.5, 2.0] and "delta_max" not in canon["run"]
    assert SweepSpec.from_json(spec.canonical_json()).canonical_json() == spec.canonical_json()


def test_a_study_without_the_new_axes_keeps_its_canonical_form():
    """Stores resume only when the canonical JSON matches: an earlier study's must not change."""
    spec = SweepSpec.from_dict({"axes": BASE, "run": {"delta_max": 1.0}})
    assert spec.canonical_json() == (
        '{"axes":{"mu":[1.0],"xi1":[4.0],"xi2":[0.0,0.1]},"run":{"delta_max":1.0},"solver":{}}'
    )
    assert spec.point_axes == ("xi1", "xi2", "mu") and spec.points().shape == (2, 3)


def test_sampled_delta_max_and_a_stiffness_axis():
    spec = SweepSpec.from_dict(
        {
            "axes": {**BASE, "delta_max": {"min": 0.5, "max": 2.0}, "stiffness": [0.0, math.inf]},
            "sample": {"n": 4, "seed": 1},
        }
    )
    pts = spec.points()
    assert pts.shape == (2 * 2 * 4, 5)  # (xi2 x stiffness) crossed with the 4-point sample
    assert np.all((pts[:, 3] >= 0.5) & (pts[:, 3] <= 2.0))
    assert set(pts[:, 4]) == {0.0, math.inf}
    assert "stiffness" not in spec.settings().to_dict()  # each point carries its own K


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ({"axes": {"delta_max": [0.0]}}, r"axes.delta_max\[0\] = 0 is outside the allowed range"),
        ({"axes": {"delta_max": [-1.0]}}, r"outside the allowed range \(0, 5\]"),
        ({"axes": {"stiffness": [-1.0]}}, r"axes.stiffness\[0\] = -1.0 is outside \[0, inf\]"),
        ({"axes": {"delta_max": [1.0]}, "run": {"delta_max": 1.0}}, "give delta_max once"),
        ({"axes": {"stiffness": [1.0]}, "run": {"stiffness": 1.0}}, "give stiffness once"),
        ({"axes": {"stiffness": {"min": 0.0, "max": math.inf, "num": 2}}}, "finite min and max"),
        ({"run": {"delta_max": 0.0}}, r"run.delta_max = 0 is outside the allowed range"),
        ({"run": {"stiffness": -2.0}}, r"run.stiffness = -2.0 is outside \[0, inf\]"),
    ],
)
def test_bad_preload_or_stiffness_is_refused_by_name(extra, match):
    raw = {
        "axes": {**BASE, **extra.get("axes", {})},
        **({"run": extra["run"]} if "run" in extra else {}),
    }
    with pytest.raises(ValueError, match=match):
        SweepSpec.from_dict(raw)


# --- the store: columns and the gridded view (no solver runs) ------------------------------------


def test_store_with_a_delta_max_axis_opens_gridded(tmp_path):
    from study.store import open_store
    from study.store.schema import open_group, point_axes, reference_delta_max
    from study.sweep import create_store_for

    spec = SweepSpec.from_dict({"axes": {**BASE, "delta_max": [0.5, 1.0, 2.0]}})
    create_store_for(spec, tmp_path / "s.zarr")
    root = open_group(tmp_path / "s.zarr")
    assert point_axes(root) == spec.point_axes
    assert reference_delta_max(root) == 0.5  # the smooth references at the axis' smallest value
    ds = open_store(tmp_path / "s.zarr")
    assert ds["pull_off_force"].dims == ("xi1", "xi2", "mu", "delta_max")
    np.testing.assert_array_equal(ds["delta_max"].values, [0.5, 1.0, 2.0])
    flat = open_store(tmp_path / "s.zarr", grid=False)
    np.testing.assert_array_equal(flat["delta_max"].values, spec.points()[:, 3])
    assert "delta_max" in flat.coords


def test_a_store_without_the_attribute_reads_as_before(tmp_path):
    """Stores written before point_axes existed have no such attribute: xi1, xi2, mu."""
    from study.store.schema import CORE_AXES, open_group, point_axes
    from study.sweep import create_store_for

    create_store_for(SweepSpec.from_dict({"axes": BASE}), tmp_path / "old.zarr")
    root = open_group(tmp_path / "old.zarr", mode="r+")
    del root.attrs["point_axes"], root.attrs["smooth_delta_max"]  # as an earlier store
    assert point_axes(root) == CORE_AXES
    from study.store import open_store
    from study.store.writer import StoreWriter
    from study.sweep import task_list

    assert open_store(tmp_path / "old.zarr")["pull_off_force"].dims == ("xi1", "xi2", "mu")
    tasks = task_list(StoreWriter(tmp_path / "old.zarr"), [0, 1], [0])
    assert [t[5] for t in tasks] == [1.0, 1.0, 1.0] and all(
        t[6] is None and t[7] is None for t in tasks
    )


# --- the surrogate's fourth input -----------------------------------------------------------------


def _toy(n=32, seed=5):
    """An analytic toy whose s grows with delta_max, so the fit has a preload to learn."""
    u = qmc.Sobol(d=4, scramble=True, seed=seed).random_base2(int(np.log2(n)))
    X = np.column_stack(
        [2 * 6 ** u[:, 0], -0.3 + 0.6 * u[:, 1], 0.8 + 1.2 * u[:, 2], 0.5 + 1.5 * u[:, 3]]
    )
    s = X[:, 1] * np.cos(np.log(X[:, 0])) * X[:, 3]
    fs = 0.55 * np.ones(len(X))
    return (
        X,
        fs * np.exp(s),
        0.01 + 0.02 * np.abs(X[:, 1]),
        {"mu": [0.8, 2.0], "pull_off_force": [0.55, 0.55]},
    )


@pytest.fixture(scope="module")
def dm_model():
    X, fc, wd, table = _toy()
    return fit_arrays(X, fc, wd, table, n_restarts=1, cv_folds=0)


def test_fit_with_a_delta_max_input(dm_model, tmp_path):
    assert dm_model.input_names == ("xi1", "xi2", "mu", "delta_max")
    assert dm_model.fit_options["delta_max"] is None and dm_model.study_delta_max is None
    X, fc, _, _ = _toy()
    p = dm_model.predict(*X.T[:3], delta_max=X[:, 3])
    # at the training points the GP interpolates its (noise-free) toy: the WhiteKernel's floor
    # leaves ~1e-3 relative at most
    np.testing.assert_allclose(p.pull_off_force, fc, rtol=2e-3)
    with pytest.raises(ValueError, match="delta_max is an input of this model"):
        dm_model.predict(3.0, 0.1, 1.0)
    with pytest.raises(ValueError, match=r"delta_max = 0 must be > 0"):
        dm_model.predict(3.0, 0.1, 1.0, delta_max=0.0)
    out = dm_model.predict(3.0, 0.1, 1.0, delta_max=5.0)
    assert out.outside["delta_max"] and out.extrapolated  # the API flags, like any input
    path = dm_model.save(tmp_path / "m.json")
    assert json.loads(path.read_text())["schema"]["version"] >= 4  # (4: the delta_max input)
    m2, num = load(path), ev.load(path)
    q = (np.array([2.5, 9.0]), np.array([0.2, -0.1]), np.array([1.0, 1.7]))
    dm = np.array([0.7, 1.8])
    a = m2.predict(*q, delta_max=dm)
    b = ev.predict(num, *q, delta_max=dm)
    # the same formulas in scikit-learn and in numpy: round-off only
    np.testing.assert_allclose(a.pull_off_force, b["pull_off_force"], rtol=1e-10)
    np.testing.assert_allclose(a.s_std, b["s_std"], rtol=1e-8, atol=1e-12)
    assert list(ev.records(b)[0])[:4] == ["xi1", "xi2", "mu", "delta_max"]


def test_a_three_input_model_answers_only_at_its_delta_max():
    X, fc, wd, table = _toy()
    m = fit_arrays(X[:, :3], fc, wd, table, n_restarts=0, cv_folds=0, delta_max=1.0)
    assert m.study_delta_max == 1.0
    a = m.predict(3.0, 0.1, 1.0)
    b = m.predict(3.0, 0.1, 1.0, delta_max=1.0)
    assert b.pull_off_force == a.pull_off_force and float(b.delta_max) == 1.0
    with pytest.raises(ValueError, match="fitted at the single delta_max = 1"):
        m.predict(3.0, 0.1, 1.0, delta_max=2.0)


def test_prior_with_a_varying_delta_max_is_refused():
    X, fc, wd, table = _toy()
    with pytest.raises(ValueError, match="needs a single delta_max"):
        fit_arrays(X, fc, wd, table, n_restarts=0, cv_folds=0, prior="guduru")


def test_refine_picks_points_over_delta_max(dm_model):
    from study.surrogate.active import select_batch

    pts = select_batch(dm_model, 4, n_candidates=256, bounds={"delta_max": (0.5, 2.0)})
    assert pts.shape == (4, 4)
    assert np.all((pts[:, 3] >= 0.5 - 1e-12) & (pts[:, 3] <= 2.0 + 1e-12))


# --- the CLI ---------------------------------------------------------------------------------------


def test_query_delta_max(dm_model, tmp_path, capsys):
    from study.cli import main

    path = dm_model.save(tmp_path / "m.json")
    args = ["query", "--surrogate", str(path), "--xi1", "3", "--xi2", "0.1", "--mu", "1", "--json"]
    assert main([*args, "--delta-max", "0.6", "1.9"]) == 0
    recs = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["delta_max"] for r in recs] == [0.6, 1.9]
    want = ev.predict(ev.load(path), 3.0, 0.1, 1.0, delta_max=np.array([0.6, 1.9]))
    assert [r["pull_off_force"] for r in recs] == list(want["pull_off_force"])
    assert main(args) == 2
    assert "delta_max is an input of this model" in capsys.readouterr().err
    assert main([*args, "--delta-max", "3"]) == 2
    lo, hi = dm_model.bounds["delta_max"]
    assert f"delta_max = 3 is outside the model's range [{lo:g}, {hi:g}]" in capsys.readouterr().err


def test_phase_diagram_delta_max(dm_model, tmp_path, capsys):
    from study.cli import main
    from study.phase import phase_panels

    path = dm_model.save(tmp_path / "m.json")
    out = tmp_path / "p.png"
    assert main(["phase-diagram", "--surrogate", str(path), "--out", str(out), "--grid", "12",
                 "--mu", "1", "--delta-max", "1.5"]) == 0  # fmt: skip
    assert out.stat().st_size > 0
    (panel,) = phase_panels(dm_model, [1.0], n_grid=12, delta_max=1.5)
    p = dm_model.predict(panel.xi1[3], panel.xi2[5], 1.0, delta_max=1.5)
    assert panel.delta_max == 1.5 and panel.ratio[5, 3] == pytest.approx(
        float(p.strengthening_ratio), rel=1e-12
    )
    assert main(["phase-diagram", "--surrogate", str(path), "--out", str(out), "--grid", "12",
                 "--delta-max", "9"]) == 2  # fmt: skip
    assert "delta_max = 9 is outside the model's range" in capsys.readouterr().err


# --- load control: W_d is null, the model has no W_d GP ------------------------------------------


def test_a_load_controlled_study_fits_without_a_wd_gp(tmp_path, capsys):
    """Under load control (stiffness 0) the solver's W_d is null at every point: the fit keeps the
    points for F_c and s and leaves the W_d GP out (format 4); W_d answers are NaN / null."""
    from conftest import toy_dataset, toy_points

    from study.cli import main
    from study.surrogate import fit_dataset

    X = toy_points(24)
    ds = toy_dataset(X)
    ds["dissipated_energy"] = ds["dissipated_energy"] * np.nan  # as a load-controlled store
    ds = ds.assign_coords(stiffness=("point", np.zeros(len(X))))
    m = fit_dataset(ds, n_restarts=0, cv_folds=3)
    assert set(m.gps) == {"log_pull_off_force", "s"} and m.training["n_points"] == 24
    assert "asinh_dissipated_energy" not in m.validation["targets"]
    from study.surrogate import format_report

    assert "W_d: no GP" in format_report(m)
    p = m.predict(X[:3, 0], X[:3, 1], X[:3, 2])
    assert np.all(np.isnan(p.dissipated_energy)) and np.all(np.isfinite(p.pull_off_force))
    path = m.save(tmp_path / "lc.json")
    obj = json.loads(path.read_text())
    assert obj["schema"]["version"] >= 4 and "asinh_dissipated_energy" not in obj["targets"]
    q = ev.predict(ev.load(path), X[:3, 0], X[:3, 1], X[:3, 2])
    # the same GPs in scikit-learn and numpy: round-off only
    np.testing.assert_allclose(q["pull_off_force"], load(path).predict(*X[:3].T).pull_off_force,
                               rtol=1e-10)  # fmt: skip
    assert main(["query", "--surrogate", str(path), "--xi1", str(X[0, 0]), "--xi2",
                 str(X[0, 1]), "--mu", str(X[0, 2]), "--json"]) == 0  # fmt: skip
    rec = json.loads(capsys.readouterr().out)
    assert rec["dissipated_energy"] is None and rec["pull_off_force"] > 0
    mixed = ds.assign_coords(stiffness=("point", np.r_[np.zeros(12), np.ones(12)]))
    with pytest.raises(ValueError, match="stage stiffness varies"):
        fit_dataset(mixed, n_restarts=0, cv_folds=0)


def test_refine_refits_with_the_models_prior(dm_model, monkeypatch, tmp_path):
    """A physics-informed model stays physics-informed through refine's refits (it used to come
    back as the plain GP: the refit's options had no prior)."""
    import copy

    from study.surrogate import active

    model = copy.copy(dm_model)
    model.fit_options = {**dm_model.fit_options, "prior": "guduru"}
    seen = []

    def fake_fit_store(path, **kw):
        seen.append(kw)
        return dm_model

    monkeypatch.setattr(active, "fit_store", fake_fit_store)
    active.refine(tmp_path, model, 2, batch=1, extend=lambda *a, **k: None, cv_folds=0)
    assert [kw.get("prior") for kw in seen] == ["guduru", "guduru"]
