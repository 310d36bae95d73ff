"""The notebooks run top to bottom (jupytext py:percent -> ipynb, executed with nbclient).

Each runs on small settings (``RIPPLE_SMALL=1``) with ``MPLBACKEND=Agg``; figures go to a
temporary ``RIPPLE_OUT``.  Measured on 2 shared cores: 01 ~10 s, 02 ~30-40 s (an 80-point Dask
sweep), 03 ~115 s; those above ~60 s are marked ``slow`` (CI runs the slow marker too).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")
nbclient = pytest.importorskip("nbclient")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
#: Per-cell limit: the slowest cell (03's bench) takes ~40-60 s on 2 cores; 600 s leaves room for a
#: loaded CI machine without letting a hung kernel stall the suite.
CELL_TIMEOUT_S = 600


def run_notebook(name: str, out: Path) -> dict:
    """Convert ``notebooks/<name>`` and execute it in a fresh python3 kernel; return the notebook."""
    nb = jupytext.read(NOTEBOOKS / name)
    env = {"RIPPLE_SMALL": "1", "MPLBACKEND": "Agg", "RIPPLE_OUT": str(out)}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # the kernel inherits this process's environment
    try:
        client = nbclient.NotebookClient(
            nb,
            timeout=CELL_TIMEOUT_S,
            kernel_name="python3",
            resources={"metadata": {"path": str(ROOT)}},
        )
        client.execute()
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return nb


def _pngs(out: Path) -> list[Path]:
    return sorted(p for p in out.glob("*.png") if p.stat().st_size > 5_000)


def test_01_seed_cases(tmp_path):
    run_notebook("01_seed_cases.py", tmp_path)
    assert {p.name for p in _pngs(tmp_path)} == {"seed_a.png", "seed_b.png", "seed_c.png"}


def test_02_phase_diagram(tmp_path):
    run_notebook("02_phase_diagram.py", tmp_path)
    names = {p.name for p in _pngs(tmp_path)}
    assert {"phase.png", "uncertainty.png"} <= names
    assert (tmp_path / "surrogate.json").exists()


@pytest.mark.slow
def test_03_speed_accuracy(tmp_path):
    run_notebook("03_speed_accuracy.py", tmp_path)
    names = {p.name for p in _pngs(tmp_path)}
    assert {"work_precision.png", "failure_analytic.png", "failure_refinement.png"} <= names
    assert (tmp_path / "work_precision.csv").exists()
