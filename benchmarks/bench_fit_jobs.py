"""The fit on one process against the fit on a pool (study/surrogate/parallel.py), on one store.

Units: seconds of wall time; the ratio is one-process over pooled, both measured in this run,
interleaved, each fit in a fresh Python process (so the pool's start-up is counted every time).

Run::

    python benchmarks/bench_fit_jobs.py --store ripple-demo/demo.zarr [--repeat 2]

Measured (2026-12-23, AMD EPYC, 2 cores, quiet, the demo's store of 252 runs, ``--repeat 1``):
one process 70.6 s, pooled 40.8 s: 1.73x.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from _common import machine  # sets OMP/OpenBLAS/MKL/numba threads to 1 unless set

FIT = (
    "import sys; from study.surrogate import fit_store; from study.commands.demo import DEMO_FIT; "
    "fit_store(sys.argv[1], **DEMO_FIT)"
)


def one(store: str, jobs: str | None) -> float:
    env = dict(os.environ)
    env.pop("RIPPLE_FIT_JOBS", None)
    if jobs is not None:
        env["RIPPLE_FIT_JOBS"] = jobs
    t = time.perf_counter()
    subprocess.run([sys.executable, "-W", "ignore", "-c", FIT, store], env=env, check=True)
    return time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", required=True, help="a finished store (e.g. the demo's)")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    print(machine())
    serial, pooled = [], []
    for _ in range(a.repeat):
        serial.append(one(a.store, "1"))
        pooled.append(one(a.store, None))
        print(f"one process {serial[-1]:.1f} s, pooled {pooled[-1]:.1f} s", flush=True)
    print(f"best: one process {min(serial):.1f} s, pooled {min(pooled):.1f} s, "
          f"ratio {min(serial) / min(pooled):.2f}x")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
