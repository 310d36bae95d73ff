"""``ripple sweep``: run or resume a parameter study into a Zarr store on Dask.

Units contract: the spec's axes are the dimensionless xi1, xi2, mu (see :mod:`study.spec`); the store
keeps the solver's units (see :mod:`study.store`).
"""

from __future__ import annotations

import argparse

HELP = "run or resume a parameter sweep (TOML spec or preset) into a Zarr store on Dask"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ripple sweep``: the spec (a file or ``--preset``), the store, the
    cluster's, resume and retry.

    Examples
    --------
    >>> from study.cli import build_parser
    >>> build_parser(["sweep"]).parse_args(["sweep", "--preset", "tiny", "--store", "s.zarr", "--retry-failed"]).retry_failed
    True
    """
    parser.add_argument("spec", nargs="?", help="sweep spec (TOML); or use --preset")
    parser.add_argument(
        "--preset",
        help="a built-in spec instead of a file (demo, small, tiny, jkr, jkr-narrow, waviness)",
    )
    parser.add_argument("--store", required=True, help="Zarr store directory (created or resumed)")
    parser.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: all cores)"
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        help="address of a running Dask scheduler (tcp://host:port, or tls://host:port)",
    )
    parser.add_argument(
        "--tls-ca-file", default=None, help="tls:// scheduler: the CA that signed its certificates"
    )
    parser.add_argument(
        "--tls-cert", default=None, help="tls:// scheduler: this client's certificate"
    )
    parser.add_argument(
        "--tls-key", default=None, help="tls:// scheduler: this client's private key"
    )
    parser.add_argument(
        "--point-timeout",
        type=float,
        default=None,
        metavar="S",
        help="stop a point after S seconds and store it as failed (code timeout); "
        "default: the spec's [run] point_timeout_s, else no limit",
    )
    parser.add_argument(
        "--max-worker-losses",
        type=int,
        default=None,
        metavar="K",
        help="store a point as failed (code worker_lost) once K worker processes died running it "
        "(default: the spec's [run] max_worker_losses, 3)",
    )
    parser.add_argument(
        "--retry-failed", action="store_true", help="also rerun points stored as failed"
    )
    parser.add_argument(
        "--pin-cpus",
        action="store_true",
        help="local cluster: pin each worker to a CPU of its own, the client to the rest (Linux)",
    )
    parser.add_argument(
        "--wait",
        action="store_true",
        help="if another process is writing the store, wait for it instead of stopping (exit 2)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


#: Exit status of a sweep stopped by its surroundings (a full disk, a lost scheduler): the store
#: is consistent and the same command resumes.
EXIT_STOPPED = 3


def run(args: argparse.Namespace) -> int:
    """Run the sweep (:func:`study.sweep.run_sweep`) into the store and print its summary; the exit
    status.

    Examples
    --------
    >>> from study.cli import main
    >>> main(["sweep", "--store", "s.zarr"])  # neither a spec file nor --preset
    2
    """
    import sys

    from study.spec import SweepSpec, load_preset
    from study.sweep import SweepStopped, format_summary, run_sweep, security
    from study.sweep.client import SchedulerUnreachable

    if (args.spec is None) == (args.preset is None):
        raise ValueError("give either a spec file or --preset NAME (exactly one)")
    if args.pin_cpus and args.scheduler:
        raise ValueError("--pin-cpus applies to a local cluster only; drop it with --scheduler")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers = {args.workers} must be >= 1")
    tls = security(args.tls_ca_file, args.tls_cert, args.tls_key)
    if tls is not None and not (args.scheduler or "").startswith("tls://"):
        raise ValueError("--tls-ca-file/--tls-cert/--tls-key need --scheduler tls://HOST:PORT")
    spec = load_preset(args.preset) if args.preset else SweepSpec.from_toml(args.spec)
    try:
        summary = run_sweep(
            spec,
            args.store,
            workers=args.workers,
            scheduler=args.scheduler,
            retry_failed=args.retry_failed,
            progress=not args.no_progress,
            pin_cpus=args.pin_cpus,
            wait=args.wait,
            point_timeout_s=args.point_timeout,
            max_worker_losses=args.max_worker_losses,
            security=tls,
        )
    except SweepStopped as stop:  # one line: the cause and what is stored
        sys.stderr.write(f"ripple sweep: stopped ({stop.code}): {stop}\n")
        return EXIT_STOPPED
    except SchedulerUnreachable as exc:
        sys.stderr.write(f"ripple sweep: error: {exc}\n")
        return 2
    print(format_summary(summary))
    return 0 if summary["counts"]["failed"] == 0 else 1
