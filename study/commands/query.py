"""``ripple query``: evaluate a surrogate model file at points given as arguments or on stdin.

With ``--stdin csv`` (header ``xi1,xi2,mu``) or ``--stdin jsonl`` (objects with keys ``xi1``,
``xi2``, ``mu``) it reads points from standard input and writes one JSON object per point on
standard output, for other codes' pipes.  Every answer carries ``extrapolated`` and ``outside`` (the
inputs outside the training box); human mode also warns on stderr.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys

import numpy as np

HELP = "query a surrogate model: F_c, W_d, regime probability, with extrapolation flags"

_HUMAN = (
    ("pull_off_force", "F_c"),
    ("pull_off_force_lo95", "F_c lo95"),
    ("pull_off_force_hi95", "F_c hi95"),
    ("dissipated_energy", "W_d"),
    ("s", "s"),
    ("s_std", "s std"),
    ("p_strengthening", "P(strong)"),
    ("pull_off_smooth", "F_c,smooth"),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", required=True, help="model file written by `ripple fit`")
    parser.add_argument("--xi1", type=float, nargs="+", help="ripple wavenumber(s) xi1")
    parser.add_argument("--xi2", type=float, nargs="+", help="ripple amplitude(s) xi2")
    parser.add_argument("--mu", type=float, nargs="+", help="Tabor parameter(s) mu")
    parser.add_argument(
        "--stdin",
        choices=("csv", "jsonl"),
        help="read points from stdin (CSV with header xi1,xi2,mu, or JSON lines); JSON lines out",
    )
    parser.add_argument("--json", action="store_true", help="JSON lines on stdout")


def _number(v, what: str) -> float:
    if isinstance(v, bool):
        raise ValueError(f"{what}: {v!r} is not a number")
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: {v!r} is not a number") from None
    if not np.isfinite(x):
        raise ValueError(f"{what}: {v!r} is not finite")
    return x


def read_points(text: str, fmt: str) -> np.ndarray:
    """Parse stdin text into an ``(n, 3)`` array; ``ValueError`` names the bad line."""
    rows = []
    if fmt == "csv":
        reader = csv.DictReader(io.StringIO(text))
        fields = [f.strip() for f in (reader.fieldnames or [])]
        missing = [k for k in ("xi1", "xi2", "mu") if k not in fields]
        if missing:
            raise ValueError(f"CSV header must name xi1,xi2,mu; missing {', '.join(missing)}")
        reader.fieldnames = fields
        for i, row in enumerate(reader, start=2):
            rows.append([_number(row[k], f"line {i} {k}") for k in ("xi1", "xi2", "mu")])
    else:
        for i, line in enumerate(text.splitlines(), start=1):
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ValueError(f"line {i}: not JSON ({exc.msg})") from None
            if not isinstance(obj, dict):
                raise ValueError(f"line {i}: expected an object with xi1, xi2, mu")
            miss = [k for k in ("xi1", "xi2", "mu") if k not in obj]
            if miss:
                raise ValueError(f"line {i}: missing {', '.join(miss)}")
            rows.append([_number(obj[k], f"line {i} {k}") for k in ("xi1", "xi2", "mu")])
    if not rows:
        raise ValueError("no points on stdin")
    return np.asarray(rows, dtype=float)


def run(args: argparse.Namespace) -> int:
    from study.surrogate import load

    given = [a is not None for a in (args.xi1, args.xi2, args.mu)]
    if args.stdin:
        if any(given):
            raise ValueError("give points either as --xi1/--xi2/--mu or on --stdin, not both")
        P = read_points(sys.stdin.read(), args.stdin)
        xi1, xi2, mu = P[:, 0], P[:, 1], P[:, 2]
    else:
        if not all(given):
            raise ValueError("--xi1, --xi2 and --mu are all required (or use --stdin csv|jsonl)")
        xi1, xi2, mu = (np.asarray(v, dtype=float) for v in (args.xi1, args.xi2, args.mu))
        lens = {len(xi1), len(xi2), len(mu)} - {1}
        if len(lens) > 1:
            raise ValueError(
                f"--xi1/--xi2/--mu have {len(xi1)}/{len(xi2)}/{len(mu)} values; give equal "
                "counts or single values (which are repeated)"
            )
    model = load(args.model)
    recs = model.predict(xi1, xi2, mu).records()
    if args.stdin or args.json:
        out = sys.stdout
        for r in recs:
            out.write(json.dumps(r, allow_nan=False) + "\n")
        return 0
    for r in recs:
        if r["extrapolated"]:
            b = model.bounds
            what = ", ".join(
                f"{k} = {r[k]:g} outside [{b[k][0]:g}, {b[k][1]:g}]" for k in r["outside"]
            )
            sys.stderr.write(f"ripple query: warning: extrapolating ({what})\n")
    head = f"{'xi1':>9} {'xi2':>9} {'mu':>8} " + " ".join(f"{h:>10}" for _, h in _HUMAN)
    print(head + "  extrap")
    for r in recs:
        vals = " ".join(f"{r[k]:>10.4g}" for k, _ in _HUMAN)
        flag = ",".join(r["outside"]) if r["extrapolated"] else "-"
        print(f"{r['xi1']:>9.4g} {r['xi2']:>9.4g} {r['mu']:>8.4g} {vals}  {flag}")
    return 0
