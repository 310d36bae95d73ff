"""Benchmark of ``ripple query --stdin jsonl``: the cost of a line in a long stream (issue 25).

Units contract: times in seconds (per line in milliseconds); inputs xi1, xi2, mu dimensionless.

Three runs of one fresh process each, on the same model file, interleaved ``--repeat`` times
(best of each kept):

* ``one line``: the process's start, the model's load and factoring, one answer: the fixed cost
  that every stream pays once;
* ``stream``: ``--lines`` (default 10^4) JSON lines written to the pipe at once, as a program
  that has a table to ask about does: the reader answers every line already waiting as one
  vectorised batch;
* ``interactive``: ``--interactive`` lines (default 200) written one at a time, each after the
  previous answer was read (a client that asks one scene and waits): the latency of one line.

A line's cost in the stream is ``(stream - one line) / lines``; issue 25's goal is <= 0.3 ms
(the line-at-a-time reader of the previous version took 1-2 ms a line, the interactive cost
below).

Run::

    python benchmarks/bench_stream.py [--surrogate MODEL.json] [--lines 10000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _common import machine  # sets OMP/OpenBLAS/MKL/numba threads to 1 unless set

REPO = Path(__file__).resolve().parents[1]


def _ripple() -> list[str]:
    return [sys.executable, "-m", "study.cli"]


def _lines(model: Path, n: int, seed: int = 0) -> list[str]:
    from study.surrogate import eval as ev

    b = ev.bounds(ev.load_json(model))
    rng = np.random.default_rng(seed)
    cols = {k: rng.uniform(*b[k], n) for k in ("xi1", "xi2", "mu")}
    return [json.dumps({k: float(cols[k][i]) for k in cols}) + "\n" for i in range(n)]


def _batch(model: Path, lines: list[str]) -> float:
    t0 = time.perf_counter()
    out = subprocess.run(
        [*_ripple(), "query", "--surrogate", str(model), "--stdin", "jsonl"],
        input="".join(lines),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    dt = time.perf_counter() - t0
    if len(out.splitlines()) != len(lines):
        raise RuntimeError(f"{len(out.splitlines())} answers for {len(lines)} lines")
    return dt


def _interactive(model: Path, lines: list[str]) -> float:
    """Seconds for ``lines`` asked one at a time (each written after the last answer came)."""
    p = subprocess.Popen(
        [*_ripple(), "query", "--surrogate", str(model), "--stdin", "jsonl"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        bufsize=1,
    )
    p.stdin.write(lines[0])
    p.stdin.flush()
    p.stdout.readline()  # the start and the first answer are not counted
    t0 = time.perf_counter()
    for line in lines[1:]:
        p.stdin.write(line)
        p.stdin.flush()
        p.stdout.readline()
    dt = time.perf_counter() - t0
    p.stdin.close()
    p.wait()
    return dt / (len(lines) - 1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--surrogate", type=Path, default=REPO / "tests" / "data" / "surrogate_v2.json")
    ap.add_argument("--lines", type=int, default=10_000)
    ap.add_argument("--interactive", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    lines = _lines(args.surrogate, args.lines)
    one, many, inter = [], [], []
    for _ in range(args.repeat):  # interleaved: a busy spell disturbs all three alike
        one.append(_batch(args.surrogate, lines[:1]))
        many.append(_batch(args.surrogate, lines))
        inter.append(_interactive(args.surrogate, lines[: args.interactive]))
    per_line = (min(many) - min(one)) / args.lines
    res = {
        "model": str(args.surrogate),
        "n_train": len(json.loads(args.surrogate.read_text())["X_train"]),
        "lines": args.lines,
        "one_line_s": min(one),
        "stream_s": min(many),
        "stream_ms_per_line": per_line * 1e3,
        "interactive_ms_per_line": min(inter) * 1e3,
        "interactive_over_stream": min(inter) / per_line,
        "goal_ms_per_line": 0.3,
        "machine": machine(),
    }
    if args.json:
        print(json.dumps(res, indent=1))
    else:
        print(f"model {res['model']} ({res['n_train']} training runs)")
        print(f"  one line (start, load, answer)  {res['one_line_s']:.3f} s")
        print(f"  {args.lines} lines at once            {res['stream_s']:.3f} s: "
              f"{res['stream_ms_per_line']:.3f} ms a line (goal <= 0.3)")  # fmt: skip
        print(f"  one line at a time              {res['interactive_ms_per_line']:.3f} ms a "
              f"line ({res['interactive_over_stream']:.1f}x the stream's)")  # fmt: skip
        print(f"machine: {res['machine']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
