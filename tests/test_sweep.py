"""Sweeps on a real LocalCluster (2 worker processes): end to end, faults, resume, refusal.

The cluster tests use the real solver at cheap settings (``refine = 0.5`` or smooth/mildly rippled
points at mu ~ 1-2); the whole file stays within a couple of minutes on 2 cores.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
import zarr
from store_helpers import plain_open

from solver import status
from solver.params import Scene
from solver.run import run_point
from study.spec import SweepSpec, load_preset
from study.store import DONE, PENDING, open_store, store_summary
from study.sweep import extend_sweep, run_sweep, smooth_table_for
from study.workers import solve_point, solve_point_packed, unpack_record, worker_info

cluster = pytest.mark.cluster

#: 6 points + 2 smooth references, each ~0.1-1 s at automatic resolution.
FAULT_SPEC = {
    "axes": {"xi1": [4.0], "xi2": [0.02, 0.05, 0.1], "mu": [1.5, 2.0]},
    "description": "fault tests",
}


def _snapshot(path):
    g = zarr.open_group(str(path), mode="r")
    return {k: g[k][:] for k in ("status", "run_id", "wall_time_s", "finished_at", "attempts")}


# --- no cluster -----------------------------------------------------------------------------------


def test_task_wrapper_returns_failed_records():
    bad = solve_point(0, 0.0, 0.1, 1.0, 1.0, {}, "r", kind="point")  # xi1 = 0 with a ripple
    assert bad["status"] == "failed" and bad["message"].startswith("ValueError: xi1 = 0")
    assert bad["code"] == status.RAISED  # one vocabulary from the solver to the store
    assert "Traceback" in bad["traceback"] and "curves" not in bad
    # max_nodes below the mesh: the solver returns a failed, unconverged Result (max_iter = 1 does
    # not fail: the step bisection rescues it, see the report)
    unconv = solve_point(1, 4.0, 0.05, 1.0, 1.0, {"max_nodes": 10, "refine": 0.5}, "r")
    assert unconv["status"] == "failed" and not unconv["converged"]
    assert "max_nodes" in unconv["message"] and "curves" not in unconv
    assert unconv["code"] == status.TOO_LARGE
    ok = solve_point(2, 4.0, 0.05, 1.0, 1.0, {"refine": 0.5}, "r")
    assert ok["status"] == "done" and ok["converged"] and ok["pull_off_force"] > 0
    assert ok["code"] == status.OK
    assert len(ok["curves"]["approach"]["force"]) == ok["curves"]["approach"]["d"].size


def test_records_carry_the_warnings_codes():
    # A coarse mesh at mu = 3 (d_rho = 0.3 > a third of the cohesive zone 0.14): the record keeps
    # the solver's flag with its code, so a store's readers match codes, not text.
    rec = solve_point(3, 0.0, 0.0, 3.0, 1.0, {"d_rho": 0.3}, "r")
    codes = [w["code"] for w in rec["warnings"]]
    assert status.UNDER_RESOLVED_ZONE in codes, rec["warnings"]
    assert all(w["message"] for w in rec["warnings"])


def test_packed_record_round_trips_exactly():
    args = (2, 4.0, 0.05, 1.0, 1.0, {"refine": 0.5}, "r")
    payload = solve_point_packed(*args)
    assert isinstance(payload, bytes)
    rec = unpack_record(payload)
    ref = solve_point(*args)
    volatile = {"task_time_s", "wall_time_s", "solver_time_s", "finished_at"}
    assert {k: v for k, v in rec.items() if k not in volatile | {"curves"}} == {
        k: v for k, v in ref.items() if k not in volatile | {"curves"}
    }
    for br in ("approach", "retraction"):  # the same solve, deterministic: bit for bit
        for f, v in ref["curves"][br].items():
            np.testing.assert_array_equal(rec["curves"][br][f], v)
    assert unpack_record(ref) is ref  # a plain record passes through


def test_mismatched_spec_is_refused(tmp_path):
    from study.sweep.run import create_store_for

    spec = load_preset("tiny")
    path = tmp_path / "s.zarr"
    create_store_for(spec, path)
    other = SweepSpec.from_dict({**spec.to_dict(), "run": {"delta_max": 1.5}})
    with pytest.raises(ValueError, match=r"holds a different sweep \(sections differ: \['run'\]\)"):
        run_sweep(other, path, progress=False)
    from study.cli import main

    assert main(["sweep", "--preset", "demo", "--store", str(path)]) == 2


def test_sampled_mu_gets_a_log_table():
    spec = SweepSpec.from_dict(
        {
            "axes": {"xi1": [5.0], "xi2": [0.1], "mu": {"min": 0.8, "max": 2.5, "scale": "log"}},
            "sample": {"method": "lhs", "n": 6},
        }
    )
    mu, kind = smooth_table_for(spec)
    assert kind == "table" and 8 <= mu.size <= 12
    np.testing.assert_allclose([mu[0], mu[-1]], [0.8, 2.5])
    np.testing.assert_allclose(np.diff(np.log(mu)), np.log(mu[1] / mu[0]))


# --- on the cluster -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_store(tmp_path_factory, dask_client):
    path = tmp_path_factory.mktemp("tiny") / "tiny.zarr"
    summary = run_sweep("tiny", path, client=dask_client, progress=False)
    return path, summary


@cluster
@pytest.mark.timeout(120)
def test_tiny_end_to_end(tiny_store, dask_client):
    path, s = tiny_store
    spec = load_preset("tiny")
    assert s["counts"] == {"pending": 0, "done": spec.n_points, "failed": 0}
    assert s["smooth_counts"]["done"] == 2 and s["run_done"] == spec.n_points
    ds = open_store(path)
    assert set(ds["pull_off_force"].dims) == {"xi1", "xi2", "mu"}
    assert np.all(ds["status"].values == "done")
    # the smooth points are their own reference
    np.testing.assert_allclose(ds["strengthening_ratio"].sel(xi2=0.0).values, 1.0, rtol=1e-12)
    assert np.all(np.isfinite(ds["strengthening_ratio"].values))
    assert ds["smooth_pull_off_force"].sizes["smooth"] == 2
    # plain readers; the finished sweep left consolidated metadata: open_zarr without a warning
    assert xr.open_zarr(str(path), consolidated=False).sizes["point"] == spec.n_points
    assert plain_open(path)["status"].values.tolist() == [DONE] * spec.n_points
    assert zarr.open_group(str(path), mode="r")["status"][:].tolist() == [DONE] * spec.n_points
    # threads pinned in every worker
    for info in dask_client.run(worker_info).values():
        assert info["env"]["NUMBA_NUM_THREADS"] == "1" and info["env"]["OMP_NUM_THREADS"] == "1"
        # ... and the pools themselves, pinned once per process by the first task, stay at 1
        assert info["threadpools"] and all(n == 1 for _, n in info["threadpools"])
    # the same command again runs nothing
    again = run_sweep("tiny", path, client=dask_client, progress=False)
    assert again["run_points"] == 0 and again["counts"]["done"] == spec.n_points


@cluster
@pytest.mark.timeout(120)
def test_store_equals_run_point(tiny_store):
    path, _ = tiny_store
    spec = load_preset("tiny")
    ds = open_store(path, grid=False)
    i = int(np.flatnonzero((ds["xi2"].values > 0) & (ds["mu"].values == 1.0))[0])
    scene = Scene(ds["xi1"].values[i], ds["xi2"].values[i], ds["mu"].values[i], spec.delta_max)
    res = run_point(scene, spec.settings())
    assert ds["pull_off_force"].values[i] == pytest.approx(res.pull_off_force, rel=1e-12)
    assert ds["dissipated_energy"].values[i] == pytest.approx(res.dissipated_energy, rel=1e-12)
    assert ds["n_jumps"].values[i] == res.n_jumps and ds["n_steps"].values[i] == res.n_steps
    for br in ("approach", "retraction"):
        n = int(ds[f"{br}_n"].values[i])
        assert n == len(getattr(res, br))
        for f in ("d", "delta", "force", "contact_radius"):
            got = ds[f"{br}_{f}"].values[i]
            np.testing.assert_allclose(got[:n], getattr(getattr(res, br), f), rtol=1e-12)
            assert np.all(np.isnan(got[n:]))


def _worker_clocks() -> dict:
    import dask

    from study.sweep import QUIET_CLOCKS

    return {k: dask.config.get(k) for k in QUIET_CLOCKS}


@cluster
def test_local_cluster_workers_run_with_the_quiet_clocks(dask_client):
    # dask's 20 ms tick and 100 ms memory monitor cost an idle worker ~2 % of a CPU, taken from the
    # solver that shares its core and GIL; the local cluster's workers must get the slower clocks
    from study.sweep import QUIET_CLOCKS

    for got in dask_client.run(_worker_clocks).values():
        assert got == QUIET_CLOCKS


@cluster
@pytest.mark.timeout(180)
def test_worker_killed_mid_sweep(tmp_path, dask_client):
    path = tmp_path / "kill.zarr"
    pids = dask_client.run(os.getpid)
    killed = []

    def kill_one(rec):
        if killed:
            return
        busy = {w: ks for w, ks in dask_client.processing().items() if ks}
        if busy:
            w = sorted(busy)[0]
            killed.append((w, sorted(busy[w])))
            os.kill(pids[w], signal.SIGKILL)

    seen = []
    s = run_sweep(
        FAULT_SPEC,
        path,
        client=dask_client,
        progress=False,
        callback=lambda r: (seen.append((r["kind"], r["index"])), kill_one(r)),
    )
    assert killed, "no task was running when the callback fired"
    n = SweepSpec.from_dict(FAULT_SPEC).n_points
    assert s["counts"] == {"pending": 0, "done": n, "failed": 0}
    # every point (and smooth reference) written exactly once
    assert len(seen) == len(set(seen)) == n + 2
    assert zarr.open_group(str(path), mode="r")["attempts"][:].tolist() == [1] * n
    dask_client.wait_for_workers(2, timeout=60)


@cluster
@pytest.mark.timeout(180)
def test_interrupt_then_resume(tmp_path, dask_client):
    path = tmp_path / "int.zarr"
    n = SweepSpec.from_dict(FAULT_SPEC).n_points
    got = []

    def stop_after_4(rec):
        got.append(rec)
        if len(got) == 4:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(FAULT_SPEC, path, client=dask_client, progress=False, callback=stop_after_4)
    before = _snapshot(path)
    done = before["status"] == DONE
    # everything received before the interrupt was written, nothing half-written is marked done
    n_points_got = sum(r["kind"] == "point" for r in got)
    assert done.sum() == n_points_got and 0 < done.sum() < n
    assert np.all(np.isnan(zarr.open_group(str(path))["pull_off_force"][:][~done]))
    assert np.all(before["status"][~done] == PENDING)
    prov = store_summary(path)["provenance"]
    assert prov["runs"][-1]["interrupted"]
    # the stopped sweep consolidated the store as it left it
    np.testing.assert_array_equal(plain_open(path)["status"].values, before["status"])
    s = run_sweep(FAULT_SPEC, path, client=dask_client, progress=False)
    after = _snapshot(path)
    assert s["counts"] == {"pending": 0, "done": n, "failed": 0}
    assert s["run_done"] == n - done.sum()
    # the finished points were not recomputed
    for k in ("run_id", "wall_time_s", "finished_at"):
        np.testing.assert_array_equal(after[k][done], before[k][done])
    assert np.all(after["attempts"] == 1)
    assert len(set(after["run_id"].tolist())) == 2


@cluster
@pytest.mark.timeout(120)
def test_unconverged_points_stored_as_failed(tmp_path, dask_client):
    path = tmp_path / "fail.zarr"
    spec = {**load_preset("tiny").to_dict(), "solver": {"refine": 0.5, "max_nodes": 10}}
    s = run_sweep(spec, path, client=dask_client, progress=False)
    n = SweepSpec.from_dict(spec).n_points
    assert s["counts"]["failed"] == n and s["run_failed"] == n
    ds = open_store(path, grid=False)
    assert np.all(ds["status"].values == "failed") and not ds["converged"].values.any()
    assert np.all(np.isnan(ds["pull_off_force"].values))
    assert np.all(np.isnan(ds["strengthening_ratio"].values))
    assert np.all(ds["n_iterations"].values >= 0) and all(ds["message"].values)
    summ = store_summary(path)
    assert len(summ["failed"]) == n and summ["failed"][0]["message"]
    # the solver's code is a stored field, the store's readers match it
    assert {f["code"] for f in summ["failed"]} == {status.TOO_LARGE}
    assert summ["smooth"]["counts"]["failed"] == 2
    # --retry-failed reruns them (they fail again: same settings)
    s2 = run_sweep(spec, path, client=dask_client, progress=False, retry_failed=True)
    assert s2["run_failed"] == n
    assert zarr.open_group(str(path), mode="r")["attempts"][:].tolist() == [2] * n


@cluster
@pytest.mark.timeout(120)
def test_extend_sweep_appends_off_grid_points(tmp_path, dask_client):
    path = tmp_path / "ext.zarr"
    run_sweep("tiny", path, client=dask_client, progress=False)
    n0 = load_preset("tiny").n_points
    new = np.array([[4.0, 0.03, 1.2], [4.0, 0.05, 1.0], [4.0, 0.03, 1.2]])  # an old one, a dup
    s = extend_sweep(path, new, client=dask_client)
    assert s["n_appended"] == 1 and s["indices"][0] == s["indices"][2] == n0
    assert s["run_done"] == 1 and s["run_smooth"] == 1  # a new exact smooth reference at mu=1.2
    ds = open_store(path)
    assert "point" in ds.dims and ds.sizes["point"] == n0 + 1
    assert ds["source"].values[-1] == 1 and ds["status"].values[-1] == "done"
    assert 1.2 in ds["smooth_mu"].values
    assert np.isfinite(ds["strengthening_ratio"].values[-1])
    plain = plain_open(path)  # consolidated again after the append: the new shapes
    assert plain.sizes["point"] == n0 + 1 and 1.2 in plain["smooth_mu"].values
    with pytest.raises(ValueError, match=r"points\[0\]"):
        extend_sweep(path, np.array([[0.0, 0.1, 1.0]]), client=dask_client)


@cluster
@pytest.mark.timeout(180)
def test_cli_sigint_leaves_a_resumable_store(tmp_path, dask_client):
    # 48 points of ~0.2-1 s on one worker: still running when Ctrl-C arrives (sent as soon as the
    # first results are on disk)
    spec = tmp_path / "s.toml"
    spec.write_text(
        "[axes]\nxi1 = [12.0, 24.0, 36.0]\nxi2 = [0.05, 0.1, 0.2, 0.3]\nmu = [1.5, 2.0, 2.5, 3.0]\n"
        "[run]\ndelta_max = 1.0\n"
    )
    path = tmp_path / "cli.zarr"
    cmd = [sys.executable, "-m", "study.cli", "sweep", str(spec), "--store", str(path)]
    proc = subprocess.Popen([*cmd, "--workers", "1", "--no-progress"], stderr=subprocess.PIPE)
    try:
        # Wait for the event (a point marked done on disk), not for a fixed window: the loop ends
        # when it is seen or when the sweep process ends on its own (then the assert below says
        # so); pytest-timeout (the test body only) bounds a sweep that hangs.
        while proc.poll() is None:
            if (path / "status" / "zarr.json").exists():
                try:
                    if (zarr.open_group(str(path), mode="r")["status"][:] == DONE).any():
                        break
                except Exception:  # caught mid-write by the sweep: look again
                    pass
            time.sleep(0.2)
        assert proc.poll() is None, "the sweep ended before the interrupt"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate()  # its exit is the event; the test's timeout bounds it
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err.decode()[-2000:]
    assert b"interrupted" in err
    st = zarr.open_group(str(path), mode="r")["status"][:]
    assert set(st.tolist()) <= {PENDING, DONE} and (st == PENDING).any()
    np.testing.assert_array_equal(plain_open(path)["status"].values, st)  # Ctrl-C consolidated
    before = _snapshot(path)
    s = run_sweep(SweepSpec.from_toml(spec), path, client=dask_client, progress=False)
    assert s["counts"]["done"] == st.size and s["run_done"] == (st == PENDING).sum()
    after = _snapshot(path)
    # points finished before Ctrl-C kept (not recomputed)
    np.testing.assert_array_equal(after["run_id"][st == DONE], before["run_id"][st == DONE])
    assert np.all(after["attempts"] == 1)
    from study.cli import main

    assert main(["status", str(path)]) == 0


@cluster
@pytest.mark.timeout(120)
def test_external_scheduler_is_used_and_left_running(tmp_path, dask_client):
    addr = dask_client.scheduler.address
    s = run_sweep("tiny", tmp_path / "ext.zarr", scheduler=addr, progress=False)
    assert s["counts"]["done"] == load_preset("tiny").n_points and s["workers"] == 2
    runs = store_summary(tmp_path / "ext.zarr")["provenance"]["runs"]
    assert runs[-1]["scheduler"] == addr
    # our Client(address) was closed, the cluster was not touched
    assert dask_client.status == "running" and len(dask_client.nthreads()) == 2


@cluster
@pytest.mark.timeout(120)
def test_delta_max_axis_sweep(tmp_path, dask_client):
    """A study with delta_max as an axis (issue 17): each point runs at its own preload, the
    store's gridded view has the dimension, and a resume finds nothing to do (4 points at mu = 1
    on the coarse mesh, ~0.1 s each)."""
    from solver.settings import Settings

    spec = SweepSpec.from_dict(
        {
            "axes": {"xi1": [4.0], "xi2": [0.0, 0.2], "mu": [1.0], "delta_max": [0.3, 2.0]},
            "solver": {"refine": 0.5},
        }
    )
    path = tmp_path / "dm.zarr"
    s = run_sweep(spec, path, client=dask_client, progress=False)
    assert s["counts"] == {"pending": 0, "done": 4, "failed": 0}
    ds = open_store(path)
    assert ds["pull_off_force"].dims == ("xi1", "xi2", "mu", "delta_max")
    for dm in (0.3, 2.0):
        ref = run_point(Scene(4.0, 0.2, 1.0, dm), Settings.from_dict({"refine": 0.5}))
        got = ds["pull_off_force"].sel(xi1=4.0, xi2=0.2, mu=1.0, delta_max=dm).item()
        # the same run_point in a worker (as test_store_equals_run_point): round-off at most
        assert got == pytest.approx(ref.pull_off_force, rel=1e-12)
        curve = ds["approach_delta"].sel(xi1=4.0, xi2=0.2, mu=1.0, delta_max=dm).values
        # the approach ends at the point's own delta_max (to the path's last step)
        assert np.nanmax(curve) == pytest.approx(dm, rel=1e-9)
    assert run_sweep(spec, path, client=dask_client, progress=False)["run_points"] == 0
    with pytest.raises(ValueError, match=r"expected \(n, 4\) columns xi1, xi2, mu, delta_max"):
        extend_sweep(path, np.array([[4.0, 0.1, 1.0]]), client=dask_client)
