"""Shared options and output of the commands that run one point (``case`` and ``run``)."""

from __future__ import annotations

import json
import sys

from solver.settings import Settings


def add_solver_arguments(p) -> None:
    p.add_argument("--delta-max", type=float, default=1.0, help="deepest approach (Guduru units)")
    p.add_argument("--refine", type=float, default=1.0, help="scale every automatic resolution")
    p.add_argument("--d-rho", type=float, default=None, help="radial spacing override")
    p.add_argument("--d-d", type=float, default=None, help="displacement step override (eps)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--curves", action="store_true", help="include the curves in the JSON")
    p.add_argument("--plot", metavar="PATH", default=None, help="write the F-Delta figure (PNG)")


def settings_from_args(args, pressure_at=()) -> Settings:
    return Settings(refine=args.refine, d_rho=args.d_rho, d_d=args.d_d, pressure_at=pressure_at)


def progress_bar():
    """A tqdm bar on a terminal, nothing otherwise (pipes and CI stay clean)."""
    if not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=1, unit="step", leave=False, file=sys.stderr)

    def update(done, total):
        bar.total = total
        bar.n = done
        bar.refresh()

    return update, bar.close


def emit(result, args, extra: dict | None = None) -> int:
    out = result.to_dict(curves=args.curves)
    if not args.curves:
        out.pop("jumps", None)
        out["jumps"] = [vars(j) | {} for j in result.jumps]
    if extra:
        out.update(extra)
    if args.plot:
        from study.plots import save_run_figure

        save_run_figure(result, args.plot)
        out["plot"] = args.plot
    if args.json:
        print(json.dumps(out, default=float))
    else:
        print(f"model            {result.model} ({result.model_reason})")
        print(
            f"scene            xi1 = {result.xi1:.6g}, xi2 = {result.xi2:.6g}, mu = {result.mu:.6g}"
        )
        print(f"status           {result.status} (converged: {result.converged}) {result.message}")
        print(f"pull-off F_c     {result.pull_off_force:.5f}   [3 pi R w]")
        print(f"dissipated W_d   {result.dissipated_energy:.5f}   [3 pi w c_r^2]")
        print(f"jumps            {result.n_jumps}")
        r = result.resolution
        print(f"resolution       {r.get('n_nodes')} annuli, d_rho = {r.get('d_rho', 0):.4g}, "
              f"dD = {r.get('d_d', 0):.4g}")  # fmt: skip
        print(f"wall time        {result.wall_time_s:.2f} s")
        for k, v in (extra or {}).items():
            print(f"{k:<16} {v}")
        for w in result.warnings:
            print(f"warning: {w}", file=sys.stderr)
        if args.plot:
            print(f"plot             {args.plot}")
    return 0 if result.converged else 1
