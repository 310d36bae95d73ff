"""``ripple query``: evaluate a surrogate model file at points given as arguments or on stdin.

The query path is numpy only: :mod:`study.surrogate.eval` (the reference evaluator of
``docs/surrogate-format.md``) answers, with the same numbers as :meth:`Surrogate.predict`, and
neither scikit-learn nor scipy is imported.

A model describes one surface (``concentric`` ripples or straight ``waviness``, and the sphere's
offset from it, format 5): ``--surface`` and ``--offset`` name the query's (default concentric,
centred), and a query about another surface than the model's is refused in one line (exit 2).

``--delta-max`` (c_r^2 / R; a ``delta_max`` column or key on stdin) is the fourth input of a model
fitted to a study whose preload varies (required there, and refused outside the model's
delta_max range: a GP's extrapolation in preload is not an answer); a model fitted at one
delta_max accepts only that value.

With ``--stdin csv`` (header ``xi1,xi2,mu``) or ``--stdin jsonl`` (objects with keys ``xi1``,
``xi2``, ``mu``) it reads points from standard input and writes one JSON object per input line on
standard output as soon as that line is read (flushed), so that another program can keep the pipe
open and ask one scene at a time.  A bad line gets ``{"line": n, "error": "..."}`` on its own
output line and the stream goes on (exit status 1 at the end if any line was bad).  Every answer
carries ``extrapolated`` and ``outside`` (the inputs outside the training box); human mode also
warns on stderr.

With ``--si`` the scene is physical (SI units: ``--radius --modulus --work-of-adhesion --eps
--amplitude --wavelength [--delta-max-m]``, or those keys on stdin) and the answer adds the
dimensionless scene, ``pull_off_force_newton``, ``dissipated_energy_joule`` and, where ``mu`` lies
outside the model's box, the model that applies there (:mod:`study.surrogate.physical`).

Units contract: ``xi1``, ``xi2``, ``mu`` dimensionless, ``delta_max`` in c_r^2 / R; ``F_c`` in 3 pi R w, ``W_d`` in
3 pi w c_r^2 (SI mode: also newtons and joules).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys

from solver.threads import pin_environment
from study.commands._surrogate import add_surrogate_argument, surrogate_path

# One BLAS thread before numpy loads: the evaluator's Cholesky factors are a few hundred rows,
# where a second OpenBLAS thread costs more than it gives (measured on the shared 2-core
# machine: 0.27 s per 252-row factor with the default threads, ~1 ms with one).
pin_environment()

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
_XI = ("xi1", "xi2", "mu")
#: SI option -> (unit, help); the stdin keys are the option names with '_'
#: (see study.surrogate.physical).
_SI_OPTIONS = {
    "radius": ("M", "sphere radius R (m)"),
    "modulus": ("PA", "combined modulus E* (Pa)"),
    "work-of-adhesion": ("J/M^2", "work of adhesion w (J/m^2)"),
    "eps": ("M", "Lennard-Jones equilibrium spacing eps (m)"),
    "amplitude": ("M", "ripple amplitude A (m, signed: < 0 is a central trough; 0 smooth)"),
    "wavelength": ("M", "ripple wavelength lambda (m; inf for a smooth sphere)"),
    "delta-max-m": ("M", "deepest approach delta_max (m; default: Delta_max = 1, i.e. c_r^2/R)"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ripple query``: the surrogate, one scene or stdin, ``--json``, ``--si``
    with the SI scene.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["query"]).parse_args(["query", "--surrogate", "m.json", "--xi1", "4", "--xi2", "0.1", "--mu", "1.5"]).xi2
    [0.1]
    """
    add_surrogate_argument(parser)
    parser.add_argument("--xi1", type=float, nargs="+", help="ripple wavenumber(s) xi1")
    parser.add_argument("--xi2", type=float, nargs="+", help="ripple amplitude(s) xi2")
    parser.add_argument("--mu", type=float, nargs="+", help="Tabor parameter(s) mu")
    parser.add_argument(
        "--delta-max",
        type=float,
        nargs="+",
        default=None,
        help="deepest approach(es) Delta_max, c_r^2/R: required by a model whose study varied it "
        "(its fourth input); a model fitted at one delta_max accepts only that value",
    )
    parser.add_argument(
        "--surface",
        choices=("concentric", "waviness"),
        default=None,
        help="the surface the query is about (default concentric): a model describes one, and "
        "a query about another is refused",
    )
    parser.add_argument(
        "--offset",
        type=float,
        nargs="+",
        default=None,
        metavar="X",
        help="the sphere's offset X [Y] (sqrt(R eps)) the query is about (default 0): the "
        "model's, else refused",
    )
    parser.add_argument(
        "--stdin",
        choices=("csv", "jsonl"),
        help="read points from stdin (CSV with a header, or JSON lines) and answer each line as "
        "it comes: JSON lines out, flushed",
    )
    parser.add_argument("--json", action="store_true", help="JSON lines on stdout")
    g = parser.add_argument_group(
        "physical scene (--si: SI units in; newtons, joules and the dimensionless scene out)"
    )
    g.add_argument("--si", action="store_true", help="the scene in SI units (the options below)")
    for name, (unit, text) in _SI_OPTIONS.items():
        g.add_argument(f"--{name}", type=float, default=None, metavar=unit, help=text)


# --- parsing one input line -------------------------------------------------------------------


def _number(v, what: str) -> float:
    if isinstance(v, bool):
        raise ValueError(f"{what}: {v!r} is not a number")
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: {v!r} is not a number") from None
    if math.isnan(x) or (math.isinf(x) and what.split()[-1] != "wavelength"):
        raise ValueError(f"{what}: {v!r} is not finite")
    return x


def _keys(si: bool) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(required, optional) keys of one input line."""
    if si:
        names = tuple(k.replace("-", "_") for k in _SI_OPTIONS)
        return names[:-1], names[-1:]
    return _XI, ("delta_max",)


def _parse_json(line: str, i: int, si: bool) -> dict:
    try:
        obj = json.loads(line)
    except json.JSONDecodeError as exc:
        raise ValueError(f"line {i}: not JSON ({exc.msg})") from None
    need, opt = _keys(si)
    if not isinstance(obj, dict):
        raise ValueError(f"line {i}: expected an object with {', '.join(need)}")
    miss = [k for k in need if k not in obj]
    if miss:
        raise ValueError(f"line {i}: missing {', '.join(miss)}")
    return {k: _number(obj[k], f"line {i} {k}") for k in (*need, *opt) if obj.get(k) is not None}


def _csv_header(line: str, si: bool) -> list[str]:
    fields = [f.strip() for f in next(csv.reader([line]), [])]
    need, _ = _keys(si)
    missing = [k for k in need if k not in fields]
    if missing:
        raise ValueError(f"CSV header must name {','.join(need)}; missing {', '.join(missing)}")
    return fields


def _parse_csv(line: str, i: int, fields: list[str], si: bool) -> dict:
    row = next(csv.reader([line]), [])
    if len(row) != len(fields):
        raise ValueError(f"line {i}: {len(row)} values for {len(fields)} columns")
    cells = dict(zip(fields, (c.strip() for c in row), strict=True))
    need, opt = _keys(si)
    return {k: _number(cells[k], f"line {i} {k}") for k in (*need, *opt) if cells.get(k, "") != ""}


# --- answering --------------------------------------------------------------------------------


def _quality_keys(model: dict) -> dict:
    """The model's verdict on its own fit (:mod:`study.surrogate.quality`), as every JSON answer
    carries it: ``model_quality`` (good | misses goals | poor; null for a file written before
    the verdict existed) and ``model_warning`` (the one line, null for a good model)."""
    from study.surrogate.quality import summary_line

    q = model.get("quality")
    return {"model_quality": q.get("verdict") if q else None, "model_warning": summary_line(q)}


def _answer(model: dict, values: dict, si: bool) -> dict:
    return {**_answer_scene(model, values, si), **_quality_keys(model)}


def _answer_scene(model: dict, values: dict, si: bool) -> dict:
    if si:
        from study.surrogate.physical import si_record

        return si_record(model, values)
    return _records(model, [values[k] for k in _XI], values.get("delta_max"))[0]


def _records(model: dict, cols, delta_max) -> list[dict]:
    """The evaluator's answers at the scenes ``cols`` (xi1, xi2, mu), with this command's
    refusals: a delta_max outside the model's range, a number that is not finite."""
    from study.surrogate import eval as ev

    recs = ev.records(ev.predict(model, *cols, delta_max=delta_max))
    _refuse_outside_delta_max(model, recs)
    _refuse_not_finite(recs)
    return recs


def _refuse_not_finite(recs: list[dict]) -> None:
    """An answer with a NaN or infinite number (other than the W_d of a model without a W_d GP,
    which is null) is refused with its key, never printed as a number."""
    for r in recs:
        for k, v in r.items():
            if isinstance(v, float) and not math.isfinite(v):
                if k.startswith("dissipated_energy") and math.isnan(v):
                    continue
                raise ValueError(
                    f"the model has no finite {k} at xi1 = {r['xi1']:g}, xi2 = {r['xi2']:g}, "
                    f"mu = {r['mu']:g}"
                )


def _refuse_outside_delta_max(model: dict, recs: list[dict]) -> None:
    """A delta_max outside the model's range is an error here (not an extrapolation flag)."""
    from study.surrogate import eval as ev

    for r in recs:
        if "delta_max" in r["outside"]:
            lo, hi = ev.bounds(model)["delta_max"]
            raise ValueError(
                f"delta_max = {r['delta_max']:g} is outside the model's range [{lo:g}, {hi:g}] "
                "(c_r^2/R; the preloads its study ran)"
            )


#: Bytes read from stdin at a time: every line already waiting is answered as one batch.
_CHUNK = 1 << 16


def _available_lines(stream):
    """Yield lists of the complete lines waiting on ``stream`` (blocking only for the first of
    each list), the last unterminated line at the end.

    A client that writes one line and waits gets its answer at once (a list of one); a piped
    stream of 10^4 lines is read in chunks, and the evaluator answers each chunk's lines as one
    vectorised batch (about 1-2 ms a call, whatever the batch: per line it was the cost of the
    stream).  A stream without a file descriptor (a test's StringIO) is read a line at a time.
    """
    import os

    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):
        fd = None
    if fd is None:
        for line in iter(stream.readline, ""):
            yield [line]
        return
    pending = b""
    while True:
        chunk = os.read(fd, _CHUNK)  # blocks until some bytes come, returns what is there
        if not chunk:
            if pending:
                yield [pending.decode("utf-8", "replace")]
            return
        pending += chunk
        *lines, pending = pending.split(b"\n")
        if lines:
            yield [ln.decode("utf-8", "replace") + "\n" for ln in lines]


def _batch_answers(model: dict, rows: list[tuple[int, dict]], si: bool) -> dict[int, str]:
    """JSON text per line number for parsed rows: one vectorised evaluation for the rows of one
    kind (with or without delta_max); a row the batch cannot take (a refusal) is answered on its
    own, so its error names its line and the others still get their numbers."""
    from study.surrogate import eval as ev

    out: dict[int, str] = {}
    qk = _quality_keys(model)
    groups: dict[bool, list[tuple[int, dict]]] = {}
    for i, v in rows:
        groups.setdefault("delta_max" in v, []).append((i, v))
    for has_dm, grp in groups.items():
        if si or len(grp) == 1:
            single = grp
        else:
            try:
                cols = [[v[k] for _, v in grp] for k in _XI]
                dm = [v["delta_max"] for _, v in grp] if has_dm else None
                recs = _records(model, cols, dm)
            except ValueError:
                single = grp  # some row is refused: answer each on its own
            else:
                for (i, _), r in zip(grp, recs, strict=True):
                    out[i] = json.dumps(ev.json_ready({**r, **qk}), allow_nan=False)
                continue
        for i, v in single:
            try:
                out[i] = json.dumps(ev.json_ready(_answer(model, v, si)), allow_nan=False)
            except ValueError as exc:
                out[i] = _error_line(i, exc)
    return out


def _error_line(i: int, exc: Exception) -> str:
    msg = str(exc)
    return json.dumps(
        {"line": i, "error": msg if msg.startswith(f"line {i}") else f"line {i}: {msg}"}
    )


def _stream(model: dict, fmt: str, si: bool) -> int:
    """Answer stdin: one output line per non-blank input line, in order, flushed after each
    batch of the lines that were waiting (:func:`_available_lines`)."""
    out, bad, fields, n, i = sys.stdout, 0, None, 0, 0
    for lines in _available_lines(sys.stdin):
        rows: list[tuple[int, dict]] = []
        order: list[int] = []
        errors: dict[int, str] = {}
        for line in lines:
            i += 1
            if not line.strip():
                continue  # a blank line asks nothing
            if fmt == "csv" and fields is None:
                fields = _csv_header(line, si)  # a bad header: nothing can be read, exit 2
                continue
            n += 1
            order.append(i)
            try:
                rows.append(
                    (
                        i,
                        _parse_json(line, i, si)
                        if fmt == "jsonl"
                        else _parse_csv(line, i, fields, si),
                    )
                )
            except ValueError as exc:
                errors[i] = _error_line(i, exc)
        answers = {**_batch_answers(model, rows, si), **errors}
        if not order:
            continue
        bad += sum(1 for j in order if answers[j].startswith('{"line"'))
        out.write("".join(answers[j] + "\n" for j in order))
        out.flush()
    if n == 0:
        raise ValueError("no points on stdin")
    return 1 if bad else 0


def _load(path: str, args: argparse.Namespace) -> dict:
    """The model file, refused in one line where it describes another surface than the query's
    (:func:`study.surrogate.surface.check_query`)."""
    from study.surrogate import eval as ev
    from study.surrogate.surface import check_query

    model = ev.load(path)
    check_query(model, args.surface, args.offset)
    return model


def _si_values(args: argparse.Namespace) -> dict:
    return {k.replace("-", "_"): getattr(args, k.replace("-", "_")) for k in _SI_OPTIONS}


def run(args: argparse.Namespace) -> int:
    """Answer the scene (or each line of stdin) from the surrogate; the exit status.

    Examples
    --------
    A model of 8 points written to a file and asked at one scene:

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from study.cli import main
    >>> from study.surrogate import fit_arrays
    >>> X = np.array([[x1, x2, 1.5] for x1 in (2.0, 8.0) for x2 in (-0.2, -0.1, 0.1, 0.2)])
    >>> model = fit_arrays(X, 0.6 + X[:, 1], 0.01 + X[:, 1] ** 2, {"mu": [1.0, 2.0], "pull_off_force": [0.55, 0.62]}, n_restarts=0, cv_folds=0)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = model.save(Path(tmp) / "m.json")
    ...     main(["query", "--surrogate", str(path), "--xi1", "4", "--xi2", "0.1", "--mu", "1.5", "--json"])  # doctest: +ELLIPSIS
    {"xi1": 4.0, "xi2": 0.1, "mu": 1.5, "pull_off_force": ...}
    0
    """
    from study.surrogate import eval as ev

    path = surrogate_path(args, "query")
    given = [a is not None for a in (args.xi1, args.xi2, args.mu)]
    si_given = [k for k, v in _si_values(args).items() if v is not None]
    if si_given and not args.si:
        raise ValueError(f"--{si_given[0].replace('_', '-')} needs --si (a physical scene)")
    if args.si and (any(given) or args.delta_max):
        raise ValueError(
            "--si takes the scene in SI units; drop --xi1/--xi2/--mu/--delta-max "
            "(--delta-max-m gives the preload in metres)"
        )
    if args.stdin:
        if any(given) or si_given or args.delta_max:
            raise ValueError("give points either as options or on --stdin, not both")
        model = _load(path, args)
        _warn_quality(model, machine=True)
        return _stream(model, args.stdin, args.si)
    if args.si:
        model = _load(path, args)
        rec = _answer(model, _si_values(args), si=True)
        _warn_quality(model, machine=args.json)
        if args.json:
            print(json.dumps(ev.json_ready(rec), allow_nan=False))
        else:
            _print_si(rec)
        return 0
    if not all(given):
        raise ValueError(
            "--xi1, --xi2 and --mu are all required (or use --si, or --stdin csv|jsonl)"
        )
    given_lists = [args.xi1, args.xi2, args.mu] + ([args.delta_max] if args.delta_max else [])
    lens = {len(v) for v in given_lists} - {1}
    if len(lens) > 1:
        counts = "/".join(str(len(v)) for v in given_lists)
        raise ValueError(
            f"--xi1/--xi2/--mu{'/--delta-max' if args.delta_max else ''} have {counts} values; "
            "give equal counts or single values (which are repeated)"
        )
    model = _load(path, args)
    n = max(len(v) for v in given_lists)
    rep = [v if len(v) == n else v * n for v in given_lists]  # lists of 1 repeated
    recs = _records(model, rep[:3], rep[3] if args.delta_max else None)
    _warn_quality(model, machine=args.json)
    if args.json:
        qk = _quality_keys(model)
        for r in recs:
            sys.stdout.write(json.dumps(ev.json_ready({**r, **qk}), allow_nan=False) + "\n")
        return 0
    b = ev.bounds(model)
    for r in recs:
        if r["extrapolated"]:
            what = ", ".join(
                f"{k} = {r[k]:g} outside [{b[k][0]:g}, {b[k][1]:g}]" for k in r["outside"]
            )
            sys.stderr.write(f"ripple query: warning: extrapolating ({what})\n")
        if "mu" in r["outside"]:
            from study.surrogate.physical import applicable_model

            where = applicable_model(r["xi1"], r["xi2"], r["mu"], b["mu"])
            cmd = f": {where['command']}" if where["command"] else ""
            sys.stderr.write(f"ripple query: note: {where['note']}{cmd}\n")
    dm = "delta_max" in recs[0]
    head = f"{'xi1':>9} {'xi2':>9} {'mu':>8} " + (f"{'delta_max':>9} " if dm else "")
    print(head + " ".join(f"{h:>10}" for _, h in _HUMAN) + "  extrap")
    for r in recs:
        vals = " ".join(f"{r[k]:>10.4g}" for k, _ in _HUMAN)
        flag = ",".join(r["outside"]) if r["extrapolated"] else "-"
        scene = f"{r['xi1']:>9.4g} {r['xi2']:>9.4g} {r['mu']:>8.4g} "
        scene += f"{r['delta_max']:>9.4g} " if dm else ""
        print(f"{scene}{vals}  {flag}")
    return 0


def _warn_quality(model: dict, machine: bool = False) -> None:
    """The model's verdict on stderr, one line, where it is not good; for a machine reader
    (``--json``, ``--stdin``: every answer carries ``model_quality`` and ``model_warning``) only
    a poor fit's warning."""
    keys = _quality_keys(model)
    if keys["model_warning"] and (not machine or keys["model_quality"] == "poor"):
        sys.stderr.write(f"ripple query: {keys['model_warning']}\n")


def _print_si(r: dict) -> None:
    f_ci = f"{r['pull_off_force_newton_lo95']:.4g} .. {r['pull_off_force_newton_hi95']:.4g} N"
    e_ci = f"{r['dissipated_energy_joule_lo95']:.4g} .. {r['dissipated_energy_joule_hi95']:.4g} J"
    cmd = f" ({r['applicable_command']})" if r["applicable_command"] else ""
    rows = [
        (
            "scene",
            f"xi1 = {r['xi1']:.6g}, xi2 = {r['xi2']:.6g}, mu = {r['mu']:.6g}, "
            f"delta_max = {r['delta_max']:.6g}",
        ),
        (
            "pull-off F_c",
            f"{r['pull_off_force']:.6g} [3 pi R w] = {r['pull_off_force_newton']:.6g} N "
            f"(95%: {f_ci})",
        ),
        (
            "dissipated W_d",
            f"{r['dissipated_energy']:.6g} [3 pi w c_r^2] = "
            f"{r['dissipated_energy_joule']:.6g} J (95%: {e_ci})",
        ),
        (
            "regime",
            f"s = {r['s']:.4g} +- {r['s_std']:.2g}, P(strengthening) = "
            f"{r['p_strengthening']:.3g}, F_c / F_c,smooth = {r['strengthening_ratio']:.4g}",
        ),
        ("extrapolated", ", ".join(r["outside"]) if r["extrapolated"] else "no"),
        ("applicable model", r["applicable_model"] + cmd),
    ]
    for k, v in rows:
        print(f"{k:<17} {v}")
    for n in r["notes"]:
        sys.stderr.write(f"ripple query: note: {n}\n")
