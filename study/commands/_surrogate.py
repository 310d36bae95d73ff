"""The surrogate-file option shared by the commands that read one (query, refine, phase-diagram,
bench): ``--surrogate FILE``, with the old ``--model FILE`` still accepted for now.

``--model`` names the solver (``axisym|2d|auto``) in ``run`` and ``case``; a surrogate file is
``--surrogate`` everywhere.  Standard library only.  No units.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_surrogate_argument", "surrogate_path"]


def add_surrogate_argument(parser: argparse.ArgumentParser, required: bool = True) -> None:
    """``--surrogate FILE``, with ``--model FILE`` still accepted (deprecated: see
    :func:`surrogate_path`).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_surrogate_argument(p)
    >>> p.parse_args(["--surrogate", "m.json"]).surrogate
    'm.json'
    """
    parser.add_argument(
        "--surrogate", metavar="FILE", default=None, help="surrogate model file from `ripple fit`"
    )
    parser.add_argument("--model", dest="model_file", default=None, help=argparse.SUPPRESS)
    parser.set_defaults(_surrogate_required=required)


def surrogate_path(args: argparse.Namespace, command: str) -> str | None:
    """The surrogate file of ``--surrogate`` (or of the deprecated ``--model``, with a one-line
    note on stderr).

    Raises
    ------
    ValueError
        Both given, or neither where the command needs one.

    Examples
    --------
    >>> surrogate_path(argparse.Namespace(surrogate="m.json", model_file=None), "query")
    'm.json'
    >>> surrogate_path(argparse.Namespace(surrogate=None, model_file=None), "query")
    Traceback (most recent call last):
    ValueError: --surrogate FILE is required (a model file written by `ripple fit`)
    """
    new, old = args.surrogate, getattr(args, "model_file", None)
    if new is not None and old is not None:
        raise ValueError("give the surrogate once: --surrogate FILE (--model FILE is deprecated)")
    if old is not None:
        sys.stderr.write(
            f"ripple {command}: note: --model FILE is deprecated here; use --surrogate FILE\n"
        )
        return old
    if new is None and getattr(args, "_surrogate_required", True):
        raise ValueError("--surrogate FILE is required (a model file written by `ripple fit`)")
    return new
