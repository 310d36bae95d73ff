"""Straight ripples (and an off-centre sphere) in studies (issue 26): the spec's surface and
offset, the store's record of them, the tasks, a model that knows its surface, and the refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import toy_dataset, toy_points

from study.cli import main
from study.spec import SweepSpec, load_preset

BASE = {"xi1": [3.27], "xi2": [0.0, 0.1], "mu": [1.0]}


def _spec(run=None, axes=None, solver=None) -> SweepSpec:
    return SweepSpec.from_dict(
        {"axes": {**BASE, **(axes or {})}, "run": run or {}, "solver": solver or {}}
    )


# --- the spec ------------------------------------------------------------------------------------


def test_the_spec_takes_a_surface_an_offset_and_an_offset_axis():
    s = _spec({"surface": "waviness", "offset": [0.5, -0.25]})
    assert s.geometry == ("waviness", (0.5, -0.25)) and s.is_2d
    assert json.loads(s.canonical_json())["run"] == {
        "delta_max": 1.0,
        "surface": "waviness",
        "offset": [0.5, -0.25],
    }
    assert SweepSpec.from_json(s.canonical_json()) == s
    ax = _spec({"surface": "waviness"}, {"offset_x": [0.0, 0.9]})
    assert ax.point_axes == ("xi1", "xi2", "mu", "offset_x") and ax.n_points == 4
    assert sorted(set(ax.points()[:, 3])) == [0.0, 0.9]
    # a concentric, centred spec keeps the canonical form (the identity) of every earlier study
    plain = _spec()
    assert not plain.is_2d and "surface" not in plain.canonical_json()
    assert _spec({"surface": "concentric", "offset": [0, 0]}).canonical_json() == (
        plain.canonical_json()
    )


@pytest.mark.parametrize(
    ("run", "axes", "solver", "match"),
    [
        ({"surface": "wavy"}, None, None, r"^run\.surface = 'wavy' is not one of concentric"),
        ({"surface": "height_map"}, None, None, r"^run\.surface"),
        ({"offset": [0.5]}, None, {"model": "axisym"}, r"^solver\.model = 'axisym' with run\.off"),
        ({"surface": "waviness"}, None, {"model": "axisym"}, r"^solver\.model = 'axisym'"),
        ({"offset": [0.5, 0], "stiffness": 2.0}, None, None, r"^run\.stiffness with run\.offset"),
        ({}, {"offset_x": [0.0, 1.0], "stiffness": [0.0]}, None, r"^run\.stiffness with axes"),
        ({"surface": "waviness"}, None, {"branches": "all"}, r"^solver\.branches = 'all'"),
        ({"offset": [0.5, 0]}, {"offset_x": [0.0]}, None, r"^axes\.offset_x and run\.offset"),
        ({"offset": [0.5, 0, 1]}, None, None, r"^run\.offset = \[0\.5, 0, 1\] must be \[x, y\]"),
        ({"offset": [200.0]}, None, None, r"^run\.offset\[0\] = 200 is outside .*\[-100, 100\]"),
        ({}, {"offset_x": [0.0, -101.0]}, None, r"^axes\.offset_x\[1\] = -101 is outside"),
    ],
)
def test_bad_surfaces_and_offsets_are_refused_by_name(run, axes, solver, match):
    with pytest.raises(ValueError, match=match):
        _spec(run, axes, solver)


def test_the_waviness_preset():
    s = load_preset("waviness")
    assert s.surface == "waviness" and s.n_points == 75
    assert set(s.axes["mu"].grid_values()) == {1.0, 1.5, 2.0}
    demo = load_preset("demo")
    for a in ("xi1", "xi2"):  # over the demo's ranges
        v, d = s.axes[a].grid_values(), demo.axes[a].grid_values()
        assert (v.min(), v.max()) == (d.min(), d.max())


# --- the store and the tasks ---------------------------------------------------------------------


def test_the_store_records_the_surface_and_grids_the_offset(tmp_path):
    from study.store import open_store, study_surface
    from study.store.schema import open_group
    from study.store.writer import StoreWriter
    from study.sweep import create_store_for, task_list

    spec = _spec({"surface": "waviness"}, {"offset_x": [0.0, 0.9]})
    create_store_for(spec, tmp_path / "w.zarr")
    root = open_group(tmp_path / "w.zarr")
    assert study_surface(root) == ("waviness", (0.0, 0.0))
    ds = open_store(tmp_path / "w.zarr")
    assert ds["pull_off_force"].dims == ("xi1", "xi2", "mu", "offset_x")
    assert ds.attrs["surface"] == "waviness" and ds["offset_x"].values.tolist() == [0.0, 0.9]
    tasks = task_list(StoreWriter(tmp_path / "w.zarr"), range(4), [0])
    assert tasks[0][0] == "smooth" and tasks[0][7] is None  # the smooth sphere has no surface
    geo = {t[1]: t[7] for t in tasks if t[0] == "point"}
    pts = spec.points()
    for i, g in geo.items():
        assert g == {"surface": "waviness", "offset": [pts[i, 3], 0.0]}
    # a fixed offset without an axis
    create_store_for(_spec({"offset": [0.4, 0.1]}), tmp_path / "c.zarr")
    assert study_surface(open_group(tmp_path / "c.zarr")) == ("concentric", (0.4, 0.1))


def test_an_old_store_reads_as_concentric(tmp_path):
    from study.store.schema import open_group, study_surface
    from study.store.writer import StoreWriter
    from study.sweep import create_store_for, task_list

    create_store_for(_spec(), tmp_path / "old.zarr")
    root = open_group(tmp_path / "old.zarr", mode="r+")
    del root.attrs["surface"], root.attrs["offset"]  # as a store written before issue 26
    assert study_surface(open_group(tmp_path / "old.zarr")) == ("concentric", (0.0, 0.0))
    tasks = task_list(StoreWriter(tmp_path / "old.zarr"), [0, 1], [0])
    assert all(t[7] is None for t in tasks)  # the task the solver got before


def test_a_worker_runs_the_study_surface_on_the_grid():
    # One real, tiny 2D point (11 x 11 cells of 0.5: coarse and flagged; ~1 s): the record says
    # which model ran, on which surface and offset.
    from study.workers import solve_point

    tiny = {"grid_n": 11, "grid_h": 0.5, "d_d": 0.3}
    geo = {"surface": "waviness", "offset": [0.9, 0.0]}
    rec = solve_point(0, 3.27, 0.1, 1.0, 0.2, tiny, "r", "point", geo)
    assert rec["status"] == "done", rec["message"]
    assert rec["model"] == "2d"
    assert rec["resolution"]["surface"] == "waviness"
    assert rec["resolution"]["offset"] == [0.9, 0.0]


# --- the model knows its surface -----------------------------------------------------------------


def _waviness_ds(n=12, **attrs):
    ds = toy_dataset(toy_points(n))
    ds.attrs.update({"delta_max": 1.0, "surface": "waviness", "offset": [0.0, 0.0], **attrs})
    return ds


def test_auto_prior_is_none_on_straight_ripples_and_says_why():
    from study.surrogate.training import choose_prior, training_arrays

    ds = _waviness_ds()
    prior, why = choose_prior(ds, training_arrays(ds))
    assert prior is None and "waviness" in why and "concentric" in why
    off = _waviness_ds(surface="concentric", offset=[0.5, 0.0])
    prior, why = choose_prior(off, training_arrays(off))
    assert prior is None and "centred" in why
    varied = ds.assign_coords(offset_x=("point", np.linspace(0.0, 1.0, 12)))
    with pytest.raises(ValueError, match="offset varies"):
        training_arrays(varied)


def test_the_model_file_names_its_surface_and_refuses_another(tmp_path, capsys):
    from study.surrogate import eval as ev
    from study.surrogate import fit_dataset, load
    from study.surrogate.surface import check_query

    with pytest.raises(ValueError, match=r"^prior = 'guduru': Guduru's cycle is that of concen"):
        fit_dataset(_waviness_ds(), prior="guduru", n_restarts=0, cv_folds=0)
    m = fit_dataset(_waviness_ds(), prior="auto", n_restarts=0, cv_folds=0)
    assert m.surface == {"kind": "waviness", "offset": [0.0, 0.0]}
    assert "plain GP: the surface is waviness" in m.fit_options["prior_choice"]
    path = m.save(tmp_path / "w.json")
    obj = json.loads(path.read_text())
    assert obj["schema"]["version"] >= 5 and obj["surface"]["kind"] == "waviness"
    assert load(path).surface == m.surface
    check_query(ev.load(path), "waviness")  # the model's own surface is answered
    argv = ["query", "--surrogate", str(path), "--xi1", "5", "--xi2", "0.1", "--mu", "1.2"]
    assert main(argv) == 2  # no --surface: the concentric surface, refused
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "this model describes waviness" in err[0]
    assert "--surface waviness" in err[0]
    assert main([*argv, "--surface", "waviness", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pull_off_force"] > 0
    assert main([*argv, "--surface", "waviness", "--offset", "0.5"]) == 2
    assert "offset by (0.5, 0)" in capsys.readouterr().err
    # an older file (no surface block) describes concentric ripples: a waviness query is refused
    del obj["surface"]
    obj["schema"]["version"] = 4
    old = tmp_path / "old.json"
    old.write_text(json.dumps(obj))
    assert load(old).surface["kind"] == "concentric"
    assert main(["query", "--surrogate", str(old), "--xi1", "5", "--xi2", "0.1", "--mu",
                 "1.2", "--surface", "waviness"]) == 2  # fmt: skip
    assert "this model describes concentric" in capsys.readouterr().err
    # a version-4 file with a surface block is not a file any version wrote
    obj["surface"] = {"kind": "waviness", "offset": [0, 0]}
    old.write_text(json.dumps(obj))
    with pytest.raises(ValueError, match="needs version 5"):
        ev.load(old)


def test_the_phase_diagram_refuses_guduru_on_straight_ripples(tmp_path, capsys):
    from study.surrogate import fit_dataset

    path = fit_dataset(_waviness_ds(), prior="auto", n_restarts=0, cv_folds=0).save(
        tmp_path / "w.json"
    )
    out = tmp_path / "pd.png"
    assert main(["phase-diagram", "--surrogate", str(path), "--out", str(out), "--guduru"]) == 2
    assert "--guduru: Guduru's solution is that of concentric" in capsys.readouterr().err
    assert not out.exists()


def test_a_tiny_waviness_sweep_end_to_end(tmp_path, dask_client):
    # 4 points (xi2 = 0: the smooth sphere, radial mesh; xi2 = 0.1 on a coarse 11 x 11 grid at
    # two offsets) and 1 smooth reference, through the sweep's own client and store.
    from study.store import open_store
    from study.sweep import run_sweep

    spec = _spec(
        {"surface": "waviness", "delta_max": 0.2},
        {"offset_x": [0.0, 0.9]},
        {"grid_n": 11, "grid_h": 0.5, "d_d": 0.3},
    )
    s = run_sweep(spec, tmp_path / "w.zarr", client=dask_client, progress=False)
    assert s["counts"]["done"] == 4, s
    ds = open_store(tmp_path / "w.zarr")
    assert ds["status"].dims == ("xi1", "xi2", "mu", "offset_x")
    models = ds["model"].values[0, :, 0, :]
    assert models[0].tolist() == ["axisym", "axisym"] and models[1].tolist() == ["2d", "2d"]
    assert np.all(np.isfinite(ds["pull_off_force"].values))
    res = [json.loads(r) for r in ds["resolution"].values[0, 1, 0, :]]
    assert [r["offset"] for r in res] == [[0.0, 0.0], [0.9, 0.0]]


def test_refine_refuses_a_model_of_another_surface(tmp_path):
    from study.surrogate import active, fit_dataset
    from study.sweep import create_store_for

    create_store_for(_spec({"surface": "waviness"}), tmp_path / "w.zarr")
    ds = _waviness_ds(surface="concentric")
    concentric = fit_dataset(ds, prior=None, n_restarts=0, cv_folds=0)
    with pytest.raises(ValueError, match=r"its study is waviness .* the model describes concen"):
        active._check_columns(tmp_path / "w.zarr", concentric)
    active._check_columns(tmp_path / "w.zarr", fit_dataset(_waviness_ds(), prior="auto",
                                                           n_restarts=0, cv_folds=0))  # fmt: skip
