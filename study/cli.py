"""The ``ripple`` command line: one subcommand per module in :mod:`study.commands`.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
Errors the user can fix (``ValueError``, ``FileNotFoundError``, ``FileExistsError``) and a store
whose writer lease another process holds (:class:`study.store.lease.LeaseError`) end the program
with exit status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from study.store.lease import LeaseError  # stdlib only: costs the CLI's start nothing

#: subcommand -> module in study.commands
COMMANDS = {
    "params": "params",
    "analytic": "analytic",
    "case": "case",
    "run": "run",
    "sweep": "sweep",
    "status": "status",
    "fit": "fit",
    "query": "query",
    "refine": "refine",
    "phase-diagram": "phase_diagram",
    "demo": "demo",
    "bench": "bench",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one clear line, exit 2
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _available():
    out = {}
    for name, mod in COMMANDS.items():
        try:
            out[name] = importlib.import_module(f"study.commands.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name != f"study.commands.{mod}":
                raise
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ripple", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, mod in _available().items():
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (ValueError, FileNotFoundError, FileExistsError, KeyError, LeaseError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        sys.stderr.write(f"ripple {args.command}: error: {msg}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"ripple {args.command}: interrupted\n")
        return 130
    except BrokenPipeError:
        # the reader of our stdout went away (`ripple ... | head`): not an error of ours
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
