"""``ripple status``: what a study store holds (counts by status, failures, spec, provenance).

Units contract: as in :mod:`study.store` (the solver's units).
"""

from __future__ import annotations

import argparse
import json

HELP = "show a sweep store's counts by status, failed points, spec and provenance"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", help="Zarr store of a sweep")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def format_status(s: dict) -> str:
    """Human-readable form of :func:`study.store.store_summary`."""
    c, sm = s["counts"], s["smooth"]
    prov = s.get("provenance") or {}
    lines = [
        f"store {s['path']} (schema {s['schema_version']})",
        f"points: {s['n_points']} ({s['n_appended']} appended): "
        f"{c['done']} done, {c['failed']} failed, {c['pending']} pending",
        f"smooth references ({sm['kind']}): {sm['n']}: {sm['counts']['done']} done, "
        f"{sm['counts']['failed']} failed, {sm['counts']['pending']} pending",
    ]
    for f in s["failed"]:
        lines.append(
            f"  failed point {f['index']} (xi1={f['xi1']:g}, xi2={f['xi2']:g}, mu={f['mu']:g}): "
            f"{f['message']}"
        )
    for f in s["smooth_failed"]:
        lines.append(f"  failed smooth reference {f['index']} (mu={f['mu']:g}): {f['message']}")
    lines.append("spec: " + json.dumps(s["spec"], sort_keys=True))
    lines.append(
        f"created {prov.get('created')} on {prov.get('host')}, updated {prov.get('updated')}"
    )
    v = prov.get("versions", {})
    lines.append("versions: " + ", ".join(f"{k} {v[k]}" for k in sorted(v) if k != "platform"))
    for r in prov.get("runs", []):
        lines.append(
            f"  run {r.get('run_id')} ({r.get('mode')}): {r.get('started')} -> {r.get('finished')}, "
            f"{r.get('workers')} workers, {r.get('done')} done, {r.get('failed')} failed"
            + (", interrupted" if r.get("interrupted") else "")
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from study.store import store_summary

    s = store_summary(args.path)
    print(json.dumps(s, indent=2, sort_keys=True) if args.json else format_status(s))
    return 0
