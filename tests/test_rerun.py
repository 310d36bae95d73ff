"""Reruns that cost what changed (``ripple demo`` on a finished demo): a finished store starts no
sweep, a model whose digest matches the store is not refitted, a figure drawn from the same model
and panels is not redrawn; and each of those notices a change.

The store's contents are swapped for the toy Dataset of conftest.py where the fit reads them (as
test_surrogate_cli.py does); the finished-store check reads a real store made by the writer.
"""

from __future__ import annotations

import json

import pytest
from conftest import toy_dataset, toy_points

from study.commands.demo import figure_is_current, figure_tag, finished_counts
from study.spec import load_preset
from study.surrogate.digest import model_is_current, stored_digest

SETTINGS = {"cv_folds": 0, "n_restarts": 0, "prior": None}


def test_a_store_with_nothing_pending_is_finished(tmp_path):
    import zarr

    from study.sweep.run import create_store_for

    spec, path = load_preset("tiny"), tmp_path / "t.zarr"
    create_store_for(spec, path)
    assert finished_counts(path, spec) is None  # every point pending: the sweep must run
    root = zarr.open_group(str(path), mode="r+")
    root["status"][:] = [1, 2, 1, 1]  # done, failed, done, done
    assert finished_counts(path, spec) is None  # a smooth reference still pending
    root["smooth_status"][:] = 1
    assert finished_counts(path, spec) == {"pending": 0, "done": 3, "failed": 1, "smooth": 2}
    # another study in the same place is not "finished": the sweep says what is wrong
    assert finished_counts(path, load_preset("small")) is None


@pytest.fixture
def toy_store(tmp_path, monkeypatch):
    """A store path whose contents the fit reads as ``state["ds"]`` (swap it to change them)."""
    import study.store

    state = {"ds": toy_dataset(toy_points(24, seed=2))}
    monkeypatch.setattr(study.store, "open_store", lambda path, grid=None: state["ds"])
    store = tmp_path / "toy.zarr"
    store.mkdir()
    return store, state


def test_a_model_is_current_until_its_store_or_settings_change(toy_store, tmp_path):
    from study.surrogate import fit_store

    store, state = toy_store
    model_path = tmp_path / "m.json"
    assert not model_is_current(model_path, store, **SETTINGS)  # no model yet
    fit_store(store, **SETTINGS).save(model_path)
    digest = stored_digest(model_path)
    assert digest is not None and len(digest) == 64
    assert model_is_current(model_path, store, **SETTINGS)
    # another fit setting: out of date
    assert not model_is_current(model_path, store, **{**SETTINGS, "n_restarts": 1})
    # one more point finished in the store: out of date
    state["ds"] = toy_dataset(toy_points(25, seed=2))
    assert not model_is_current(model_path, store, **SETTINGS)
    # a model file written before digests existed is never taken as current
    obj = json.loads(model_path.read_text())
    obj["fit_options"].pop("fit_digest")
    model_path.write_text(json.dumps(obj))
    assert stored_digest(model_path) is None
    assert not model_is_current(model_path, store, **SETTINGS)


def test_a_phase_diagram_records_what_it_was_drawn_from(toy_store, tmp_path):
    from study.commands.demo import FIGURE_KEY
    from study.plots.phase import plot_phase_diagram
    from study.surrogate import fit_store

    store, _ = toy_store
    model_path = tmp_path / "m.json"
    model = fit_store(store, **SETTINGS)
    model.save(model_path)
    png = tmp_path / "pd.png"
    tag = figure_tag(model_path, [1.0, 2.0])
    assert not figure_is_current(png, tag)  # not drawn yet
    plot_phase_diagram(model, png, [1.0, 2.0], n_grid=12, dpi=30, metadata={FIGURE_KEY: tag})
    assert figure_is_current(png, tag)
    # other panels, or another model: redrawn
    assert not figure_is_current(png, figure_tag(model_path, [1.0]))
    fit_store(store, **{**SETTINGS, "n_restarts": 1}).save(model_path)
    assert not figure_is_current(png, figure_tag(model_path, [1.0, 2.0]))


@pytest.mark.slow
@pytest.mark.cluster
@pytest.mark.timeout(600)
def test_demo_rerun_on_a_finished_demo_does_nothing_and_says_so(tmp_path, capsys):
    from study.cli import main

    argv = ["demo", "--preset", "tiny", "--out", str(tmp_path), "--workers", "1", "--no-progress"]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert "[2/3] GP surrogate <-" in first and "[3/3] phase diagram ->" in first
    assert main(argv) == 0
    again = capsys.readouterr().out
    assert "is finished (4 done, 0 failed, 2 smooth references): nothing to run" in again
    assert "not refitted" in again and "not redrawn" in again


def test_a_new_model_format_refits(monkeypatch):
    """The digest holds the model file's format version: a model written by a reader of
    another format (format 6 added the prior's flattening factor) is not current, even where the
    package's version number has not moved (the guard: the same store and settings, only
    SCHEMA_VERSION changed, give another digest)."""
    import study.surrogate.eval_check as ec
    from study.surrogate.digest import fit_digest

    ds = toy_dataset(toy_points(8))
    a = fit_digest(ds, SETTINGS)
    monkeypatch.setattr(ec, "SCHEMA_VERSION", ec.SCHEMA_VERSION - 1)
    assert fit_digest(ds, SETTINGS) != a
