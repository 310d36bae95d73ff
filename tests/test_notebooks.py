"""The notebooks run top to bottom both ways: in a Jupyter kernel (jupytext py:percent -> ipynb,
executed with nbclient) and as plain scripts (``python notebooks/NN_*.py``).

Each runs on small settings (``RIPPLE_SMALL=1``) with ``MPLBACKEND=Agg``; figures go to a
temporary ``RIPPLE_OUT``.  Measured on 2 shared cores, in a kernel: 01 ~10 s, 02 ~30-40 s (an
80-point Dask sweep), 03 ~115 s; as scripts: 01 ~5 s, 02 ~18 s, 03 ~115 s.  Those above ~60 s are
marked ``slow`` (CI runs the slow marker too), and for the default suite's time (issue 31) so are
01's runs: the default suite tests the notebooks' pieces (the seed cases, the figures).  The
kernel tests need the ``notebooks`` extra (skipped without jupytext/nbclient); the script tests
need only IPython.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
#: Per-cell limit: the slowest cell (03's bench) takes ~40-60 s on 2 cores; 600 s leaves room for a
#: loaded CI machine without letting a hung kernel stall the suite.
CELL_TIMEOUT_S = 600


def run_notebook(name: str, out: Path) -> dict:
    """Convert ``notebooks/<name>`` and execute it in a fresh python3 kernel; return the notebook."""
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")
    nb = jupytext.read(NOTEBOOKS / name)
    env = _small_env(out)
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


def _small_env(out: Path) -> dict[str, str]:
    return {"RIPPLE_SMALL": "1", "MPLBACKEND": "Agg", "RIPPLE_OUT": str(out)}


def run_script(name: str, out: Path) -> subprocess.CompletedProcess:
    """Run ``python notebooks/<name>`` from the repository root, as docs/studies.md says; fail on rc."""
    pytest.importorskip("IPython")
    proc = subprocess.run(
        [sys.executable, str(NOTEBOOKS / name)],
        cwd=ROOT,
        env={**os.environ, **_small_env(out)},
        capture_output=True,
        text=True,
        timeout=CELL_TIMEOUT_S,
    )
    assert proc.returncode == 0, (
        f"{name} as a script: exit {proc.returncode}\n{proc.stderr[-3000:]}"
    )
    return proc


#: notebook -> the figures (and files) it must write, in either mode
EXPECTED = {
    "01_seed_cases.py": {"seed_a.png", "seed_b.png", "seed_c.png"},
    "02_phase_diagram.py": {
        "phase.png",
        "uncertainty.png",
        "surrogate.json",
        "pull_off_vs_delta_max.png",
    },
    "03_speed_accuracy.py": {
        "work_precision.png",
        "failure_analytic.png",
        "failure_refinement.png",
        "work_precision.csv",
    },
}


def _written(out: Path) -> set[str]:
    """The figures of a real size and the non-figure files under ``out``."""
    return {p.name for p in _pngs(out)} | {p.name for p in out.iterdir() if p.suffix != ".png"}


@pytest.mark.parametrize(
    "name",
    [
        # slow (issue 31, the default suite's time: 7 s on 2 cores)
        pytest.param("01_seed_cases.py", marks=pytest.mark.slow),
        # 02 sweeps on a local Dask cluster: as a script this used to fail ("Nanny failed to start");
        # slow (issue 31: 105 s of the default suite's ~12 min on a loaded 2-core box)
        pytest.param("02_phase_diagram.py", marks=pytest.mark.slow),
        pytest.param("03_speed_accuracy.py", marks=pytest.mark.slow),
    ],
)
def test_runs_as_a_script(name, tmp_path):
    proc = run_script(name, tmp_path)
    assert EXPECTED[name] <= _written(tmp_path)
    # a script shows a figure as its path, not as IPython's repr of a display object
    assert "<IPython.core.display" not in proc.stdout
    if name == "02_phase_diagram.py":
        # the store's table is its head and its length, not one printed line per point (252 for
        # the demo's store)
        assert "rows, the first 8 shown)" in proc.stdout
        assert len(proc.stdout.splitlines()) < 150, len(proc.stdout.splitlines())


def _pngs(out: Path) -> list[Path]:
    return sorted(p for p in out.glob("*.png") if p.stat().st_size > 5_000)


# slow (issue 31, the default suite's time on 2 cores: 7 s); CI runs every notebook under -m slow,
# the default suite their pieces (the seed cases, the figures' tests)
@pytest.mark.slow
def test_01_seed_cases(tmp_path):
    run_notebook("01_seed_cases.py", tmp_path)
    assert {p.name for p in _pngs(tmp_path)} == {"seed_a.png", "seed_b.png", "seed_c.png"}


# slow (issue 31: 89 s on a loaded 2-core box)
@pytest.mark.slow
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
