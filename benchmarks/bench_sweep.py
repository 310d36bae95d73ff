"""Benchmark of the sweep machinery: throughput with 1 and 2 workers, parallel efficiency, and the
per-point overhead against bare :func:`solver.run.run_point` calls in one process.

Units contract: times in seconds, throughput in tasks (points + smooth references) per minute.

Usage::

    python benchmarks/bench_sweep.py [--xi1-num 3] [--workers 1 2] [--repeat 3] [--malloc-compare]

The spec is the ``demo`` preset at reduced size (``--xi1-num`` values of xi1 over the same range,
the same xi2 and mu).  Every cluster is warmed up first (imports, numba compilation) so the table
compares steady-state costs:

* ``bare``: ``run_point`` on every task in this process, one after another;
* ``sweep N``: :func:`study.sweep.run_sweep` into a fresh store with N local worker processes
  (time of the whole call: store creation, submission, writes, derived columns);
* every configuration is run ``--repeat`` times, interleaved; the table shows the best time of
  each, and the overhead and efficiency are medians of the ratios within each repetition (whose
  runs are a minute apart: on a shared VM a CPU's speed drifts by +-25 % over minutes);
* ``plain processes, N``: the tasks split over N bare processes (multiprocessing, no Dask, no
  store): the scaling the machine itself allows N independent solver processes;
* efficiency = T(1 worker) / (N T(N workers)) (whole calls), and that of the plain processes
  T(bare) / (N T(plain N)); per-point overhead = T_loop(1 worker) /
  T(bare) - 1, with T_loop the task loop (first submission to last write); the fixed cost of a
  sweep (store creation, derived columns, summary) is printed beside it.

Goals: efficiency >= 90 %, overhead < 5 %.  The machine (nproc, CPU model, load average) is printed:
on a shared machine other jobs' load shows up as lost efficiency.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

# the bare runs get the same one-thread environment as the sweep's workers (set before numpy/numba
# load), so the comparison is like for like
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return (
        f"nproc {os.cpu_count()} (affinity {len(os.sched_getaffinity(0))}), {model}, "
        f"{platform.python_implementation()} {platform.python_version()}, "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )


def reduced_demo(xi1_num: int):
    from study.spec import SweepSpec, load_preset

    d = load_preset("demo").to_dict()
    d["axes"]["xi1"] = {**d["axes"]["xi1"], "num": xi1_num}
    d["description"] = f"demo at reduced size (xi1 num = {xi1_num})"
    return SweepSpec.from_dict(d)


def bare_time(spec) -> tuple[float, int, float]:
    """(wall s, tasks, CPU s) of run_point on every task of the spec (smooth references
    included), one after another in this process."""
    from solver.params import Scene
    from solver.run import run_point
    from study.sweep import smooth_table_for

    settings = spec.settings()
    run_point(Scene(0.0, 0.0, 1.0, spec.delta_max), settings)  # warm-up: imports, numba
    scenes = [Scene(0.0, 0.0, float(m), spec.delta_max) for m in smooth_table_for(spec)[0]]
    scenes += [Scene(*map(float, p), spec.delta_max) for p in spec.points()]
    t0, c0 = time.perf_counter(), time.process_time()
    for sc in scenes:
        run_point(sc, settings)
    return time.perf_counter() - t0, len(scenes), time.process_time() - c0


def _task_scenes(spec) -> list[tuple]:
    from study.sweep import smooth_table_for

    out = [(0.0, 0.0, float(m), spec.delta_max) for m in smooth_table_for(spec)[0]]
    return out + [(*map(float, p), spec.delta_max) for p in spec.points()]


def _plain_worker(scenes, settings, ready, go, done):
    from solver.params import Scene
    from solver.run import run_point
    from solver.settings import Settings

    st = Settings.from_dict(settings)
    run_point(Scene(0.0, 0.0, 1.0, scenes[0][3]), st)  # warm-up: imports, numba
    ready.put(os.getpid())
    go.wait()
    for sc in scenes:
        run_point(Scene(*sc), st)
    done.put(os.getpid())


def plain_processes_time(spec, n: int) -> float:
    """Wall s of the tasks split round-robin over ``n`` plain processes (multiprocessing, no Dask,
    nothing written): what the hardware gives ``n`` independent solver processes.  On a VM whose
    vCPUs share a physical core, or on a busy host, this alone falls short of ideal scaling."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    scenes = _task_scenes(spec)
    settings = spec.settings().to_dict()
    ready, done, go = ctx.Queue(), ctx.Queue(), ctx.Event()
    procs = [
        ctx.Process(target=_plain_worker, args=(scenes[k::n], settings, ready, go, done))
        for k in range(n)
    ]
    for p in procs:
        p.start()
    for _ in procs:
        ready.get()
    t0 = time.perf_counter()
    go.set()
    for _ in procs:
        done.get()
    dt = time.perf_counter() - t0
    for p in procs:
        p.join()
    return dt


def _cpu() -> float:
    import resource

    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _warm(client):
    from study.workers import solve_point

    futs = [
        client.submit(solve_point, -1, 0.0, 0.0, 1.0, 1.0, {}, "warm", pure=False, workers=[w])
        for w in client.nthreads()
    ]
    client.gather(futs)


def sweep_time(spec, n_workers: int, *, dask_malloc: bool = False) -> tuple:
    """(wall s of run_sweep, wall s of its task loop, s the client spent writing, summed solver s
    in the workers, CPU s of workers + client) with ``n_workers`` processes."""
    import dask
    import zarr
    from distributed import Client, LocalCluster

    from study import store as store_mod
    from study.sweep import close_client, run_sweep, start_client
    from study.workers import THREAD_ENV

    if dask_malloc:  # dask's default worker env (MALLOC_TRIM_THRESHOLD_=65536) for comparison
        env = dict(dask.config.get("distributed.nanny.pre-spawn-environ")) | THREAD_ENV
        cfg = {
            "distributed.nanny.pre-spawn-environ": env,
            "distributed.worker.profile.enabled": False,
        }
        with dask.config.set(cfg):
            cluster = LocalCluster(
                n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=":0"
            )
        client = Client(cluster)
    else:
        client, cluster = start_client(n_workers)
    writes = [0.0]
    orig = store_mod.StoreWriter.write_points

    def timed(self, records):
        t = time.perf_counter()
        orig(self, records)
        writes[0] += time.perf_counter() - t

    store_mod.StoreWriter.write_points = timed
    try:
        _warm(client)
        with tempfile.TemporaryDirectory() as tmp:
            w0 = sum(client.run(_cpu).values())
            t0, c0 = time.perf_counter(), _cpu()
            s = run_sweep(spec, Path(tmp) / "b.zarr", client=client, progress=False)
            dt = time.perf_counter() - t0
            loop = float(s["wall_time_s"])  # first submission to last write
            # CPU of the workers and of this process (client, scheduler, writer): robust to the
            # load of other jobs, unlike wall time
            cpu_workers = sum(client.run(_cpu).values()) - w0
            cpu_client = _cpu() - c0
            cpu = cpu_workers + cpu_client
            g = zarr.open_group(str(Path(tmp) / "b.zarr"), mode="r")
            solver_s = float(np.nansum(g["wall_time_s"][:]) + np.nansum(g["smooth_wall_time_s"][:]))
        assert s["counts"]["done"] + s["counts"]["failed"] == spec.n_points
    finally:
        store_mod.StoreWriter.write_points = orig
        close_client(client, cluster)
    print(
        f"  [{n_workers} worker(s){', dask malloc env' if dask_malloc else ''}] CPU s: workers "
        f"{cpu_workers:.2f}, client process (client + scheduler + writer) {cpu_client:.2f}"
    )
    return dt, loop, writes[0], solver_s, cpu


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--xi1-num", type=int, default=3, help="xi1 values of the reduced demo")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument(
        "--malloc-compare", action="store_true", help="also 1 worker with dask's malloc env"
    )
    ap.add_argument(
        "--repeat", type=int, default=3, help="interleaved repetitions; the best of each is kept"
    )
    args = ap.parse_args(argv)
    spec = reduced_demo(args.xi1_num)
    print(f"machine: {machine()}")
    nan = float("nan")
    # Interleaved repetitions, best of each: on a shared VM the speed of a CPU drifts by tens of per
    # cent within minutes, and the best run is the one least disturbed by what else the host runs.
    best: dict = {}
    paired: dict = {"overhead": [], "efficiency": {}, "plain": {}}
    for rep in range(args.repeat):
        t, n_tasks, c = bare_time(spec)
        if rep == 0:
            print(f"spec: {spec.description}; {spec.n_points} points + smooth = {n_tasks} tasks")
        runs = [("bare run_point", 0, (t, t, nan, t, c))]
        for n in args.workers:
            runs.append((f"sweep, {n} worker(s)", n, sweep_time(spec, n)))
        for n in args.workers:
            if n > 1:
                tp = plain_processes_time(spec, n)
                runs.append((f"plain processes, {n} (no Dask)", -n, (tp, tp, nan, nan, nan)))
        this = {key: row for _name, key, row in runs}
        # ratios within one repetition: its runs are a minute apart, under the same conditions
        if 1 in this:
            paired["overhead"].append(this[1][1] / t - 1.0)
            for n in args.workers:
                if n > 1:
                    paired["efficiency"].setdefault(n, []).append(this[1][0] / (n * this[n][0]))
                    paired["plain"].setdefault(n, []).append(t / (n * this[-n][0]))
        if args.malloc_compare:
            runs.append(
                ("sweep, 1 worker, dask malloc env", -1, sweep_time(spec, 1, dask_malloc=True))
            )
        for name, key, row in runs:
            if key not in best or row[0] < best[key][1][0]:
                best[key] = (name, row)
    print(
        f"\nbest of {args.repeat}:\n{'run':34s} {'workers':>7s} {'wall s':>8s} {'tasks/min':>10s} "
        f"{'write ms/pt':>12s} {'solver s':>9s} {'CPU s':>8s}"
    )
    for key, (name, (t, _loop, w, solver_s, cpu)) in best.items():
        wr = f"{1e3 * w / spec.n_points:12.1f}" if np.isfinite(w) else f"{'-':>12s}"
        nw = abs(key) if isinstance(key, int) and key else 1
        print(
            f"{name:34s} {nw:7d} {t:8.2f} {60 * n_tasks / t:10.1f} {wr} {solver_s:9.2f} {cpu:8.2f}"
        )
    print(f"\nload average now: {os.getloadavg()[0]:.2f}")
    t_bare, c_bare = best[0][1][0], best[0][1][4]
    if 1 in best:
        t1, loop1, _w, _s, cpu1 = best[1][1]
        over = float(np.median(paired["overhead"]))
        per = over * t_bare / n_tasks
        print(f"per-point overhead, wall, 1 worker's task loop vs bare, median of the "
              f"{args.repeat} paired ratios {[f'{100 * x:+.1f}' for x in paired['overhead']]}: "
              f"{100 * over:+.1f} % ({1e3 * per:+.1f} ms per task)  [goal < 5 %]")  # fmt: skip
        print(f"time the 1 worker spent outside run_point (dispatch, records, gaps), task loop "
              f"against its summed solver wall time: {100 * (loop1 / best[1][1][3] - 1):+.1f} % "
              "(immune to the VM's drift, blind to interference inside run_point)")  # fmt: skip
        print(f"fixed cost per sweep (store creation, derived columns, summary): "
              f"{t1 - loop1:.2f} s; whole call vs bare: {100 * (t1 / t_bare - 1):+.1f} %")  # fmt: skip
        print(f"overhead, CPU (workers + client + scheduler) vs bare: "
              f"{100 * (cpu1 / c_bare - 1):+.1f} %")  # fmt: skip
        for n in args.workers:
            if n > 1:
                effs, hws = paired["efficiency"][n], paired["plain"][n]
                eff, hw = float(np.median(effs)), float(np.median(hws))
                print(f"parallel efficiency, {n} workers, median of "
                      f"{[f'{100 * x:.1f}' for x in effs]}: {100 * eff:.1f} %  [goal >= 90 %]; "
                      f"{n} plain processes (no Dask, the machine's own scaling): {100 * hw:.1f} %")  # fmt: skip
    print("solver s: summed solver wall time of the tasks as the workers measured it")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
