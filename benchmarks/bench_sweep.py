"""Benchmark of the sweep machinery: throughput with 1 and 2 workers, parallel efficiency, and the
per-point overhead against bare :func:`solver.run.run_point` calls in a plain process.

Units contract: times in seconds, throughput in tasks (points + smooth references) per minute.

Usage::

    python benchmarks/bench_sweep.py [--xi1-num 3] [--workers 1 2] [--repeat 5] [--pin both]
                                     [--block 11] [--block-repeat 3] [--malloc-compare]
    python benchmarks/bench_sweep.py --isolation [--xi1-num 3] [--block 11] [--block-repeat 3]

The spec is the ``demo`` preset at reduced size (``--xi1-num`` values of xi1 over the same range,
the same xi2 and mu).  Every process is warmed up first (imports, numba compilation) so the table
compares steady-state costs:

* ``bare``: ``run_point`` on every task, one after another, in a plain process with no Dask
  threads beside it (the bare solver, nothing else);
* ``sweep N``: :func:`study.sweep.run_sweep` into a fresh store with N local worker processes
  (time of the whole call: store creation, submission, writes, derived columns);
* ``plain processes, N``: the tasks split over N bare processes (multiprocessing, no Dask, no
  store): the scaling the machine itself allows N independent solver processes;
* ``--pin``: everything once without CPU pinning (``ripple sweep``'s default) and once pinned
  (``--pin-cpus``: each worker on a CPU of its own, the client on the rest; the bare and plain
  processes on the same CPUs as the workers, like for like);
* every configuration is run ``--repeat`` times, interleaved, the order of the two modes
  reversed every other repetition; the overhead and efficiency are medians (with quartiles) of the
  ratios within each repetition, whose runs are seconds apart: on a shared VM a CPU's speed drifts
  by +-25 % over minutes;
* efficiency = T(1 worker) / (N T(N workers)) (whole calls), and that of the plain processes
  T(bare) / (N T(plain N)); per-point overhead = T_loop(1 worker) / T(bare) - 1, with T_loop the
  task loop (first submission to last write); the fixed cost of a sweep (store creation, derived
  columns, summary) is printed beside it;
* the per-point overhead is also measured block-interleaved (:func:`interleaved_overhead`): a
  warm 1-worker cluster and a warm bare process take blocks of ``--block`` tasks in turn,
  seconds apart, ``--block-repeat`` passes; ratio of the summed times with a bootstrap interval.
  Whole runs scatter by more than the goal on a drifting VM; this is the number to quote.

``--isolation`` measures only what a time limit per point costs (``point_timeout_s``: each point
solved in a forked child of its worker, :mod:`study.isolation`): one warm 1-worker cluster takes
blocks of ``--block`` tasks through the sweep's task loop alternately with and without a limit
(the order reversed every other block, ``--block-repeat`` passes); ratio of the summed times to
the last result, with a bootstrap interval, and the same in ms per task.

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

from solver.threads import THREAD_ENV, pin_environment

# the bare runs get the same one-thread environment as the sweep's workers (set before numpy/numba
# load), so the comparison is like for like
pin_environment()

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


def _task_scenes(spec) -> list[tuple]:
    from study.sweep import smooth_table_for

    out = [(0.0, 0.0, float(m), spec.delta_max) for m in smooth_table_for(spec)[0]]
    return out + [(*map(float, p), spec.delta_max) for p in spec.points()]


def _bare_runner(settings: dict, cpu: int | None):
    """In a fresh process: pin it to ``cpu`` (None: leave it free), warm up (imports, numba) and
    return a function that runs a list of scene tuples one after another."""
    from solver.params import Scene
    from solver.run import run_point
    from solver.settings import Settings

    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    st = Settings.from_dict(settings)
    run_point(Scene(0.0, 0.0, 1.0, 1.0), st)

    def run(scenes):
        for sc in scenes:
            run_point(Scene(*sc), st)

    return run


def _plain_worker(scenes, settings, cpu, ready, go, done):
    run = _bare_runner(settings, cpu)
    ready.put(os.getpid())
    go.wait()
    c0 = time.process_time()
    run(scenes)
    done.put(time.process_time() - c0)


def plain_processes_time(spec, n: int, *, pin: bool = False) -> tuple[float, float]:
    """(wall s, CPU s) of the tasks split round-robin over ``n`` plain processes (multiprocessing,
    no Dask, nothing written).  ``n = 1`` is the bare baseline: ``run_point`` on every task, one
    after another, in a process with no Dask threads beside it.  For ``n > 1`` it is what the
    hardware gives ``n`` independent solver processes (on a VM whose vCPUs share a physical core,
    or on a busy host, this alone falls short of ideal scaling).  With ``pin`` the processes take
    the CPUs that ``start_client(n, pin_cpus=True)`` gives its workers."""
    import multiprocessing as mp

    from study.affinity import available_cpus, plan

    ctx = mp.get_context("spawn")
    scenes = _task_scenes(spec)
    settings = spec.settings().to_dict()
    cpus = plan(n, available_cpus())[0] if pin else [None] * n
    ready, done, go = ctx.Queue(), ctx.Queue(), ctx.Event()
    procs = [
        ctx.Process(target=_plain_worker, args=(scenes[k::n], settings, cpus[k], ready, go, done))
        for k in range(n)
    ]
    for p in procs:
        p.start()
    for _ in procs:
        ready.get()
    t0 = time.perf_counter()
    go.set()
    cpu = sum(done.get() for _ in procs)
    dt = time.perf_counter() - t0
    for p in procs:
        p.join()
    return dt, cpu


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


def sweep_time(spec, n_workers: int, *, dask_malloc: bool = False, pin: bool = False) -> tuple:
    """(wall s of run_sweep, wall s of its task loop, s the client spent writing, summed solver s
    in the workers, CPU s of workers + client) with ``n_workers`` processes."""
    import dask
    import zarr
    from distributed import Client, LocalCluster

    from study.store import writer as store_mod
    from study.sweep import QUIET_CLOCKS, close_client, run_sweep, start_client

    if dask_malloc:  # start_client's cluster but with dask's MALLOC_TRIM_THRESHOLD_=65536 kept
        env = dict(dask.config.get("distributed.nanny.pre-spawn-environ")) | THREAD_ENV
        cfg = {
            "distributed.nanny.pre-spawn-environ": env,
            "distributed.worker.profile.enabled": False,
            **QUIET_CLOCKS,
        }
        with dask.config.set(cfg):
            cluster = LocalCluster(
                n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=":0"
            )
        client = Client(cluster)
    else:
        client, cluster = start_client(n_workers, pin_cpus=pin)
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
        f"  [{n_workers} worker(s){', pinned' if pin else ''}"
        f"{', dask malloc env' if dask_malloc else ''}] CPU s: workers "
        f"{cpu_workers:.2f}, client process (client + scheduler + writer) {cpu_client:.2f}"
    )
    return dt, loop, writes[0], solver_s, cpu


def _bare_server(settings, cpu, inbox, outbox):
    """A bare process that runs the scenes it is sent, one list at a time, and reports the wall
    time of each list (None stops it)."""
    run = _bare_runner(settings, cpu)
    outbox.put("ready")
    while (scenes := inbox.get()) is not None:
        t0 = time.perf_counter()
        run(scenes)
        outbox.put(time.perf_counter() - t0)


def _fresh_store(spec, path: Path) -> tuple:
    """A new store for ``spec`` at ``path``: its writer and every task (smooth references first)."""
    from study.store.writer import StoreWriter
    from study.sweep import create_store_for, task_list

    create_store_for(spec, path)
    writer = StoreWriter(path)
    smooth = np.arange(len(writer.smooth_table()["mu"]))
    return writer, task_list(writer, np.arange(spec.n_points), smooth)


def interleaved_overhead(spec, *, pin: bool, block: int, repeat: int) -> dict:
    """Per-point overhead with the bare runs and the sweep interleaved block by block.

    A warm 1-worker cluster and a warm bare process wait side by side (idle, so they do not
    disturb each other); blocks of ``block`` tasks run alternately on each, the order reversed
    every other block, through the sweep's own task loop (:func:`study.sweep.loop.execute`: sliding
    window, ``as_completed``, records, batched writes).  Block pairs are seconds apart, so the VM's
    drift (tens of seconds to minutes) cancels in their ratio.  A block's sweep time runs from its
    first submission to its last result received; the write that follows it, which a long sweep
    pays once, is reported apart.  Each block still pays the first dispatch and the writes within
    it at a block's rate, so this overstates a long sweep's per-point overhead a little.
    """
    import multiprocessing as mp

    from study.affinity import available_cpus, plan
    from study.sweep import close_client, execute, start_client

    ctx = mp.get_context("spawn")
    cpu = plan(1, available_cpus())[0][0] if pin else None
    inbox, outbox = ctx.Queue(), ctx.Queue()
    proc = ctx.Process(
        target=_bare_server, args=(spec.settings().to_dict(), cpu, inbox, outbox), daemon=True
    )
    proc.start()
    client, cluster = start_client(1, pin_cpus=pin)
    pairs, final = [], []
    try:
        _warm(client)
        assert outbox.get(timeout=300) == "ready"
        for rep in range(repeat):
            with tempfile.TemporaryDirectory() as tmp:
                writer, tasks = _fresh_store(spec, Path(tmp) / "i.zarr")
                for b, k in enumerate(range(0, len(tasks), block)):
                    chunk = tasks[k : k + block]
                    scenes = [(x1, x2, m, dm) for _kind, _i, x1, x2, m, dm, _k in chunk]
                    times = {}
                    for arm in ("bare", "sweep") if (rep + b) % 2 == 0 else ("sweep", "bare"):
                        if arm == "bare":
                            inbox.put(scenes)
                            times[arm] = outbox.get()
                        else:
                            c = execute(
                                writer, chunk, client, f"i{rep}", progress=False,
                                callback=None, window=None,
                            )  # fmt: skip
                            # to the last result received: a long sweep writes its final batch
                            # once (its fixed cost), not once per block
                            times[arm] = c["last_result_s"]
                            final.append(c["wall_time_s"] - c["last_result_s"])
                    pairs.append((times["bare"], times["sweep"]))
    finally:
        inbox.put(None)
        proc.join(timeout=30)
        close_client(client, cluster)
    bare, sweep = np.array(pairs).T
    # bootstrap over block pairs: how far the VM's noise leaves the ratio of sums uncertain
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(pairs), size=(4000, len(pairs)))
    boot = sweep[idx].sum(axis=1) / bare[idx].sum(axis=1) - 1
    return {
        "pairs": len(pairs),
        "sum_ratio": sweep.sum() / bare.sum() - 1,
        "ci90": np.percentile(boot, [5, 95]),
        "ratios": sweep / bare - 1,
        "bare_s": bare.sum(),
        "sweep_s": sweep.sum(),
        "final_write_s": np.median(final),
    }


def _fork_cost(n: int) -> dict:
    """In a worker: median seconds of one cheap point in the process itself and in a forked child
    (:func:`study.workers.solve_point_isolated`), ``n`` alternating pairs."""
    from study.workers import solve_point, solve_point_isolated

    args = (0, 4.0, 0.05, 1.0, 1.0, {"refine": 0.5}, "fork-cost", "point")
    solve_point_isolated(*args, timeout_s=600)  # warm
    plain, iso = [], []
    for k in range(n):
        for arm in ("plain", "iso") if k % 2 == 0 else ("iso", "plain"):
            t0 = time.perf_counter()
            if arm == "plain":
                solve_point(*args)
                plain.append(time.perf_counter() - t0)
            else:
                solve_point_isolated(*args, timeout_s=600)
                iso.append(time.perf_counter() - t0)
    rss = 0
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1]) // 1024
    d = np.array(iso) - np.array(plain)
    return {"plain_s": float(np.median(plain)), "iso_s": float(np.median(iso)),
            "diff_ms": 1e3 * float(np.median(d)), "q": 1e3 * np.percentile(d, [25, 75]),
            "rss_mb": rss}  # fmt: skip


def isolation_overhead(spec, *, block: int, repeat: int, limit_s: float = 3600.0) -> dict:
    """What a time limit per point costs: blocks of tasks through the sweep's task loop on one
    warm worker, alternately in the worker itself and in a forked child (``point_timeout_s``)."""
    from study.sweep import close_client, execute, start_client
    from study.sweep.loop import RunOptions

    client, cluster = start_client(1)
    pairs = []
    try:
        _warm(client)
        # the fork's own cost, inside a warm worker process (its size is what a fork copies):
        # one cheap point (~0.05 s) solved alternately in the worker and in a forked child
        micro = client.submit(_fork_cost, 40, pure=False).result()
        for rep in range(repeat):
            with tempfile.TemporaryDirectory() as tmp:
                writer, tasks = _fresh_store(spec, Path(tmp) / "i.zarr")
                for b, k in enumerate(range(0, len(tasks), block)):
                    chunk = tasks[k : k + block]
                    times = {}
                    arms = ("plain", "isolated") if (rep + b) % 2 == 0 else ("isolated", "plain")
                    for arm in arms:
                        opts = RunOptions(point_timeout_s=limit_s if arm == "isolated" else None)
                        c = execute(
                            writer, chunk, client, f"{arm}{rep}", progress=False, callback=None,
                            window=None, options=opts,
                        )  # fmt: skip
                        times[arm] = c["last_result_s"]
                    pairs.append((times["plain"], times["isolated"], len(chunk)))
    finally:
        close_client(client, cluster)
    plain, iso, n = np.array(pairs).T
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(pairs), size=(4000, len(pairs)))
    boot = iso[idx].sum(axis=1) / plain[idx].sum(axis=1) - 1
    return {
        "micro": micro,
        "pairs": len(pairs),
        "tasks": int(n.sum()),
        "sum_ratio": iso.sum() / plain.sum() - 1,
        "ci90": np.percentile(boot, [5, 95]),
        "ms_per_task": 1e3 * (iso.sum() - plain.sum()) / n.sum(),
        "plain_s": plain.sum(),
        "isolated_s": iso.sum(),
    }


def _one_repetition(spec, workers, pin: bool) -> dict:
    """Every configuration once: key 0 the bare baseline, n > 0 a sweep with n workers, -n the
    plain processes; values (wall s, task-loop s, write s, solver s, CPU s)."""
    nan = float("nan")
    t, c = plain_processes_time(spec, 1, pin=pin)
    runs = {0: (t, t, nan, t, c)}
    for n in workers:
        runs[n] = sweep_time(spec, n, pin=pin)
    for n in workers:
        if n > 1:
            tp, cp = plain_processes_time(spec, n, pin=pin)
            runs[-n] = (tp, tp, nan, nan, cp)
    return runs


def _label(key: int) -> str:
    if key == 0:
        return "bare run_point (plain process)"
    if key > 0:
        return f"sweep, {key} worker(s)"
    return f"plain processes, {-key} (no Dask)"


def _quartiles(x) -> str:
    q = np.percentile(100 * np.asarray(x), [25, 50, 75])
    return f"{q[1]:+.1f} % (quartiles {q[0]:+.1f} .. {q[2]:+.1f})"


def report(spec, n_tasks: int, reps: list[dict], pin: bool) -> None:
    """Best-of table and the medians of the ratios within each repetition."""
    tag = "pinned (workers on a CPU each, client on the rest)" if pin else "not pinned"
    best = {k: min((r[k] for r in reps), key=lambda row: row[0]) for k in reps[0]}
    print(
        f"\n== {tag}: best of {len(reps)} ==\n{'run':34s} {'workers':>7s} {'wall s':>8s} "
        f"{'tasks/min':>10s} {'write ms/pt':>12s} {'solver s':>9s} {'CPU s':>8s}"
    )
    for key, (t, _loop, w, solver_s, cpu) in best.items():
        wr = f"{1e3 * w / spec.n_points:12.1f}" if np.isfinite(w) else f"{'-':>12s}"
        print(
            f"{_label(key):34s} {abs(key) or 1:7d} {t:8.2f} {60 * n_tasks / t:10.1f} {wr} "
            f"{solver_s:9.2f} {cpu:8.2f}"
        )
    if 1 in best:
        over = [r[1][1] / r[0][0] - 1 for r in reps]
        outside = [r[1][1] / r[1][3] - 1 for r in reps]
        cpu_over = [r[1][4] / r[0][4] - 1 for r in reps]
        fixed = [r[1][0] - r[1][1] for r in reps]
        print(f"per-point overhead, wall, 1 worker's task loop vs the bare process, median of "
              f"{len(reps)} paired ratios {[f'{100 * x:+.1f}' for x in over]}: "
              f"{_quartiles(over)}, {1e3 * np.median(over) * best[0][0] / n_tasks:+.1f} ms "
              "per task  [goal < 5 %]")  # fmt: skip
        print(f"  of which outside run_point (dispatch, records, gaps; task loop vs the solver "
              f"time the worker measured, immune to the drift): {_quartiles(outside)}")  # fmt: skip
        print(f"  CPU (workers + client + scheduler) vs bare: {_quartiles(cpu_over)}; fixed cost "
              f"per sweep (store, derived columns): {np.median(fixed):.2f} s")  # fmt: skip
    for n in (k for k in best if k > 1):
        eff = [r[1][0] / (n * r[n][0]) for r in reps]
        hw = [r[0][0] / (n * r[-n][0]) for r in reps]
        print(f"parallel efficiency, {n} workers, T(1 worker) / ({n} T({n} workers)), median of "
              f"{[f'{100 * x:.1f}' for x in eff]}: {100 * np.median(eff):.1f} %  [goal >= 90 %]; "
              f"{n} plain processes (no Dask, the machine's own scaling): "
              f"{100 * np.median(hw):.1f} %")  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--xi1-num", type=int, default=3, help="xi1 values of the reduced demo")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument(
        "--pin",
        choices=("off", "on", "both"),
        default="both",
        help="CPU pinning of the local cluster (and of the plain processes alike)",
    )
    ap.add_argument(
        "--malloc-compare", action="store_true", help="also 1 worker with dask's malloc env"
    )
    ap.add_argument("--repeat", type=int, default=5, help="interleaved repetitions")
    ap.add_argument(
        "--block", type=int, default=11, help="tasks per block of the interleaved overhead run"
    )
    ap.add_argument(
        "--block-repeat", type=int, default=3, help="passes over the tasks, interleaved overhead"
    )
    ap.add_argument(
        "--isolation", action="store_true", help="only the cost of a time limit per point"
    )
    args = ap.parse_args(argv)
    spec = reduced_demo(args.xi1_num)
    n_tasks = len(_task_scenes(spec))
    print(f"machine: {machine()}")
    print(f"spec: {spec.description}; {spec.n_points} points + smooth = {n_tasks} tasks")
    if args.isolation:
        r = isolation_overhead(spec, block=args.block, repeat=args.block_repeat)
        print(f"time limit per point (a forked child serving them), 1 worker, blocks of {args.block} "
              f"tasks ({r['pairs']} block pairs, {r['tasks']} tasks, {r['plain_s']:.1f} s in "
              f"the worker, {r['isolated_s']:.1f} s isolated): {100 * r['sum_ratio']:+.1f} % "
              f"(bootstrap 90 % interval {100 * r['ci90'][0]:+.1f} .. "
              f"{100 * r['ci90'][1]:+.1f}), {r['ms_per_task']:+.1f} ms per task")  # fmt: skip
        m = r["micro"]
        print(f"  the child alone, in the warm worker (RSS {m['rss_mb']} MB), one point of "
              f"{1e3 * m['plain_s']:.0f} ms, median of 40 alternating pairs: "
              f"{m['diff_ms']:+.1f} ms per point (quartiles {m['q'][0]:+.1f} .. "
              f"{m['q'][1]:+.1f})")  # fmt: skip
        print(f"load average now: {os.getloadavg()[0]:.2f}")
        return 0
    modes = {"off": [False], "on": [True], "both": [False, True]}[args.pin]
    reps: dict = {m: [] for m in modes}
    # Interleaved repetitions, the order reversed every other one: on a shared VM a CPU's speed
    # drifts by tens of per cent within minutes, so only ratios within one repetition (runs seconds
    # apart) are compared, and the reversal cancels a steady drift between the two modes.
    for rep in range(args.repeat):
        for pin in modes if rep % 2 == 0 else modes[::-1]:
            reps[pin].append(_one_repetition(spec, args.workers, pin))
        if args.malloc_compare:
            sweep_time(spec, 1, dask_malloc=True)
    inter = {}
    if 1 in args.workers and args.block_repeat > 0:
        for pin in modes:
            inter[pin] = interleaved_overhead(
                spec, pin=pin, block=args.block, repeat=args.block_repeat
            )
    print(f"\nload average now: {os.getloadavg()[0]:.2f}")
    for pin in modes:
        if args.repeat > 0:
            report(spec, n_tasks, reps[pin], pin)
        if pin in inter:
            r = inter[pin]
            print(f"per-point overhead, 1 worker, {'pinned' if pin else 'not pinned'}, bare and "
                  f"sweep interleaved in blocks of {args.block} tasks ({r['pairs']} block pairs, "
                  f"{r['bare_s']:.1f} s bare, {r['sweep_s']:.1f} s sweep): sum of sweep / sum of "
                  f"bare {100 * r['sum_ratio']:+.1f} % (bootstrap 90 % interval "
                  f"{100 * r['ci90'][0]:+.1f} .. {100 * r['ci90'][1]:+.1f}); block ratios "
                  f"{_quartiles(r['ratios'])}  "
                  f"[goal < 5 %]; final write after the last result {1e3 * r['final_write_s']:.0f}"
                  " ms (once per sweep, not counted)")  # fmt: skip
    print("solver s: summed solver wall time of the tasks as the workers measured it")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
