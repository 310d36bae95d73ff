"""One vocabulary across the commands: a surrogate file is ``--surrogate FILE`` (``--model FILE``
still read, with a one-line note), the solver choice ``--model`` (run, case), the store
``--store`` (``status`` also takes it as its one argument); outputs are overwritten by every
command (``fit --force`` is accepted with a note).  Parsing only: nothing is run."""

from __future__ import annotations

import pytest

from study.cli import build_parser
from study.commands._surrogate import surrogate_path


def _parse(argv):
    return build_parser(argv).parse_args(argv)


@pytest.mark.parametrize(
    "argv",
    [
        ["query", "--xi1", "1", "--xi2", "0", "--mu", "1"],
        ["refine", "--store", "s.zarr", "--budget", "2"],
        ["phase-diagram", "--out", "p.png"],
        ["bench", "accuracy"],
    ],
)
def test_surrogate_file_is_surrogate_everywhere(argv, capsys):
    cmd = argv[0]
    args = _parse([*argv, "--surrogate", "m.json"])
    assert surrogate_path(args, cmd) == "m.json" and capsys.readouterr().err == ""
    args = _parse([*argv, "--model", "m.json"])  # the old spelling, for now
    assert surrogate_path(args, cmd) == "m.json"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"ripple {cmd}: note:" in err and "--surrogate" in err


@pytest.mark.parametrize("cmd", ["run", "case"])
def test_model_is_the_solver_in_run_and_case(cmd):
    scene = ["--xi1", "0", "--xi2", "0", "--mu", "1"] if cmd == "run" else ["A2"]
    assert _parse([cmd, *scene, "--model", "2d"]).model == "2d"
    with pytest.raises(SystemExit):
        _parse([cmd, *scene, "--model", "m.json"])


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "--preset", "tiny"],
        ["fit", "--out", "m.json"],
        ["refine", "--surrogate", "m.json", "--budget", "2"],
        ["status"],
        ["bench", "accuracy"],
    ],
)
def test_store_is_store_everywhere(argv):
    assert _parse([*argv, "--store", "s.zarr"]).store == "s.zarr"


def test_status_still_takes_the_store_as_its_argument():
    args = _parse(["status", "s.zarr"])
    assert args.path == "s.zarr" and args.store is None
