"""``ripple status``: what a study store holds (counts by status, failures, spec, provenance) and
which process writes it now (the writer lease, :mod:`study.store.lease`); it never takes the lease.

Units contract: as in :mod:`study.store` (the solver's units).
"""

from __future__ import annotations

import argparse
import json

HELP = "show a sweep store's counts by status, failed points, spec, provenance and live writer"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ripple status``: the store (``--store`` or the one argument), ``--json``.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["status"]).parse_args(["status", "s.zarr", "--json"]).path
    's.zarr'
    """
    parser.add_argument("--store", default=None, help="Zarr store of a sweep")
    # The store as a positional argument, as before --store was the one spelling.
    parser.add_argument("path", nargs="?", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def format_status(s: dict) -> str:
    """Human-readable form of :func:`study.store.store_summary`.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from pathlib import Path
    >>> from study.store import create_store, store_summary
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = create_store(Path(tmp) / "s.zarr", spec_json="{}", settings={}, points=np.array([[2.0, 0.1, 1.0]]), smooth_mu=np.array([1.0]), smooth_kind="exact")
    ...     text = format_status(store_summary(Path(tmp) / "s.zarr"))
    >>> text.splitlines()[2]
    'points: 1 (0 appended): 0 done, 0 failed, 1 pending'
    """
    c, sm = s["counts"], s["smooth"]
    prov = s.get("provenance") or {}
    lines = [
        f"store {s['path']} (schema {s['schema_version']})",
        _lease_line(s.get("lease")),
        f"points: {s['n_points']} ({s['n_appended']} appended): "
        f"{c['done']} done, {c['failed']} failed, {c['pending']} pending",
        f"smooth references ({sm['kind']}): {sm['n']}: {sm['counts']['done']} done, "
        f"{sm['counts']['failed']} failed, {sm['counts']['pending']} pending",
    ]
    for f in s["failed"]:
        where = ", ".join(
            f"{k}={v:g}" for k, v in f.items() if k not in ("index", "code", "message")
        )
        lines.append(f"  failed point {f['index']} ({where}): {_coded(f)}")
    for f in s["smooth_failed"]:
        lines.append(f"  failed smooth reference {f['index']} (mu={f['mu']:g}): {_coded(f)}")
    lines.append("spec: " + json.dumps(s["spec"], sort_keys=True))
    lines.append(
        f"created {prov.get('created')} on {prov.get('host')}, updated {prov.get('updated')}"
    )
    v = prov.get("versions", {})
    lines.append("versions: " + ", ".join(f"{k} {v[k]}" for k in sorted(v) if k != "platform"))
    writing = (
        (s.get("lease") or {}).get("run_id") if not (s.get("lease") or {}).get("stale") else None
    )
    for r in prov.get("runs", []):
        if r.get("finished") is not None:
            lines.append(
                f"  run {r.get('run_id')} ({r.get('mode')}): {r.get('started')} -> "
                f"{r.get('finished')}, {r.get('workers')} workers, {r.get('done')} done, "
                f"{r.get('failed')} failed"
                + (", interrupted" if r.get("interrupted") else "")
                + (f", stopped: {r['stopped']}" if r.get("stopped") else "")
            )
        else:  # recorded at its start, never closed: running now, or its process was killed
            state = "running" if r.get("run_id") == writing else "did not finish (killed)"
            lines.append(
                f"  run {r.get('run_id')} ({r.get('mode')}): {r.get('started')} -> {state}, "
                f"{r.get('workers')} workers, {r.get('n_tasks')} tasks"
            )
    return "\n".join(lines)


def _coded(f: dict) -> str:
    """``[code] message`` (a store written before schema 3 has no codes: the message alone)."""
    return f"[{f['code']}] {f['message']}" if f.get("code") else f["message"]


def _lease_line(lease: dict | None) -> str:
    """The writer: who holds the store's lease, or that nobody writes it."""
    if lease is None:
        return "writer: none (no process holds the lease)"
    from study.store.lease import describe

    state = (
        f"stale: {lease['stale']}; the next writer takes it over" if lease.get("stale") else "live"
    )
    return f"writer: {describe(lease)} ({state})"


def run(args: argparse.Namespace) -> int:
    """Print the store's summary (:func:`format_status`, or JSON with ``--json``); the exit status.

    Examples
    --------
    >>> from study.cli import main
    >>> main(["status", "no-such-store.zarr"])  # the reason on stderr
    2
    """
    from study.store import store_summary

    if (args.store is None) == (args.path is None):
        raise ValueError("give the store once: --store STORE (or as the one argument)")
    s = store_summary(args.store or args.path)
    print(json.dumps(s, indent=2, sort_keys=True) if args.json else format_status(s))
    return 0
