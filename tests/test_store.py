"""The Zarr store: layout, the writer's records, readers (zarr, xarray, open_store); no cluster."""

from __future__ import annotations

import json
import os
import signal
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr
import zarr
from store_helpers import is_consolidated, plain_open

from study import smooth_reference
from study.spec import SweepSpec
from study.store import (
    CURVE_CHUNK,
    CURVE_FIELDS,
    DONE,
    FAILED,
    PENDING,
    SCHEMA_VERSION,
    StoreWriter,
    consolidated_on_exit,
    create_store,
    defer_sigint,
    open_store,
    smooth_interpolate,
    store_summary,
)

SPEC = SweepSpec.from_dict(
    {
        "axes": {"xi1": [4.0, 8.0], "xi2": [0.0, 0.05, 0.1], "mu": [1.0, 2.0]},
        "solver": {"refine": 0.5},
    }
)


def _new(path, spec=SPEC):
    return create_store(
        path,
        spec_json=spec.canonical_json(),
        settings=spec.settings().to_dict(),
        points=spec.points(),
        smooth_mu=np.array([1.0, 2.0]),
        smooth_kind="exact",
        grid_axes=spec.grid_axes(),
        grid_index=spec.grid_index(),
        delta_max=spec.delta_max,
    )


def _record(index, n=20, status="done", kind="point", f=0.6):
    d = np.linspace(-3.0, 1.0, n)
    br = {
        "d": d,
        "delta": 0.3 * d,
        "force": -f * np.tanh(d),
        "contact_radius": np.sqrt(np.maximum(d, 0)),
        "contact_fraction": np.ones(n),
    }
    rec = {
        "index": index,
        "kind": kind,
        "run_id": "r1",
        "status": status,
        "converged": status == "done",
        "message": "" if status == "done" else "Newton did not converge",
        "traceback": "",
        "pull_off_force": f,
        "dissipated_energy": 0.1,
        "n_iterations": 7,
        "n_steps": 2 * n,
        "n_jumps": 1,
        "max_residual": 1e-9 if status == "done" else 0.3,
        "wall_time_s": 0.5,
        "model": "axisym",
        "warnings": ["w1"],
        "resolution": {"d_rho": 0.1},
        "worker": "h:1",
        "finished_at": "2026-01-01T00:00:00+00:00",
    }
    if status == "done":
        rec["curves"] = {"approach": br, "retraction": {k: v[::-1] for k, v in br.items()}}
    return rec


def test_layout_readable_by_zarr_and_xarray(tmp_path):
    path = tmp_path / "s.zarr"
    _new(path)
    root = zarr.open_group(str(path), mode="r")
    assert root.metadata.zarr_format == 3
    assert root.attrs["schema_version"] == SCHEMA_VERSION
    assert json.loads(root.attrs["spec"]) == SPEC.to_dict()
    assert root["status"].metadata.dimension_names == ("point",)
    # one array per branch, one chunk per point: a point's write never touches a neighbour's chunk
    assert root["approach"].metadata.dimension_names == ("point", "field", "step")
    assert root["approach"].chunks == (1, len(CURVE_FIELDS), CURVE_CHUNK)
    assert root["approach"].attrs["fields"] == list(CURVE_FIELDS)
    assert root["message"].dtype.kind in "TU" or str(root["message"].dtype).startswith("Str")
    n = SPEC.n_points
    assert np.all(root["status"][:] == PENDING) and root["xi1"].shape == (n,)
    ds = xr.open_zarr(str(path), consolidated=False)
    assert ds.sizes["point"] == n and set(ds["xi1"].dims) == {"point"}
    assert "smooth_pull_off_force" in ds and ds["smooth_mu"].dims == ("smooth",)
    with pytest.raises(FileExistsError):
        _new(path)


def test_write_read_back_done_and_failed(tmp_path):
    path = tmp_path / "s.zarr"
    _new(path)
    w = StoreWriter(path)
    w.write_points([_record(3, n=20, f=0.7), _record(5, status="failed", f=0.123)])
    w.write_smooth([_record(0, kind="smooth", f=0.55), _record(1, kind="smooth", f=0.52)])
    w.update_derived()
    ds = open_store(path, grid=False)
    assert ds["status"].values[3] == "done" and ds["status"].values[5] == "failed"
    assert ds["status_code"].values[0] == PENDING
    assert ds["pull_off_force"].values[3] == 0.7
    # a failed point never stores its (unconverged) number as valid, but keeps diagnostics
    assert np.isnan(ds["pull_off_force"].values[5])
    assert ds["n_iterations"].values[5] == 7 and ds["max_residual"].values[5] == 0.3
    assert ds["message"].values[5] == "Newton did not converge"
    assert not ds["converged"].values[5] and ds["converged"].values[3]
    assert ds["approach_n"].values[3] == 20 and ds["approach_n"].values[5] == 0
    f = ds["approach_force"].values[3]
    np.testing.assert_array_equal(f[:20], _record(3, f=0.7)["curves"]["approach"]["force"])
    assert np.all(np.isnan(f[20:])) and np.all(np.isnan(ds["approach_force"].values[5]))
    assert json.loads(ds["warnings"].values[3]) == ["w1"]
    assert json.loads(ds["resolution"].values[3]) == {"d_rho": 0.1}
    # point 3 is (xi1=4, xi2=0.05, mu=2): ratio against the mu=2 smooth reference
    assert ds["mu"].values[3] == 2.0
    np.testing.assert_allclose(ds["strengthening_ratio"].values[3], 0.7 / 0.52)
    assert np.isnan(ds["strengthening_ratio"].values[5])
    assert ds["attempts"].values[3] == 1
    # grid view: the same numbers on (xi1, xi2, mu)
    g = open_store(path)
    assert set(g["pull_off_force"].dims) == {"xi1", "xi2", "mu"}
    assert g["pull_off_force"].sel(xi1=4.0, xi2=0.05, mu=2.0).item() == 0.7
    assert g["status"].sel(xi1=4.0, xi2=0.05, mu=2.0).item() == "done"
    assert g["approach_force"].dims == ("xi1", "xi2", "mu", "step")
    s = store_summary(path)
    assert s["counts"] == {"pending": 10, "done": 1, "failed": 1}
    assert s["failed"][0]["message"] == "Newton did not converge"


def test_long_curves_grow_the_store(tmp_path):
    path = tmp_path / "s.zarr"
    _new(path)
    w = StoreWriter(path)
    w.write_points([_record(0, n=CURVE_CHUNK + 7)])
    assert w.curve_length == 2 * CURVE_CHUNK
    ds = open_store(path, grid=False)
    assert ds.sizes["step"] == 2 * CURVE_CHUNK and ds["retraction_n"].values[0] == CURVE_CHUNK + 7
    assert np.isfinite(ds["retraction_force"].values[0, CURVE_CHUNK + 6])


def test_append_points_and_smooth(tmp_path):
    path = tmp_path / "s.zarr"
    _new(path)
    w = StoreWriter(path)
    rows = w.append_points(np.array([[5.0, 0.07, 1.3]]))
    srows = w.append_smooth([1.3])
    assert list(rows) == [SPEC.n_points] and list(srows) == [2]
    w.write_points([_record(int(rows[0]), f=0.61)])
    w.write_smooth([_record(2, kind="smooth", f=0.54)])
    w.update_derived()
    ds = open_store(path)  # no longer a pure grid: point view by default
    assert "point" in ds.dims and ds.sizes["point"] == SPEC.n_points + 1
    assert ds["source"].values[-1] == 1 and ds["grid_index"].values[-1].tolist() == [-1, -1, -1]
    np.testing.assert_allclose(ds["strengthening_ratio"].values[-1], 0.61 / 0.54)
    with pytest.raises(ValueError, match="grid=True needs a pure grid store"):
        open_store(path, grid=True)


def test_smooth_interpolation():
    mu = np.geomspace(0.5, 4.0, 10)
    f = 0.5 + 0.1 * np.log(mu) ** 2  # smooth in log mu
    st = np.full(10, DONE)
    np.testing.assert_array_equal(smooth_interpolate(mu, f, st, mu), f)  # exact entries
    x = np.array([0.7, 1.0, 3.3])
    # the one rule (study.smooth_reference), linear in (ln mu, ln F): its error is at most
    # h^2 / 8 max|(ln F)''| = 2.7e-3 here (h = ln 8 / 9; the cubic spline it replaced: 1e-3)
    h = np.log(8.0) / 9
    np.testing.assert_allclose(
        smooth_interpolate(mu, f, st, x), 0.5 + 0.1 * np.log(x) ** 2, rtol=h**2 / 8 * 0.4
    )
    np.testing.assert_array_equal(
        smooth_interpolate(mu, f, st, x), smooth_reference.pull_off_force(mu, f, x, outside="nan")
    )
    assert np.all(np.isnan(smooth_interpolate(mu, f, st, [0.1, 5.0])))  # no extrapolation
    st[3] = FAILED
    # a failed entry is no node: its neighbours are bridged (geometric mean half-way in ln mu)
    np.testing.assert_allclose(smooth_interpolate(mu, f, st, mu[3]), np.sqrt(f[2] * f[4]))
    assert np.isnan(smooth_interpolate([1.0], [0.5], None, 1.5))
    # W_d: linear in (ln mu, W_d), so the zeros of a cycle without jumps stay zeros, never < 0
    wd = np.array([0.0, 0.0, 0.01, 0.03])
    w = smooth_interpolate([0.5, 1.0, 2.0, 4.0], wd, None, [0.7, 1.5, 3.0], "dissipated_energy")
    t = np.log(1.5) / np.log(2.0)  # 1.5 and 3.0 lie this far into their intervals in ln mu
    np.testing.assert_allclose(w, [0.0, 0.01 * t, 0.01 + 0.02 * t])
    assert w[0] == 0.0
    with pytest.raises(ValueError, match="quantity"):
        smooth_interpolate(mu, f, st, 1.0, "force")


def test_smooth_reference_from_store(tmp_path):
    # F_c,smooth at any mu from a store: its table through the reader, then the interpolation
    path = tmp_path / "s.zarr"
    _new(path)
    w = StoreWriter(path)
    w.write_smooth([_record(0, kind="smooth", f=0.55), _record(1, kind="smooth", f=0.52)])
    ds = open_store(path, grid=False)
    tab = (ds["smooth_mu"].values, ds["smooth_pull_off_force"].values)
    got = smooth_interpolate(*tab, ds["smooth_status_code"].values, [1.0, 2.0, 1.5])
    # two entries: linear in (ln mu, ln F) between them
    t = np.log(1.5) / np.log(2.0)
    expect = [0.55, 0.52, np.exp((1 - t) * np.log(0.55) + t * np.log(0.52))]
    np.testing.assert_allclose(got, expect, rtol=1e-12)


def test_defer_sigint_finishes_the_block():
    # Python's own handler first: a process started with SIGINT ignored (a background job of a
    # non-interactive shell, `cmd &`) inherits SIG_IGN, and the block would then see no signal
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        done = []
        with pytest.raises(KeyboardInterrupt), defer_sigint():
            os.kill(os.getpid(), signal.SIGINT)
            done.append(1)  # still runs: the interrupt waits for the block's end
        assert done == [1]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # given back
    finally:
        signal.signal(signal.SIGINT, before)


def test_defer_sigint_keeps_an_ignored_sigint_ignored_and_calls_a_callers_handler():
    # A sweep under nohup (SIGINT ignored) must not die of a Ctrl-C sent to its group because a
    # store write was in progress; a caller's own handler gets the signal after the block.
    before = signal.getsignal(signal.SIGINT)
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        done = []
        with defer_sigint():
            os.kill(os.getpid(), signal.SIGINT)
            done.append(1)
        assert done == [1]  # no KeyboardInterrupt: the signal stays ignored
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        got = []
        signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
        with defer_sigint():
            os.kill(os.getpid(), signal.SIGINT)
            assert got == []  # held back inside the block
        assert got == [signal.SIGINT]
    finally:
        signal.signal(signal.SIGINT, before)


def test_an_old_layout_is_refused_and_left_alone(tmp_path):
    # A schema-1 store (one array per curve field) is not resumed or misread: a clear message,
    # and nothing in it changes.
    path = tmp_path / "old.zarr"
    _new(path)
    zarr.open_group(str(path), mode="r+").attrs["schema_version"] = 1
    before = sorted(p.name for p in path.rglob("*"))
    with pytest.raises(ValueError, match=r"schema_version = 1.*rerun the sweep into a new store"):
        StoreWriter(path)
    with pytest.raises(ValueError, match="schema_version = 1"):
        open_store(path)
    assert sorted(p.name for p in path.rglob("*")) == before
    assert zarr.open_group(str(path), mode="r").attrs["schema_version"] == 1


def test_consolidated_metadata_when_the_writing_ends(tmp_path):
    path = tmp_path / "s.zarr"
    _new(path)
    with consolidated_on_exit(path):
        w = StoreWriter(path)
        w.write_points([_record(3, n=CURVE_CHUNK + 7, f=0.7)])  # the curves grow: a resize
        w.append_points(np.array([[5.0, 0.07, 1.3]]))  # so does point
    ds = plain_open(path)
    live = zarr.open_group(str(path), mode="r", use_consolidated=False)
    assert ds.sizes["point"] == SPEC.n_points + 1 == live["status"].shape[0]
    assert ds.sizes["step"] == 2 * CURVE_CHUNK and set(ds["xi1"].dims) == {"point"}
    assert ds.attrs["schema_version"] == SCHEMA_VERSION
    for name in ("status", "pull_off_force", "xi1", "mu"):
        np.testing.assert_array_equal(ds[name].values, live[name][:])
    np.testing.assert_array_equal(ds["approach"].values, live["approach"][:])
    # the next writer takes the copy away before it changes anything: plain xarray then reads
    # the arrays themselves (with xarray's warning) instead of shapes that are going stale
    StoreWriter(path).write_points([_record(0, f=0.6)])
    assert not is_consolidated(path)
    with pytest.warns(RuntimeWarning, match="consolidated metadata"):
        assert xr.open_zarr(str(path))["status"].values[0] == DONE
    assert open_store(path, grid=False)["status"].values[0] == "done"


def test_consolidated_metadata_when_the_writing_stops(tmp_path):
    path = tmp_path / "s.zarr"
    _new(path)
    # Ctrl-C (or any error) on its way out: the store is consolidated as it was left
    with pytest.raises(KeyboardInterrupt), consolidated_on_exit(path):
        StoreWriter(path).write_points([_record(2, f=0.65)])
        raise KeyboardInterrupt
    assert plain_open(path)["status"].values[2] == DONE
    # a lost lease writes nothing, not even the metadata, and the error that stopped it stands
    lost = SimpleNamespace(lost="taken over", check=lambda: None)
    StoreWriter(path).write_points([_record(4, f=0.6)])  # drops the copy
    with pytest.raises(RuntimeError, match="stop"), consolidated_on_exit(path, lost):
        raise RuntimeError("stop")
    assert not is_consolidated(path)
    # a store of another schema version is left as it is
    old = tmp_path / "old.zarr"
    _new(old)
    zarr.open_group(str(old), mode="r+").attrs["schema_version"] = 1
    before = (old / "zarr.json").read_text()
    with pytest.raises(ValueError, match="schema_version = 1"), consolidated_on_exit(old):
        StoreWriter(old)
    assert (old / "zarr.json").read_text() == before


def test_codes_are_stored_and_a_schema_2_store_opens_and_is_upgraded(tmp_path):
    from study.store import upgrade

    path = tmp_path / "s.zarr"
    _new(path)
    w = StoreWriter(path)
    w.write_points(
        [{**_record(1), "code": "ok"}, {**_record(2, status="failed"), "code": "timeout"}]
    )
    root = zarr.open_group(str(path), mode="r")
    assert root["code"][1] == "ok" and root["code"][2] == "timeout" and root["code"][0] == ""
    s = store_summary(path)
    assert [(f["index"], f["code"]) for f in s["failed"]] == [(2, "timeout")]
    # a schema-2 store: the same without the code arrays
    old = tmp_path / "old.zarr"
    _new(old)
    StoreWriter(old).write_points([_record(2, status="failed")])
    g = zarr.open_group(str(old), mode="r+")
    for name in ("code", "smooth_code"):
        del g[name]
    g.attrs["schema_version"] = 2
    ds = open_store(old, grid=False)  # opens, its codes unknown
    assert ds["code"].values.tolist() == [""] * SPEC.n_points
    assert store_summary(old)["failed"][0] == {**store_summary(old)["failed"][0], "code": ""}
    assert (
        zarr.open_group(str(old), mode="r").attrs["schema_version"] == 2
    )  # readers change nothing
    # its next writer adds the arrays and stamps schema 3; earlier rows keep "" and their message
    w = StoreWriter(old)
    w.write_points([{**_record(3, status="failed"), "code": "worker_lost"}])
    g = zarr.open_group(str(old), mode="r")
    assert g.attrs["schema_version"] == SCHEMA_VERSION == 3
    assert g["code"][2] == "" and g["code"][3] == "worker_lost"
    assert g["message"][2] == "Newton did not converge" and g["smooth_code"].shape == (2,)
    upgrade(zarr.open_group(str(old), mode="r+"))  # idempotent: arrays kept
    assert zarr.open_group(str(old), mode="r")["code"][3] == "worker_lost"
