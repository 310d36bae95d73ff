"""What the ``ripple`` command line imports: ``--help`` no numpy, a query numpy only (no
scikit-learn, scipy or numba), each command only its own module; the help table of
:data:`study.cli.COMMANDS` is each module's ``HELP``."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys

import pytest

from study.cli import COMMANDS

HEAVY = ("numpy", "scipy", "sklearn", "numba", "zarr", "xarray", "dask", "matplotlib")


def _imported(code: str) -> list[str]:
    probe = (
        f"import sys\n{code}\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n"
        "print(sorted(m for m in sys.modules if m.startswith('study.commands.')))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    heavy, commands = out.stdout.strip().splitlines()[-2:]
    return json.loads(heavy.replace("'", '"')), json.loads(commands.replace("'", '"'))


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_help_table_is_the_modules_help(name):
    module, text = COMMANDS[name]
    assert importlib.import_module(f"study.commands.{module}").HELP == text


def test_help_imports_no_command_and_no_numpy():
    heavy, commands = _imported(
        "from study.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass"
    )
    assert heavy == [] and commands == []


def test_query_imports_numpy_only(toy_model_file):
    heavy, commands = _imported(
        "from study.cli import main\n"
        f"main(['query', '--surrogate', {str(toy_model_file)!r}, '--xi1', '10', '--xi2', '0.1', "
        "'--mu', '1.5', '--json'])"
    )
    assert heavy == ["numpy"] and commands == ["study.commands._surrogate", "study.commands.query"]


def test_query_si_imports_numpy_only(toy_model_file):
    heavy, _ = _imported(
        "from study.cli import main\n"
        f"main(['query', '--surrogate', {str(toy_model_file)!r}, '--si', '--radius', '1e-6', "
        "'--modulus', '3e9', '--work-of-adhesion', '0.05', '--eps', '4e-10', '--amplitude', "
        "'1e-10', '--wavelength', '3.1e-8', '--json'])"
    )
    assert heavy == ["numpy"]


#: What parsing a command (its --help) may import: numpy for the scene commands, nothing heavy
#: for the rest (each command imports its libraries when it runs).
_PARSE_IMPORTS = {"params": ["numpy"], "analytic": ["numpy"], "case": ["numpy"], "run": ["numpy"]}


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_a_commands_help_imports_only_what_parsing_needs(name):
    heavy, commands = _imported(
        f"from study.cli import main\ntry:\n    main([{name!r}, '--help'])\nexcept SystemExit:\n"
        "    pass"
    )
    assert heavy == _PARSE_IMPORTS.get(name, [])
    assert f"study.commands.{COMMANDS[name][0]}" in commands
    # its own module, the shared helpers (study.commands._*), and analytic shares params' scene
    own = {f"study.commands.{COMMANDS[name][0]}"} | (
        {"study.commands.params"} if name == "analytic" else set()
    )
    assert all(c.startswith("study.commands._") or c in own for c in commands), commands
