"""The speed-accuracy bench's records and their output: rows, CSV, the aggregated table.

Units contract: as :mod:`study.accuracy` (``F_c`` in ``3 pi R w``, ``W_d`` in ``3 pi w c_r^2``,
errors relative to the axisymmetric BEM at ``refine = REFERENCE_REFINE``, wall times in seconds on
one thread).  Imports no solver module: reading a CSV or printing a table runs nothing.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from solver.result import Result

#: The reference: the axisymmetric BEM refined 2x in every automatic choice.  The convergence
#: study (benchmarks/convergence.py) puts refine 1 within 0.2% (F_c) / 1% (W_d) of it, so errors
#: down to ~1e-3 are meaningful; below that the chart shows the reference's own noise.
REFERENCE_REFINE = 2.0

MODELS = ("guduru", "axisym", "axisym-dD", "fft2d", "surrogate")
MODEL_LABELS = {
    "guduru": "Guduru analytic (JKR limit, full contact)",
    "axisym": "axisym BEM, refine ladder",
    "axisym-dD": "axisym BEM, D-step ladder",
    "fft2d": "2D FFT BEM, grid ladder",
    "surrogate": "GP surrogate (held-out scenes)",
}


@dataclass
class Row:
    """One (model, rung, scene) of the bench; see the module docstring for units.

    Examples
    --------
    >>> Row("axisym", "refine 1", 1.0, "S", 10.0, 0.1, 1.5, 0.9, 0.2, 0.9, 0.2, 0.0, 0.0, 0.5).to_dict()["status"]
    'ok'
    """

    model: str
    rung: str
    rung_value: float
    scene: str
    xi1: float
    xi2: float
    mu: float
    pull_off_force: float
    dissipated_energy: float
    ref_pull_off_force: float
    ref_dissipated_energy: float
    err_pull_off_force: float
    err_dissipated_energy: float
    wall_time_s: float
    cpu_time_s: float = math.nan
    status: str = "ok"
    n_nodes: int = 0
    valid: str = ""
    note: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class BenchResult:
    """Rows of the bench, the reference runs, and the models skipped (model -> reason).

    Examples
    --------
    >>> BenchResult([Row("fft2d", "n=32", 32, "A2", 4.0, 0.2, 1.0, 0.6, 0.1, 0.6, 0.1, 0.0, 0.0, 8.0)], {}).models()
    ['fft2d']
    """

    rows: list[Row]
    references: dict[str, Result]
    skipped: dict[str, str] = field(default_factory=dict)
    wall_time_s: float = math.nan
    #: Scenes a model could not be asked about, and why (e.g. the smooth sphere, xi1 = 0, on a
    #: surrogate with log10 xi1).
    notes: list[str] = field(default_factory=list)
    #: The reference runs' refine (the footer of :func:`format_table` names it).
    reference_refine: float = REFERENCE_REFINE

    def models(self) -> list[str]:
        return [m for m in MODELS if any(r.model == m for r in self.rows)]


CSV_FIELDS = [f.name for f in fields(Row)]


def write_csv(rows: Sequence[Row], path: str | Path) -> Path:
    """One line per (model, rung, scene); NaN written as empty.

    Examples
    --------
    Written and read back (NaN as an empty cell):

    >>> import tempfile
    >>> rows = [Row("guduru", "analytic", 0.0, "A2", 10.0, 0.1, 1.0, 0.52, math.nan, 0.5, 0.1, 0.04, math.nan, 1e-4)]
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     back = read_csv(write_csv(rows, Path(tmp) / "bench.csv"))
    >>> back[0]["pull_off_force"], math.isnan(back[0]["dissipated_energy"])
    (0.52, True)
    """
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        w.writeheader()
        for r in rows:
            d = r.to_dict()
            for k, v in d.items():
                if isinstance(v, float):
                    d[k] = "" if not math.isfinite(v) else f"{v:.8g}"
            w.writerow(d)
    return path


def read_csv(path: str | Path) -> list[dict]:
    """Rows of :func:`write_csv` as dicts (numbers as floats, empty as NaN).

    Examples
    --------
    >>> read_csv("no-such-bench.csv")
    Traceback (most recent call last):
    FileNotFoundError: [Errno 2] No such file or directory: 'no-such-bench.csv'
    """
    out = []
    num = {f.name for f in fields(Row) if f.type in ("float", "int")}
    with Path(path).open(newline="", encoding="utf-8") as fh:
        for d in csv.DictReader(fh):
            out.append({k: (float(v) if v else math.nan) if k in num else v for k, v in d.items()})
    return out


def resolution_order(model: str, rung_value: float) -> float:
    """Sort key of a rung from coarse to fine (the D-step ladder's factor scales the step up).

    Examples
    --------
    The D-step ladder's factor scales the step up (coarser), the others refine:

    >>> sorted([4.0, 0.5, 2.0], key=lambda v: resolution_order("axisym-dD", v))
    [4.0, 2.0, 0.5]
    """
    return 1.0 / rung_value if model == "axisym-dD" else rung_value


def aggregate(rows: Sequence[Row]) -> list[dict]:
    """Per (model, rung): mean wall time per scene, and the median and worst relative errors.

    Examples
    --------
    >>> row = Row("guduru", "analytic", 0.0, "A2", 10.0, 0.1, 1.0, 0.52, 0.1, 0.5, 0.1, 0.04, 0.0, 1e-4)
    >>> [(d["model"], round(d["err_pull_off_force_median"], 3)) for d in aggregate([row])]
    [('guduru', 0.04)]
    """
    out = []
    keys = list(dict.fromkeys((r.model, r.rung) for r in rows))
    for model, rung in keys:
        sel = [r for r in rows if r.model == model and r.rung == rung]
        d = {"model": model, "rung": rung, "rung_value": sel[0].rung_value, "n": len(sel)}
        d["wall_time_s"] = float(np.mean([r.wall_time_s for r in sel]))
        for q in ("err_pull_off_force", "err_dissipated_energy"):
            v = np.array([getattr(r, q) for r in sel], dtype=float)
            v = v[np.isfinite(v)]
            d[q + "_median"] = float(np.median(v)) if v.size else math.nan
            d[q + "_max"] = float(np.max(v)) if v.size else math.nan
        out.append(d)
    return out


def format_table(bench: BenchResult) -> str:
    """The aggregated table (one line per model and rung) plus the skipped models.

    Examples
    --------
    >>> bench = BenchResult([Row("guduru", "analytic", 0.0, "A2", 10.0, 0.1, 1.0, 0.52, 0.1, 0.5, 0.1, 0.04, 0.0, 1e-4)], {}, {"fft2d": "not requested"})
    >>> format_table(bench).splitlines()[-2]
    'fft2d: skipped: not requested'
    """
    lines = [
        f"{'model':<10} {'rung':<14} {'scenes':>6} {'s/scene':>9} {'F_c err med':>11} "
        f"{'F_c err max':>11} {'W_d err med':>11} {'W_d err max':>11}"
    ]
    for d in aggregate(bench.rows):
        lines.append(
            f"{d['model']:<10} {d['rung']:<14} {d['n']:>6d} {d['wall_time_s']:>9.3g} "
            f"{d['err_pull_off_force_median']:>11.3g} {d['err_pull_off_force_max']:>11.3g} "
            f"{d['err_dissipated_energy_median']:>11.3g} {d['err_dissipated_energy_max']:>11.3g}"
        )
    for m, why in bench.skipped.items():
        lines.append(f"{m}: skipped: {why}")
    lines += bench.notes
    lines.append(
        f"(errors relative to the axisym BEM at refine {bench.reference_refine:g}; F_c in 3 pi R w, "
        "W_d in 3 pi w c_r^2; one thread)"
    )
    return "\n".join(lines)
