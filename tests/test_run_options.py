"""How a sweep runs, apart from what it computes (issue 30): ``[run] point_timeout_s`` and
``max_worker_losses`` in the spec and on the command line, and the forked child that enforces a
time limit (:mod:`study.isolation`).  No cluster."""

from __future__ import annotations

import os
import signal
import time

import pytest

from study.isolation import call_isolated
from study.spec import EXECUTION_KEYS, MAX_WORKER_LOSSES, SweepSpec

BASE = {"axes": {"xi1": [4.0], "xi2": [0.0], "mu": [1.0]}}


def test_execution_keys_parse_round_trip_and_stay_out_of_the_studys_identity():
    plain = SweepSpec.from_dict(BASE)
    assert plain.point_timeout_s is None and plain.max_worker_losses == MAX_WORKER_LOSSES
    timed = SweepSpec.from_dict({**BASE, "run": {"point_timeout_s": 600, "max_worker_losses": 5}})
    assert timed.point_timeout_s == 600.0 and timed.max_worker_losses == 5
    # the same study: a resume may change how it runs
    assert timed.canonical_json() == plain.canonical_json()
    assert not any(k in plain.canonical_json() for k in EXECUTION_KEYS)
    again = SweepSpec.from_dict(timed.to_dict())
    assert (again.point_timeout_s, again.max_worker_losses) == (600.0, 5)


@pytest.mark.parametrize(
    ("run", "match"),
    [
        ({"point_timeout_s": 0}, r"run\.point_timeout_s = 0 is outside \(0, inf\) seconds"),
        ({"point_timeout_s": -5}, r"run\.point_timeout_s = -5 is outside \(0, inf\)"),
        ({"point_timeout_s": float("inf")}, r"run\.point_timeout_s = inf is outside"),
        ({"point_timeout_s": "soon"}, r"run\.point_timeout_s = 'soon' is not a number"),
        ({"point_timeout_s": True}, r"run\.point_timeout_s must be a number of seconds"),
        ({"max_worker_losses": 0}, r"run\.max_worker_losses = 0 must be an integer >= 1"),
        ({"max_worker_losses": 2.5}, r"run\.max_worker_losses = 2.5 must be an integer >= 1"),
    ],
)
def test_bad_execution_keys_are_refused_by_name(run, match):
    with pytest.raises(ValueError, match=match):
        SweepSpec.from_dict({**BASE, "run": run})


def test_the_command_line_refuses_a_bad_limit_before_anything_starts(tmp_path, capsys):
    from study.cli import main

    store = tmp_path / "s.zarr"
    rc = main(["sweep", "--preset", "tiny", "--store", str(store), "--point-timeout", "-1"])
    assert rc == 2 and not store.exists()
    assert "point_timeout_s = -1.0 is outside (0, inf) seconds" in capsys.readouterr().err
    rc = main(["sweep", "--preset", "tiny", "--store", str(store), "--tls-cert", "c.pem"])
    assert rc == 2 and "--tls-ca-file, --tls-key missing" in capsys.readouterr().err


def test_isolated_call_returns_times_out_and_reports_a_crash():
    out = call_isolated(sum, ([1, 2, 3],), timeout_s=30)
    assert (out.kind, out.value) == ("ok", 6)
    # a loop in compiled code that never looks at signals: only the kill stops it
    from study.faults import _spin

    t0 = time.monotonic()
    out = call_isolated(_spin, (0.0,), timeout_s=0.5)
    # stopped at the limit; the slack (2 s) covers numba compiling the loop in the child
    assert out.kind == "timeout" and 0.5 <= out.elapsed_s < 2.5 and time.monotonic() - t0 < 3.0
    out = call_isolated(os.kill, (0, 0), timeout_s=30)  # (pid 0: the child's own group, signal 0)
    assert out.kind == "ok"
    # a child killed (the OOM killer's way) brings no result: crashed, and how
    out = call_isolated(lambda: os.kill(os.getpid(), signal.SIGKILL), timeout_s=30)
    assert out.kind == "crashed" and out.value == "killed by signal 9 (SIGKILL)"
    out = call_isolated(lambda: 1 / 0, timeout_s=30)
    assert out.kind == "error" and out.value.startswith("ZeroDivisionError")
