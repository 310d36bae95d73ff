"""The ``ripple`` command line: one subcommand per module in :mod:`study.commands`.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
Errors the user can fix (``ValueError``, ``FileNotFoundError``, ``FileExistsError``) and a store
whose writer lease another process holds (:class:`study.store.lease.LeaseError`) end the program
with exit status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import re
import sys

from study.store.lease import LeaseError  # stdlib only: costs the CLI's start nothing

#: What ``ripple --help`` says first (the module's docstring is for the reader of the code: its
#: ``:mod:`` markup is not for a terminal).
DESCRIPTION = (
    "Adhesive contact of a rigid sphere with a rippled elastic half-space: one run, sweeps, "
    "the surrogate and its phase diagrams. 'ripple COMMAND --help' says more of each."
)

#: subcommand -> (module in study.commands, its one-line help: the module's ``HELP``, which
#: tests/test_cli_startup.py checks).  The table lets ``ripple --help`` and the parse of one
#: command import only that command's module (each imports only what it uses, at run time).
COMMANDS = {
    "params": ("params", "convert a scene between (a1, a2, a3, mu), (xi1, xi2, mu) and (A_hat, K); "
               "check (12), (13)"),
    "analytic": ("analytic", "Guduru's analytic pull-off, dissipated energy and jumps for a ripple "
                 "(JKR limit)"),
    "case": ("case", "run one of the seed's cases (A2, A3, A4) and compare with the published "
             "pull-off"),
    "run": ("run", "run the BEM approach-retraction cycle for one scene"),
    "sweep": ("sweep", "run or resume a parameter sweep (TOML spec or preset) into a Zarr store on "
              "Dask"),
    "status": ("status", "show a sweep store's counts by status, failed points, spec, provenance "
               "and live writer"),
    "fit": ("fit", "fit the GP surrogate (F_c, W_d, regime) to a sweep store and write one JSON "
            "model file"),
    "query": ("query", "query a surrogate model: F_c, W_d, regime probability, with extrapolation "
              "flags"),
    "refine": ("refine", "adaptive sampling: run N new points at the uncertain regime boundary, "
               "refit the model"),
    "phase-diagram": ("phase_diagram", "plot the surrogate's strengthening/weakening map over "
                      "(xi1, xi2), one panel per mu"),
    "fit-curve": ("fit_curve", "fit w and E* (and the zero, load offset, stage compliance) to a "
                  "measured load-displacement record"),
    "demo": ("demo", "run the demo study: sweep -> Zarr store -> GP surrogate -> phase-diagram "
             "PNG"),
    "bench": ("bench", "benchmarks: 'accuracy' draws error against wall time for every model "
              "(work-precision)"),
}  # fmt: skip


#: Commands that compute, print and hold nothing when they return (no store, no cluster, no
#: child process): as a program (``argv`` from the command line) they skip the garbage
#: collector's last pass over the ~1000 modules numba and scipy load, which took 0.26 s (best of
#: 5, 2-core Xeon) after ``ripple run``'s answer was printed; ``gc.freeze()`` leaves 0.03 s.
_QUICK_EXIT = frozenset({"params", "analytic", "case", "run", "query", "status"})


#: What argparse takes for a negative number (a value, not an option): its own pattern knows
#: ``-1`` and ``-.5`` but not ``-4e-10`` or ``-1.`` (so ``--amplitude -4e-10`` read as a missing
#: value).  Any float literal with a leading minus, as Python's float() reads it, no inf/nan.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse reads this attribute (its own pattern) to tell a negative number from an
        # option; the parser has no option that looks like a number, so every such word is a value
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):  # one clear line, exit 2
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _module(name: str):
    """The command module of subcommand ``name``, or None where this install lacks it."""
    mod = COMMANDS[name][0]
    try:
        return importlib.import_module(f"study.commands.{mod}")
    except ModuleNotFoundError as exc:
        if exc.name != f"study.commands.{mod}":
            raise
        return None


def _chosen(argv: list[str] | None) -> str | None:
    """The subcommand named in ``argv`` (the first word that is one), or None."""
    for a in sys.argv[1:] if argv is None else argv:
        if a in COMMANDS:
            return a
        if not a.startswith("-"):
            return None  # argparse will say that this is no command
    return None


def build_parser(argv: list[str] | None = None, *, every: bool = False) -> argparse.ArgumentParser:
    """The ``ripple`` parser.  Only the command ``argv`` names (or, with ``every``, each one) gets
    its full options, so only its module is imported; the others are listed with their help.

    Examples
    --------
    Only the named command gets its options (and its module imported):

    >>> build_parser(["params"]).parse_args(["params", "--xi1", "3", "--xi2", "0.1", "--mu", "1"]).xi1
    3.0
    """
    parser = _Parser(prog="ripple", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    chosen = _chosen(argv)
    for name, (_, text) in COMMANDS.items():
        if every or name == chosen:
            mod = _module(name)
            if mod is None:
                continue
            p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
            mod.add_arguments(p)
            p.set_defaults(_run=mod.run)
        else:
            sub.add_parser(name, help=text, description=text, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``ripple`` with the arguments ``argv`` (default: the command line); the exit status.

    Examples
    --------
    The exit status: 0 done, 2 refused (the reason on stderr):

    >>> main(["params", "--xi1", "3", "--xi2", "0.1", "--mu", "1", "--json"])  # doctest: +ELLIPSIS
    {...}
    0
    >>> main(["params", "--xi1", "3", "--mu", "1"])
    2
    """
    args = build_parser(argv).parse_args(argv)
    quick = argv is None and args.command in _QUICK_EXIT
    if quick:
        # The objects made so far (the modules) stay put for good: the process ends soon.
        gc.freeze()
    try:
        rc = int(args._run(args) or 0)
        if quick:
            gc.freeze()  # and those the command loaded (numba's target registries)
        return rc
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
