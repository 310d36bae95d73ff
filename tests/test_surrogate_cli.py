"""``ripple query`` and ``ripple fit``: the surrogate through the command line."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import toy_dataset, toy_points

from study.cli import main
from study.surrogate import load


def _run_cli(argv, capsys, stdin: str | None = None, monkeypatch=None):
    if stdin is not None:
        monkeypatch.setattr(sys, "stdin", io.StringIO(stdin))
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_query_cli_args_json(toy_model_file, toy_model, capsys):
    rc, out, err = _run_cli(
        [
            "query",
            "--model",
            str(toy_model_file),
            "--xi1",
            "1",
            "4",
            "--xi2",
            "0.3",
            "--mu",
            "2",
            "--json",
        ],
        capsys,
    )
    assert rc == 0 and err == ""
    recs = [json.loads(line) for line in out.splitlines()]
    assert len(recs) == 2
    ref = toy_model.predict([1.0, 4.0], 0.3, 2.0)
    np.testing.assert_allclose([r["pull_off_force"] for r in recs], ref.pull_off_force, 1e-12)
    assert all(r["extrapolated"] is False and r["outside"] == [] for r in recs)


def test_query_cli_human_warns_on_extrapolation(toy_model_file, capsys):
    rc, out, err = _run_cli(
        ["query", "--model", str(toy_model_file), "--xi1", "500", "--xi2", "0.1", "--mu", "1"],
        capsys,
    )
    assert rc == 0
    assert "warning: extrapolating" in err and "xi1 = 500" in err
    assert out.splitlines()[-1].rstrip().endswith("xi1")


@pytest.mark.parametrize("fmt", ["csv", "jsonl"])
def test_query_cli_stdin(toy_model_file, toy_model, capsys, monkeypatch, fmt):
    pts = [(1.0, 0.2, 1.0), (10.0, -0.4, 3.0), (2.0, 0.0, 100.0)]
    if fmt == "csv":
        text = "xi1,xi2,mu\n" + "\n".join(",".join(map(str, p)) for p in pts) + "\n"
    else:
        text = "\n".join(json.dumps(dict(zip(("xi1", "xi2", "mu"), p, strict=True))) for p in pts)
    rc, out, err = _run_cli(
        ["query", "--model", str(toy_model_file), "--stdin", fmt], capsys, text, monkeypatch
    )
    assert rc == 0 and err == ""  # machine mode: the flag is in the record, stderr stays quiet
    recs = [json.loads(line) for line in out.splitlines()]
    ref = toy_model.predict(*np.array(pts).T)
    np.testing.assert_allclose([r["s"] for r in recs], ref.s, rtol=1e-12, atol=1e-14)
    assert [r["extrapolated"] for r in recs] == [False, False, True]
    assert recs[2]["outside"] == ["mu"]


@pytest.mark.parametrize(
    ("argv_extra", "stdin", "what"),
    [
        (["--stdin", "jsonl"], '{"xi1": 1, "xi2": 0.1}\n', "missing mu"),
        (["--stdin", "jsonl"], "not json\n", "line 1: not JSON"),
        (["--stdin", "csv"], "a,b,c\n1,2,3\n", "header"),
        (["--stdin", "csv"], "xi1,xi2,mu\n1,x,2\n", "line 2 xi2"),
        (["--xi1", "1", "--xi2", "0.1"], None, "required"),
        (["--xi1", "1", "2", "--xi2", "0.1", "0.2", "0.3", "--mu", "1"], None, "equal counts"),
        (["--xi1", "-1", "--xi2", "0.1", "--mu", "1"], None, "> 0"),
    ],
)
def test_query_cli_bad_input_exits_2(toy_model_file, capsys, monkeypatch, argv_extra, stdin, what):
    rc, out, err = _run_cli(
        ["query", "--model", str(toy_model_file), *argv_extra], capsys, stdin, monkeypatch
    )
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and what in err


def test_query_cli_corrupt_model_exits_2(tmp_path, capsys):
    bad = tmp_path / "m.json"
    bad.write_text('{"schema": {"name": "ripple-adhesion-surrogate", "version": 99}}')
    rc, _, err = _run_cli(
        ["query", "--model", str(bad), "--xi1", "1", "--xi2", "0", "--mu", "1"], capsys
    )
    assert rc == 2 and "schema version 99" in err and str(bad) in err


def test_fit_cli_on_a_store_like_dataset(tmp_path, capsys, monkeypatch):
    """``ripple fit`` end to end, with ``open_store`` swapped for the toy Dataset."""
    import study.store

    ds = toy_dataset(toy_points(40), n_failed=2)
    monkeypatch.setattr(study.store, "open_store", lambda path, grid=None: ds)
    store = tmp_path / "toy.zarr"
    store.mkdir()
    out = tmp_path / "m.json"
    argv = ["fit", "--store", str(store), "--out", str(out), "--folds", "2", "--restarts", "1"]
    rc, text, err = _run_cli(argv, capsys)
    assert rc == 0, err
    assert "2-fold cross-validation" in text and "2 excluded" in text and out.exists()
    assert Path(load(out).provenance["store"]) == store.resolve()
    rc, _, err = _run_cli(argv, capsys)  # refuses to overwrite without --force
    assert rc == 2 and "--force" in err
