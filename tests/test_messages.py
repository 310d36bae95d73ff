"""What the commands say on the paths a user takes: a wrong store path, a mu beyond the solver,
a seed case without a published number, a case where Guduru's solution is invalid, the help.

Each message is checked for what it must tell the user (the path, what it is, what to do); the
commands run in-process through :func:`study.cli.main` (a second for the solver's two short runs).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from study.cli import main


@pytest.fixture
def wrong_stores(tmp_path):
    """A regular file, an empty folder, a lone Zarr array and a Zarr group of another layout."""
    import zarr

    f = tmp_path / "afile"
    f.write_text("not a store\n")
    empty = tmp_path / "empty"
    empty.mkdir()
    arr = tmp_path / "array.zarr"
    zarr.create_array(str(arr), shape=(3,), dtype="f8")
    grp = tmp_path / "other.zarr"
    zarr.open_group(str(grp), mode="w").attrs["made_by"] = "someone else"
    return {
        f: "is a file, not a study store",
        empty: "is an empty folder, not a study store",
        arr: "not a study store (the folder `ripple sweep --store PATH` writes): it holds one Zarr array",
        grp: "is a Zarr group but not a study store",
    }


@pytest.mark.parametrize("command", ["status", "fit"])
def test_a_path_that_is_no_store_is_named_in_our_words(wrong_stores, tmp_path, capsys, command):
    for path, said in wrong_stores.items():
        argv = [command, "--store", str(path)]
        if command == "fit":
            argv += ["--out", str(tmp_path / "m.json")]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert str(path) in err and said in err, err
        assert "No group found" not in err  # (zarr's words)
    # nothing stored is lost: the foreign group and the file are left as they were
    for path in wrong_stores:
        assert path.exists()


def test_fit_refuses_a_wrong_store_before_loading_the_surrogate(tmp_path):
    # the fit's libraries (scikit-learn) took most of its 10 s to fail: the store is checked first
    f = tmp_path / "afile"
    f.write_text("x")
    code = (
        "import sys; from study.cli import main; "
        f"rc = main(['fit', '--store', {str(f)!r}, '--out', 'm.json']); "
        "print(rc, 'sklearn' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["2", "False"], out.stdout + out.stderr


def test_surrogate_path_that_is_a_folder_is_refused_by_name(tmp_path, capsys):
    argv = ["query", "--surrogate", str(tmp_path), "--xi1", "10", "--xi2", "0.1", "--mu", "1.2"]
    assert main(argv) == 2
    assert "is a folder, not a model file" in capsys.readouterr().err


def test_run_mu_beyond_the_solver_points_to_ripple_analytic(capsys):
    assert main(["run", "--xi1", "10", "--xi2", "0.1", "--mu", "50"]) == 2
    err = capsys.readouterr().err
    # the range, and where Guduru's solution is valid (here: (12) holds) the command that applies
    assert "mu = 50 is outside the solver's range (0, 20]" in err
    assert "ripple analytic --xi1 10 --xi2 0.1" in err
    # A4's ripple (neither (12) nor (13)): no analytic limit to point to, and it says why
    assert main(["run", "--a1", "0.08", "--a2", "0.007", "--a3", "0.025", "--mu", "50"]) == 2
    err = capsys.readouterr().err
    assert "ripple analytic" not in err and "neither (12) nor (13)" in err


def test_run_prints_the_mesh_the_run_reached():
    from study.commands._point import _annuli

    # a mesh that moved with the contact: its largest size, not its first
    moved = {"n_nodes": 70, "n_nodes_max": 233, "n_remesh": 12, "mesh": "adaptive"}
    assert _annuli(moved) == "233 annuli at most (adaptive mesh from 70, 12 remeshes)"
    assert _annuli({"n_nodes": 72, "mesh": "uniform"}) == "72 annuli"


def test_case_prints_no_none_and_says_where_guduru_is_invalid(capsys):
    quick = ["--refine", "0.3", "--delta-max", "0.3"]  # the lines printed are what is checked
    assert main(["case", "A2", *quick]) == 0
    out = capsys.readouterr().out
    assert "None" not in out and "pull_off_seed" not in out  # the seed gives A2 no number
    assert "guduru_valid     True" in out
    main(["case", "A4", *quick])
    out = capsys.readouterr().out
    assert "guduru_valid     False" in out
    assert "neither (12) nor (13) holds" in out and "pull_off_guduru" in out


def test_help_has_no_markup(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert ":mod:" not in out and "``" not in out
    assert "rippled elastic half-space" in out
