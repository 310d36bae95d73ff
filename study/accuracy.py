"""Speed against accuracy: the work-precision table and chart of every model the project has.

Units contract
--------------
Pull-off forces ``F_c`` are in units of ``3 pi R w`` (positive, the JKR smooth-sphere value is 1/2),
dissipated energies ``W_d`` (loop integral of ``F dDelta``) in units of ``3 pi w c_r^2``; scenes are
the dimensionless ``(xi1, xi2, mu)`` of :mod:`solver.params` with ``delta_max`` in ``c_r^2 / R``.
Errors are relative, ``|q - q_ref| / |q_ref|``, against the axisymmetric BEM at
``Settings(refine=REFERENCE_REFINE)``; wall times are seconds on one thread.

Models
------
``guduru``
    :func:`solver.reference.analytic_cycle`: the displacement-controlled cycle on Guduru's folded
    curve.  Zero-range (JKR) adhesion, full contact assumed: near-zero cost, but wrong where the
    contact is partial (:func:`solver.reference.guduru_validity`) and, for ``W_d``, wherever ``mu``
    is not large (the LJ hysteresis vanishes as ``mu -> 0``; the JKR one does not).
``axisym``
    :func:`solver.run.run_point` on a ladder of ``Settings(refine=r)`` (mesh spacing, displacement
    step and domain scaled together).
``axisym-dD``
    The same BEM with the automatic mesh (refine 1) and the displacement step ``d_d`` alone scaled
    (``d_d = f d_d,auto``): what the D step costs or buys on its own.
``fft2d``
    The 2D FFT BEM (``Settings(model="2d", grid_n=n)``) on a ladder of small grids, on the scenes
    with long ripples (:data:`FFT2D_SCENES`).
``surrogate``
    The GP surrogate (:mod:`study.surrogate`) queried at bench scenes it was not trained on.

A model that is missing (no surrogate file or store given) or not requested is skipped with an
explicit reason in :attr:`BenchResult.skipped`; it never gets made-up numbers.  The chart is
drawn by :func:`study.plots.work_precision.plot_work_precision`.

Timings pin BLAS/numba threads to one (:mod:`solver.threads`: the environment set before numpy is
imported where this module is the entry point, and :func:`solver.threads.single_thread` around
every timed call), because the solver's dense calls are small and a thread pool only adds noise.
"""

from __future__ import annotations

# Benchmark-like code: one thread for every math library, set before numpy is first imported
# where this module is the entry point (e.g. ``ripple bench``); single_thread() around every
# timed call covers the other case.
from solver.threads import pin_environment, single_thread

pin_environment()

import math  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from solver.params import Scene, seed_case  # noqa: E402
from solver.reference import analytic_cycle  # noqa: E402
from solver.result import Result  # noqa: E402
from solver.run import run_point  # noqa: E402
from solver.settings import Settings  # noqa: E402
from study.accuracy_table import (  # noqa: E402
    CSV_FIELDS,
    MODEL_LABELS,
    MODELS,
    REFERENCE_REFINE,
    BenchResult,
    Row,
    aggregate,
    format_table,
    read_csv,
    resolution_order,
    write_csv,
)

# (the bench's rows and their output live in study.accuracy_table; importable from here as before)
__all__ = [
    "AXISYM_LADDER",
    "CSV_FIELDS",
    "DSTEP_LADDER",
    "ERROR_FLOOR",
    "FFT2D_LADDER",
    "MODELS",
    "MODEL_LABELS",
    "REFERENCE_REFINE",
    "BenchResult",
    "Row",
    "aggregate",
    "bench_scenes",
    "format_table",
    "read_csv",
    "resolution_order",
    "run_bench",
    "write_csv",
]

#: Rungs of the axisymmetric BEM (``Settings(refine=r)``).
AXISYM_LADDER: tuple[float, ...] = (0.35, 0.5, 0.7, 1.0, 1.4)
AXISYM_LADDER_SMALL: tuple[float, ...] = (0.35, 0.5, 0.7, 1.0)
#: Rungs of the D-step ladder: ``d_d = f d_d,auto`` on the automatic mesh (f = 1 is the
#: ``refine = 1`` rung of the main ladder, so it is left out).
DSTEP_LADDER: tuple[float, ...] = (4.0, 2.0, 0.5)
DSTEP_LADDER_SMALL: tuple[float, ...] = (4.0, 2.0)
#: Rungs of the 2D FFT BEM: cells per side (``Settings(grid_n=n)``), small grids only: measured on
#: one thread, n = 32 takes ~8 s and n = 64 ~17-25 s per scene (smooth mu 1, A2).
FFT2D_LADDER: tuple[int, ...] = (32, 48, 64)
FFT2D_LADDER_SMALL: tuple[int, ...] = (24, 32)
#: Scenes the 2D BEM runs: long ripples only.  Short ones (A3, A4, W: xi1 >= 27) need a cell a
#: tenth of the wavelength, i.e. grids far beyond these rungs, and would only show aliasing.
FFT2D_SCENES: tuple[str, ...] = ("smooth-mu1", "A2", "S")
FFT2D_SCENES_SMALL: tuple[str, ...] = ("smooth-mu1", "A2")
#: Errors are floored here on the log axis (a rung that reproduces the reference to round-off).
ERROR_FLOOR = 1e-6
#: Timings of sub-millisecond models are the best of this many calls.
FAST_REPEATS = 5


def bench_scenes(small: bool = False) -> dict[str, Scene]:
    """The fixed scenes of the bench, by name.

    Full set: the smooth sphere at mu 1 and 2, the seed's A2 (full contact, strengthening), A3
    (non-monotonic gap, troughs jump in) and A4 (partial contact, weakening), a strengthening scene
    ``S`` (xi1 = 10, xi2 = 0.1, mu = 1.5: monotonic gap, Guduru valid) and a weakening one ``W``
    (xi1 = 30, xi2 = 0.3, mu = 1.2: (13) holds by a small margin, ``xi1 xi2^2 = 2.7 < 3.08``, so
    Guduru's flag says valid, yet the BEM's contact is partial and F_c = 0.45 is below the
    smooth sphere's, against Guduru's 1.75: where the validity flag is too permissive).  ``small``
    keeps four of them (one per regime: smooth, full-contact ripple, partial contact, and ``S``)
    so that the bench runs in about a minute on two cores.

    Examples
    --------
    >>> list(bench_scenes(small=True))
    ['smooth-mu1', 'A2', 'A4', 'S']
    """
    scenes = {
        "smooth-mu1": Scene(0.0, 0.0, 1.0, label="smooth-mu1"),
        "smooth-mu2": Scene(0.0, 0.0, 2.0, label="smooth-mu2"),
        "A2": seed_case("A2"),
        "A3": seed_case("A3"),
        "A4": seed_case("A4"),
        "S": Scene(10.0, 0.1, 1.5, label="S"),
        "W": Scene(30.0, 0.3, 1.2, label="W"),
    }
    if small:
        return {k: scenes[k] for k in ("smooth-mu1", "A2", "A4", "S")}
    return scenes


def _rel(value: float, ref: float) -> float:
    if not (math.isfinite(value) and math.isfinite(ref)) or ref == 0.0:
        return math.nan
    return abs(value - ref) / abs(ref)


def _row(model, rung, rung_value, name, scene, fc, wd, ref: Result, wall, **kw) -> Row:
    return Row(
        model=model,
        rung=rung,
        rung_value=float(rung_value),
        scene=name,
        xi1=scene.xi1,
        xi2=scene.xi2,
        mu=scene.mu,
        pull_off_force=float(fc),
        dissipated_energy=float(wd),
        ref_pull_off_force=ref.pull_off_force,
        ref_dissipated_energy=ref.dissipated_energy,
        err_pull_off_force=_rel(fc, ref.pull_off_force),
        err_dissipated_energy=_rel(wd, ref.dissipated_energy),
        wall_time_s=float(wall),
        **kw,
    )


def _best_time(fn: Callable[[], object], repeats: int = FAST_REPEATS):
    """Best of ``repeats`` calls (sub-millisecond calls are dominated by scheduler noise)."""
    best, cpu, out = math.inf, math.inf, None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        with single_thread():
            out = fn()
        best = min(best, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return out, best, cpu


def _warm_up() -> None:
    # The first solver call compiles numba kernels (~0.5 s); keep that out of every timing.
    run_point(Scene(0.0, 0.0, 1.0), Settings(refine=0.35))


def reference(scene: Scene, refine: float = REFERENCE_REFINE) -> Result:
    """The refined axisymmetric BEM run every error is measured against."""
    with single_thread():
        return run_point(scene, Settings(refine=refine))


# --- models -------------------------------------------------------------------------------------


def guduru_rows(scenes: dict[str, Scene], refs: dict[str, Result]) -> list[Row]:
    """Guduru's displacement-controlled cycle (zero-range adhesion; mu does not enter)."""
    rows = []
    for name, sc in scenes.items():
        cyc, wall, cpu = _best_time(lambda sc=sc: analytic_cycle(sc.xi1, sc.xi2, sc.delta_max))
        v = cyc.validity
        rows.append(
            _row(
                "guduru",
                "analytic",
                0.0,
                name,
                sc,
                cyc.pull_off_force,
                cyc.dissipated_energy,
                refs[name],
                wall,
                cpu_time_s=cpu,
                valid="valid" if v.valid else "NOT valid",
                note=v.reason,
            )
        )
    return rows


#: BEM rungs faster than this are rerun (up to BEM_REPEATS times, best time kept): on a shared
#: machine a single sub-second timing can be off by 2x (measured: refine 0.35 slower than 0.5).
BEM_REPEAT_BELOW_S = 0.5
BEM_REPEATS = 3


def _bem_row(model, rung, value, name, sc, settings, ref) -> Row:
    # CPU time next to wall time: on a shared machine the wall time also counts waiting.
    wall, cpu = math.inf, math.inf
    for _ in range(BEM_REPEATS):
        c0 = time.process_time()
        with single_thread():
            r = run_point(sc, settings)  # deterministic: every repeat gives the same numbers
        wall, cpu = min(wall, r.wall_time_s), min(cpu, time.process_time() - c0)
        if r.wall_time_s >= BEM_REPEAT_BELOW_S:
            break
    warn = r.warning_codes  # (solver.status codes)
    return _row(
        model,
        rung,
        value,
        name,
        sc,
        r.pull_off_force,
        r.dissipated_energy,
        ref,
        wall,
        cpu_time_s=cpu,
        status=r.status,
        n_nodes=int(r.resolution.get("n_nodes", 0)),
        note="; ".join(sorted(set(warn))),
    )


def axisym_rows(
    scenes: dict[str, Scene], refs: dict[str, Result], ladder: Sequence[float] = AXISYM_LADDER
) -> list[Row]:
    """The axisymmetric BEM at ``Settings(refine=r)`` for every rung ``r``."""
    return [
        _bem_row("axisym", f"refine={r:g}", r, name, sc, Settings(refine=r), refs[name])
        for r in ladder
        for name, sc in scenes.items()
    ]


def dstep_rows(
    scenes: dict[str, Scene], refs: dict[str, Result], ladder: Sequence[float] = DSTEP_LADDER
) -> list[Row]:
    """The axisymmetric BEM on the automatic mesh with ``d_d = f d_d,auto`` for every rung."""
    rows = []
    for f in ladder:
        for name, sc in scenes.items():
            d_d = f * Settings().resolve(sc).d_d
            rows.append(
                _bem_row("axisym-dD", f"dD={f:g}x auto", f, name, sc, Settings(d_d=d_d), refs[name])
            )
    return rows


def fft2d_rows(
    scenes: dict[str, Scene], refs: dict[str, Result], ladder: Sequence[int] = FFT2D_LADDER
) -> list[Row]:
    """The 2D FFT BEM (``Settings(model="2d", grid_n=n)``) on grids of ``n`` cells per side."""
    return [
        _bem_row("fft2d", f"grid_n={n}", n, name, sc, Settings(model="2d", grid_n=n), refs[name])
        for n in ladder
        for name, sc in scenes.items()
    ]


def surrogate_rows(
    model, scenes: dict[str, Scene], refs: dict[str, Result], notes: list[str] | None = None
) -> list[Row]:
    """The surrogate at the bench scenes it was not trained on (training points are skipped).

    ``model`` is a :class:`study.surrogate.Surrogate`.  A scene is "trained on" when a training
    input lies within 1e-6 of it in the model's unit cube; the row's ``valid`` column says
    ``extrapolated`` where the scene lies outside the training box.
    """
    rows = []
    X = np.asarray(model.X_raw)
    U = np.asarray(model.X_train)
    for name, sc in scenes.items():
        try:
            u = model.to_unit(np.array([[sc.xi1, sc.xi2, sc.mu]]))
        except ValueError as exc:
            # e.g. xi1 = 0 (smooth sphere) on a log10 xi1 axis: the model cannot be asked.
            if notes is not None:
                notes.append(f"surrogate: {name} not queried: {exc}")
            continue
        if np.min(np.linalg.norm(U - u, axis=1)) < 1e-6:
            if notes is not None:
                notes.append(f"surrogate: {name} is a training point, not queried")
            continue
        try:
            p, wall, cpu = _best_time(lambda sc=sc: model.predict(sc.xi1, sc.xi2, sc.mu))
        except ValueError as exc:
            if notes is not None:
                notes.append(f"surrogate: {name} not queried: {exc}")
            continue
        extrap = bool(np.any(p.extrapolated))
        rows.append(
            _row(
                "surrogate",
                f"n_train={len(X)}",
                len(X),
                name,
                sc,
                float(p.pull_off_force),
                float(p.dissipated_energy),
                refs[name],
                wall,
                cpu_time_s=cpu,
                valid="extrapolated" if extrap else "inside training box",
                note=f"F_c std {float(p.pull_off_force_std):.3g}",
            )
        )
    return rows


def load_surrogate(model_path: str | Path | None = None, store_path: str | Path | None = None):
    """The surrogate from a JSON file, or fitted to a store; ``(model, None)`` or ``(None, why)``."""
    if model_path is None and store_path is None:
        return None, "no surrogate given (pass --surrogate MODEL.json or --store STORE)"
    try:
        from study import surrogate as sg
    except ModuleNotFoundError as exc:
        return None, f"study.surrogate not importable: {exc}"
    if model_path is not None:
        return sg.load(model_path), None
    return sg.fit_store(store_path, cv_folds=0), None


# --- the bench ----------------------------------------------------------------------------------


def run_bench(
    small: bool = False,
    *,
    model_path: str | Path | None = None,
    store_path: str | Path | None = None,
    surrogate=None,
    scenes: dict[str, Scene] | None = None,
    reference_refine: float = REFERENCE_REFINE,
    models: Sequence[str] = MODELS,
    log: Callable[[str], None] | None = None,
) -> BenchResult:
    """Run every available model on the bench scenes and measure error and wall time.

    Parameters
    ----------
    small : bool
        The cheap subset (:func:`bench_scenes` ``small``, shorter ladders, the 2D BEM at 24 and 32
        cells on two scenes): about a minute on two cores.
    model_path, store_path : path, optional
        Surrogate JSON file, or a sweep store to fit one to (``cv_folds=0``).
    surrogate : Surrogate, optional
        An already fitted surrogate (takes precedence over the paths).
    scenes : dict, optional
        Override the scenes (name -> Scene).
    reference_refine : float
        ``refine`` of the reference runs (>= 2 for a meaningful reference).
    models : sequence of str
        Which of :data:`MODELS` to run (the others are listed in ``skipped`` as not requested).
    log : callable, optional
        Progress lines (e.g. ``print``).

    Returns
    -------
    BenchResult
    """
    say = log or (lambda _msg: None)
    t_all = time.perf_counter()
    scenes = scenes if scenes is not None else bench_scenes(small)
    _warm_up()
    refs = {}
    for name, sc in scenes.items():
        refs[name] = reference(sc, reference_refine)
        r = refs[name]
        say(
            f"reference {name}: F_c = {r.pull_off_force:.5f}, W_d = {r.dissipated_energy:.5f} "
            f"({r.wall_time_s:.2f} s, refine {reference_refine:g}, {r.status})"
        )
    unknown = sorted(set(models) - set(MODELS))
    if unknown:
        raise ValueError(f"models {unknown} unknown; known: {', '.join(MODELS)}")
    rows: list[Row] = []
    notes: list[str] = []
    skipped: dict[str, str] = {m: "not requested" for m in MODELS if m not in models}
    if "guduru" in models:
        rows += guduru_rows(scenes, refs)
        say("guduru: done")
    if "axisym" in models:
        rows += axisym_rows(scenes, refs, AXISYM_LADDER_SMALL if small else AXISYM_LADDER)
        say("axisym refine ladder: done")
    if "axisym-dD" in models:
        rows += dstep_rows(scenes, refs, DSTEP_LADDER_SMALL if small else DSTEP_LADDER)
        say("axisym D-step ladder: done")
    if "fft2d" in models:
        keep = FFT2D_SCENES_SMALL if small else FFT2D_SCENES
        sub = {k: v for k, v in scenes.items() if k in keep} or dict(list(scenes.items())[:1])
        rows += fft2d_rows(sub, refs, FFT2D_LADDER_SMALL if small else FFT2D_LADDER)
        say("fft2d grid ladder: done")
    if "surrogate" in models:
        model, why = (
            (surrogate, None) if surrogate is not None else load_surrogate(model_path, store_path)
        )
        if model is None:
            skipped["surrogate"] = why
        else:
            srows = surrogate_rows(model, scenes, refs, notes)
            if srows:
                rows += srows
            else:
                skipped["surrogate"] = "every bench scene is a training point of the surrogate"
    for m, why in skipped.items():
        say(f"{m}: SKIPPED: {why}")
    for n in notes:
        say(n)
    return BenchResult(rows, refs, skipped, time.perf_counter() - t_all, notes, reference_refine)
