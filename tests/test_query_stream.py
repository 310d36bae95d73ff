"""``ripple query --stdin jsonl`` as a service: a fresh process answers each line while its stdin
stays open (one flushed line per input line), a bad line gets an error object and the stream goes
on; the JavaScript client of ``examples/query_client.js`` (docs/surrogate.md's) against it where node is
on the machine."""

from __future__ import annotations

import json
import os
import select
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _ripple() -> list[str]:
    exe = shutil.which("ripple") or shutil.which("ripple", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "study.cli"]


def _read_line(proc: subprocess.Popen, timeout: float = 60.0) -> str:
    """One line of the child's stdout, failing if none comes while its stdin is still open."""
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    assert ready, f"no answer within {timeout} s with the pipe open (not streaming?)"
    return proc.stdout.readline()


@pytest.mark.skipif(not hasattr(select, "poll"), reason="select on pipes needs a POSIX system")
def test_stream_answers_each_line_while_the_pipe_stays_open(toy_model_file, toy_model):
    proc = subprocess.Popen(
        [*_ripple(), "query", "--surrogate", str(toy_model_file), "--stdin", "jsonl"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        bufsize=1,
    )
    try:
        answers = []
        for line in (
            '{"xi1": 2, "xi2": 0.1, "mu": 1.5}',
            "{oops",
            '{"xi1": 4, "xi2": 0.2, "mu": 2}',
        ):
            proc.stdin.write(line + "\n")
            proc.stdin.flush()
            answers.append(json.loads(_read_line(proc)))  # before the next line is written
        proc.stdin.close()
        assert proc.wait(timeout=60) == 1  # a bad line was answered with an error object
    finally:
        proc.kill()
    assert answers[1]["line"] == 2 and "not JSON" in answers[1]["error"]
    ref = toy_model.predict([2.0, 4.0], [0.1, 0.2], [1.5, 2.0])
    for a, f in zip((answers[0], answers[2]), ref.pull_off_force, strict=True):
        assert a["pull_off_force"] == pytest.approx(float(f), rel=1e-12)


@pytest.mark.skipif(shutil.which("node") is None, reason="node (JavaScript) is not on this machine")
def test_javascript_client(toy_model_file, toy_model):
    cmd = _ripple()
    if len(cmd) > 1:
        pytest.skip("no ripple console script to hand to the client")
    out = subprocess.run(
        ["node", str(REPO / "examples" / "query_client.js"), str(toy_model_file), cmd[0]],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ},
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == 3
    ref = toy_model.predict(10.0, 0.1, [1.0, 1.5, 2.0])
    for line, f in zip(lines, ref.pull_off_force, strict=True):
        assert f"F_c {float(f):.4f}" in line, line
