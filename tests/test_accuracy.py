"""The speed-accuracy bench (study.accuracy, ``ripple bench accuracy``).

Units: F_c in 3 pi R w, W_d in 3 pi w c_r^2, errors relative to the axisym BEM at refine 2.
Each tolerance says why it is what it is; measured values (2 cores, one thread per run) are quoted.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from solver.params import Scene, seed_case
from solver.run import run_point
from solver.settings import Settings
from study import accuracy as acc
from study.cli import main


@pytest.fixture(scope="module")
def quick_bench():
    """A two-scene bench (A2 and the smooth sphere at mu 1): seconds, no 2D BEM, no surrogate."""
    scenes = {"A2": seed_case("A2"), "smooth-mu1": Scene(0.0, 0.0, 1.0, label="smooth-mu1")}
    # The 2D BEM costs ~5-10 s per rung; the quick bench leaves it to the slow test below.
    models = ("guduru", "axisym", "axisym-dD", "surrogate")
    return acc.run_bench(small=True, scenes=scenes, models=models)


@pytest.fixture(scope="module")
def small_bench(tmp_path_factory):
    """``ripple bench accuracy --small``, run once through the CLI (~50 s on 2 cores)."""
    out = tmp_path_factory.mktemp("bench")
    rc = main(["bench", "accuracy", "--small", "--out", str(out), "--quiet"])
    assert rc == 0
    return out


def test_guduru_error_small_for_a2(quick_bench):
    # A2 satisfies (12): full contact, and Guduru's zero-range F_c differs from the LJ BEM at
    # mu = 1 only by the finite interaction range (measured 3.4%); 5% is the bound.
    (row,) = [r for r in quick_bench.rows if r.model == "guduru" and r.scene == "A2"]
    assert row.valid == "valid"
    assert row.err_pull_off_force < 0.05


def test_rows_unique_and_complete(quick_bench):
    # One row per (model, rung, scene): 1 analytic + 4 refine rungs + 2 D-step rungs per scene.
    keys = [(r.model, r.rung, r.scene) for r in quick_bench.rows]
    assert len(keys) == len(set(keys))
    n_rungs = 1 + len(acc.AXISYM_LADDER_SMALL) + len(acc.DSTEP_LADDER_SMALL)
    assert len(keys) == 2 * n_rungs


def test_missing_models_are_skipped_with_a_reason(quick_bench):
    # Never a made-up number: a model that cannot run has no rows and says why.
    assert set(quick_bench.skipped) == {"fft2d", "surrogate"}
    for model, why in quick_bench.skipped.items():
        assert why
        assert not [r for r in quick_bench.rows if r.model == model]


def test_reference_is_refined_and_converged(quick_bench):
    for name, ref in quick_bench.references.items():
        assert ref.converged, name
        assert ref.resolution["reasons"]["d_rho"].endswith(f"refine {acc.REFERENCE_REFINE:g}")


def test_surrogate_rows_skip_training_points_and_flag_extrapolation(quick_bench):
    """A surrogate fitted to 8 coarse BEM runs, queried at the bench scenes."""
    from study.surrogate import fit_arrays

    s = Settings(refine=0.5)
    X = np.array([[x1, x2, mu] for x1 in (2.0, 6.0) for x2 in (0.0, 0.2) for mu in (1.0, 1.5)])
    runs = [run_point(Scene(*x), s) for x in X]
    smooth = {"mu": [1.0, 1.5], "pull_off_force": [runs[0].pull_off_force, runs[1].pull_off_force]}
    model = fit_arrays(
        X,
        [r.pull_off_force for r in runs],
        [r.dissipated_energy for r in runs],
        smooth,
        n_restarts=0,
        cv_folds=0,
    )
    scenes = {"A2": seed_case("A2"), "train": Scene(2.0, 0.2, 1.0)}
    rows = acc.surrogate_rows(model, scenes, quick_bench.references | {"train": runs[0]})
    # The training point is not a held-out scene, so it has no row.
    assert [r.scene for r in rows] == ["A2"]
    # A2's xi2 = -0.218 lies below the training box [0, 0.2]: flagged, not silently trusted.
    assert rows[0].valid == "extrapolated"
    assert math.isfinite(rows[0].err_pull_off_force)


def test_csv_round_trip(quick_bench, tmp_path):
    path = acc.write_csv(quick_bench.rows, tmp_path / "t.csv")
    back = acc.read_csv(path)
    assert len(back) == len(quick_bench.rows)
    assert back[0]["model"] == quick_bench.rows[0].model
    # 8 significant digits are written: the round trip is exact to that.
    assert back[0]["err_pull_off_force"] == pytest.approx(
        quick_bench.rows[0].err_pull_off_force, rel=1e-7
    )


def test_bench_unknown_model_file_is_a_clean_error(tmp_path, capsys):
    rc = main(["bench", "accuracy", "--small", "--out", str(tmp_path), "--surrogate", "nope.json"])
    assert rc == 2
    assert "nope.json" in capsys.readouterr().err


@pytest.mark.slow
def test_small_bench_outputs(small_bench):
    rows = acc.read_csv(small_bench / "work_precision.csv")
    png = small_bench / "work_precision.png"
    assert png.exists() and 10_000 < png.stat().st_size < 400_000
    keys = [(r["model"], r["rung"], r["scene"]) for r in rows]
    assert len(keys) == len(set(keys))
    scenes = set(acc.bench_scenes(small=True))
    n_axisym = len(acc.AXISYM_LADDER_SMALL) + len(acc.DSTEP_LADDER_SMALL) + 1
    n_fft = len(acc.FFT2D_LADDER_SMALL) * len(acc.FFT2D_SCENES_SMALL)  # the 2D BEM is always there
    assert len(rows) == len(scenes) * n_axisym + n_fft
    assert {r["scene"] for r in rows} == scenes


@pytest.mark.slow
def test_small_bench_physics(small_bench):
    rows = acc.read_csv(small_bench / "work_precision.csv")

    def err(model, scene, rung=None):
        sel = [r for r in rows if r["model"] == model and r["scene"] == scene]
        sel = [r for r in sel if rung is None or r["rung"] == rung]
        (r,) = sel
        return r["err_pull_off_force"]

    # A4 fails both (12) and (13): ring contact, the BEM's F_c is 0.317 against Guduru's 1.44
    # (measured error 354%); 100% is the bound and far from the measurement.
    assert err("guduru", "A4") > 1.0
    assert err("guduru", "A2") < 0.05  # as in the quick test
    # The ladder converges: every scene's finest rung (refine 1) beats its coarsest (0.35), by
    # at least 3x (measured 10-100x), and is within 0.2% of the reference (the convergence
    # study's claim for the automatic settings; measured <= 0.08%).
    for sc in acc.bench_scenes(small=True):
        fine, coarse = err("axisym", sc, "refine=1"), err("axisym", sc, "refine=0.35")
        assert fine < coarse / 3.0, sc
        assert fine < 2e-3, sc
    # Worst case over the scenes is monotone along the ladder up to a factor 1.5: lattice
    # trapping makes one rung's error jump by about an element's worth (measured monotone).
    worst = [
        max(r["err_pull_off_force"] for r in rows if r["model"] == "axisym" and r["rung"] == rung)
        for rung in (f"refine={x:g}" for x in acc.AXISYM_LADDER_SMALL)
    ]
    assert all(b <= 1.5 * a for a, b in itertools.pairwise(worst)), worst
    # Every row records its cost (the chart's x axis); how large it is depends on the machine and
    # its load, so no wall-clock bound is asserted here (benchmarks/ measures speed).
    for r in rows:
        assert math.isfinite(r["wall_time_s"]) and r["wall_time_s"] > 0.0, (r["model"], r["scene"])


def test_the_table_footer_names_the_references_refine():
    # the footer said refine 2 whatever the bench's references were run at
    from study.accuracy_table import BenchResult, Row, format_table

    row = Row("fft2d", "n=32", 32, "A2", 4.0, 0.2, 1.0, 0.6, 0.1, 0.6, 0.1, 0.0, 0.0, 8.0)
    for refine in (2.0, 3.0):
        footer = format_table(BenchResult([row], {}, reference_refine=refine)).splitlines()[-1]
        assert f"axisym BEM at refine {refine:g};" in footer
