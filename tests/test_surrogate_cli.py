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
from study.surrogate.quality import summary_line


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
            "--surrogate",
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
        ["query", "--surrogate", str(toy_model_file), "--xi1", "500", "--xi2", "0.1", "--mu", "1"],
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
        ["query", "--surrogate", str(toy_model_file), "--stdin", fmt], capsys, text, monkeypatch
    )
    assert rc == 0 and err == ""  # machine mode: the flag is in the record, stderr stays quiet
    recs = [json.loads(line) for line in out.splitlines()]
    ref = toy_model.predict(*np.array(pts).T)
    # The file's evaluator (study/surrogate/eval.py) sums k . alpha itself, the in-memory model
    # through scikit-learn: the same sum in another order, whose terms are up to ~2e3 times the
    # result (max |alpha| 2e3 for s), so they agree to round-off times that (2.8e-12 relative
    # seen on an AMD EPYC).
    np.testing.assert_allclose([r["s"] for r in recs], ref.s, rtol=1e-10, atol=1e-14)
    assert [r["extrapolated"] for r in recs] == [False, False, True]
    assert recs[2]["outside"] == ["mu"]


#: The SI options but the radius, for the error test below.
_SI_REST = ["--modulus", "3e9", "--work-of-adhesion", "0.05", "--eps", "4e-10", "--amplitude", "0",
            "--wavelength", "inf"]  # fmt: skip


@pytest.mark.parametrize(
    ("argv_extra", "stdin", "what"),
    [
        (["--stdin", "csv"], "a,b,c\n1,2,3\n", "header"),
        (["--stdin", "jsonl"], "\n\n", "no points"),
        (["--xi1", "1", "--xi2", "0.1"], None, "required"),
        (["--xi1", "1", "2", "--xi2", "0.1", "0.2", "0.3", "--mu", "1"], None, "equal counts"),
        (["--xi1", "-1", "--xi2", "0.1", "--mu", "1"], None, "xi1 = -1 must be >= 0"),
        (["--xi1", "0", "--xi2", "0.1", "--mu", "1"], None, "xi1 must be > 0"),  # log10 xi1
        # issue 25: a negative mu was answered with NaN, exit 0
        (["--xi1", "4", "--xi2", "0.1", "--mu", "-1"], None, "mu = -1 must be > 0"),
        # a negative number in exponent form is a value, not an option (was argparse's
        # "expected one argument"); a negative radius then gets the range error
        (["--si", "--radius", "-1e-6", *_SI_REST], None, "radius = -1e-06"),
        (["--radius", "1e-6", "--xi1", "1", "--xi2", "0.1", "--mu", "1"], None, "needs --si"),
        (["--si", "--radius", "1e-6"], None, "--modulus"),
        (["--si", "--radius", "-1", *_SI_REST], None, "radius = -1"),
    ],
)
def test_query_cli_bad_input_exits_2(toy_model_file, capsys, monkeypatch, argv_extra, stdin, what):
    rc, out, err = _run_cli(
        ["query", "--surrogate", str(toy_model_file), *argv_extra], capsys, stdin, monkeypatch
    )
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and what in err


@pytest.mark.parametrize(
    ("fmt", "text", "what"),
    [
        ("jsonl", '{"xi1": 1, "xi2": 0.1}\n', "line 2: missing mu"),
        ("jsonl", "not json\n", "line 2: not JSON"),
        ("jsonl", '{"xi1": -1, "xi2": 0.1, "mu": 1}\n', "line 2: xi1 = -1 must be >= 0"),
        ("jsonl", '{"xi1": 4, "xi2": 0.1, "mu": -1}\n', "line 2: mu = -1 must be > 0"),
        ("csv", "1,x,2\n", "line 3 xi2"),
    ],
)
def test_query_cli_stream_answers_a_bad_line_and_goes_on(
    toy_model_file, toy_model, capsys, monkeypatch, fmt, text, what
):
    """A bad line gets an error object on its own output line (with its line number); the lines
    around it are answered (exit status 1 at the end)."""
    good = {"xi1": 2.0, "xi2": 0.1, "mu": 1.5}
    row = json.dumps(good) + "\n" if fmt == "jsonl" else "2,0.1,1.5\n"
    pre = row if fmt == "jsonl" else "xi1,xi2,mu\n" + row  # the bad line: 2 (jsonl), 3 (csv)
    rc, out, err = _run_cli(
        ["query", "--surrogate", str(toy_model_file), "--stdin", fmt],
        capsys,
        pre + text + row,
        monkeypatch,
    )
    assert rc == 1 and err == ""
    recs = [json.loads(line) for line in out.splitlines()]
    assert len(recs) == 3
    bad = recs[1]
    assert set(bad) == {"line", "error"} and bad["line"] == 2 + (fmt == "csv"), bad
    assert what in bad["error"], bad
    ref = toy_model.predict(2.0, 0.1, 1.5)
    for r in (recs[0], recs[2]):
        assert r["pull_off_force"] == pytest.approx(float(ref.pull_off_force), rel=1e-12)


def test_query_cli_model_is_a_deprecated_alias(toy_model_file, capsys):
    argv = ["query", "--model", str(toy_model_file), "--xi1", "2", "--xi2", "0.1", "--mu", "1.5"]
    rc, out, err = _run_cli([*argv, "--json"], capsys)
    assert rc == 0 and json.loads(out)["xi1"] == 2.0
    assert err.count("\n") == 1 and "deprecated" in err and "--surrogate" in err
    rc, _, err = _run_cli([*argv, "--surrogate", str(toy_model_file)], capsys)
    assert rc == 2 and "once" in err


def test_query_cli_corrupt_model_exits_2(tmp_path, capsys):
    bad = tmp_path / "m.json"
    bad.write_text('{"schema": {"name": "ripple-adhesion-surrogate", "version": 99}}')
    rc, _, err = _run_cli(
        ["query", "--surrogate", str(bad), "--xi1", "1", "--xi2", "0", "--mu", "1"], capsys
    )
    assert rc == 2 and "schema version 99" in err and str(bad) in err


def test_fit_cli_on_a_store_like_dataset(tmp_path, capsys, monkeypatch):
    """``ripple fit`` end to end, with ``open_store`` swapped for the toy Dataset."""
    import study.store
    import study.store.schema

    ds = toy_dataset(toy_points(40), n_failed=2)
    monkeypatch.setattr(study.store, "open_store", lambda path, grid=None: ds)
    # (and the fit's first look at the store, which refuses a path that is none)
    monkeypatch.setattr(study.store.schema, "open_group", lambda path, mode="r": None)
    store = tmp_path / "toy.zarr"
    store.mkdir()
    out = tmp_path / "m.json"
    argv = ["fit", "--store", str(store), "--out", str(out), "--folds", "2", "--restarts", "1",
            "--prior", "none"]  # fmt: skip
    rc, text, err = _run_cli(argv, capsys)
    assert rc == 0, err
    assert "2-fold cross-validation" in text and "2 excluded" in text and out.exists()
    assert Path(load(out).provenance["store"]) == store.resolve()
    # Every command overwrites its outputs (the store is resumed, never overwritten); --force is
    # still accepted, with a note that it is no longer needed.
    out.write_text("{}")
    rc, _, err = _run_cli(argv, capsys)
    # stderr holds the fit's verdict alone, where it is not good (study.surrogate.quality)
    line = summary_line(load(out).quality)
    assert rc == 0 and err == ("" if line is None else f"ripple fit: {line}\n")
    assert load(out).X_train.shape[0] > 0
    rc, _, err = _run_cli([*argv, "--force"], capsys)
    assert rc == 0 and "no longer needed" in err


# --- physical units: ripple query --si ------------------------------------------------------------

#: R, E*, w, eps in SI with mu = 1.63 (inside the toy box); the ripple xi1 ~ 9.9, xi2 ~ 0.098.
_SI = {
    "radius": 1e-6,
    "modulus": 3e9,
    "work_of_adhesion": 0.05,
    "eps": 4e-10,
    "amplitude": 1e-10,
    "wavelength": 3.1e-8,
}


def _si_argv(model_file, **over):
    vals = {**_SI, **over}
    argv = ["query", "--surrogate", str(model_file), "--si"]
    for k, v in vals.items():
        if v is not None:
            argv += [f"--{k.replace('_', '-')}", str(v)]
    return argv


def test_query_si_converts_with_physical_scene(toy_model_file, toy_model, capsys):
    from solver.params import PhysicalScene

    rc, out, err = _run_cli([*_si_argv(toy_model_file), "--json"], capsys)
    assert rc == 0 and err == "", err
    r = json.loads(out)
    phys = PhysicalScene(1e-6, 3e9, 0.05, 4e-10, 1e-10, 3.1e-8)
    sc = phys.scene()
    assert (r["xi1"], r["xi2"], r["mu"], r["delta_max"]) == (sc.xi1, sc.xi2, sc.mu, 1.0)
    ref = toy_model.predict(sc.xi1, sc.xi2, sc.mu)
    assert r["pull_off_force"] == pytest.approx(float(ref.pull_off_force), rel=1e-12)
    assert r["pull_off_force_newton"] == pytest.approx(
        float(phys.force_n(ref.pull_off_force)), rel=1e-12
    )
    assert r["dissipated_energy_joule"] == pytest.approx(
        float(phys.energy_j(ref.dissipated_energy)), rel=1e-12
    )
    assert r["extrapolated"] is False and r["applicable_model"] == "surrogate"
    assert r["notes"] == []
    # the same keys in JSON lines on stdin, and the deepest approach in metres
    line = json.dumps({**_SI, "delta_max_m": 0.5 * phys.delta_unit_m})
    rc2, out2, _ = _run_cli_stdin(toy_model_file, line + "\n", capsys)
    r2 = json.loads(out2)
    assert rc2 == 0 and set(r2) == set(r) and r2["delta_max"] == pytest.approx(0.5, rel=1e-12)
    assert any("delta_max" in n for n in r2["notes"])


def _run_cli_stdin(model_file, text, capsys):
    old = sys.stdin
    sys.stdin = io.StringIO(text)
    try:
        return _run_cli(["query", "--surrogate", str(model_file), "--si", "--stdin", "jsonl"],
                        capsys)  # fmt: skip
    finally:
        sys.stdin = old


@pytest.mark.parametrize(
    ("eps", "model", "command"),
    [
        (8e-11, "bem", "ripple run"),  # mu = 8.2: above the box [0.5, 6], below the JKR side
        (4e-11, "guduru", "ripple analytic"),  # mu = 16.3 >= 10 and (12) holds: the JKR limit
        (1.5e-9, "bem", "ripple run"),  # mu = 0.43: below the box
    ],
)
def test_query_si_outside_the_mu_box_names_the_model(toy_model_file, capsys, eps, model, command):
    from solver.params import PhysicalScene

    mu = PhysicalScene(1e-6, 3e9, 0.05, eps).mu
    rc, out, err = _run_cli([*_si_argv(toy_model_file, eps=eps), "--json"], capsys)
    assert rc == 0, err
    r = json.loads(out)
    assert r["mu"] == pytest.approx(mu, rel=1e-12)
    assert r["extrapolated"] and "mu" in r["outside"]
    assert r["applicable_model"] == model and r["applicable_command"].startswith(command)
    assert any("outside" in n or "box" in n for n in r["notes"])


def test_query_si_beyond_the_solver_range(toy_model_file, capsys):
    """mu = 33 (> 20, which Scene refuses) is still answered: Guduru where his solution is
    valid, no model where neither (12) nor (13) holds."""
    rc, out, err = _run_cli([*_si_argv(toy_model_file, eps=2e-11), "--json"], capsys)
    r = json.loads(out)
    assert rc == 0 and r["mu"] > 20 and r["applicable_model"] == "guduru", err
    # a deep ripple with a non-monotonic gap whose troughs do not close: (12), (13) both fail
    rc, out, _ = _run_cli(
        [*_si_argv(toy_model_file, eps=2e-11, amplitude=5e-10, wavelength=1e-8), "--json"],
        capsys,
    )
    r = json.loads(out)
    assert rc == 0 and r["applicable_model"] == "none" and "extrapolate" in r["notes"][-1], r


def test_query_si_human_table(toy_model_file, toy_model, capsys):
    rc, out, err = _run_cli(_si_argv(toy_model_file), capsys)
    # in human mode the model's verdict, where it is not good, is the one line on stderr
    line = summary_line(toy_model.quality)
    assert rc == 0 and err == ("" if line is None else f"ripple query: {line}\n")
    assert " N (95%" in out and " J (95%" in out and "applicable model  surrogate" in out
