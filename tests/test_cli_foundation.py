"""``ripple params`` and ``ripple analytic`` through :func:`study.cli.main`, plus one real call of
the installed console script. Expected numbers are closed forms (JKR, the seed's definitions) or
minima checked by quadrature in tests/test_analytic.py."""

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from solver.params import RANGES, seed_case
from solver.reference import analytic_cycle, guduru_pull_off_load_control
from study.cli import main


def _run(argv, capsys):
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def _one_line_error(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one clear line, no traceback
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])


# --- ripple params --------------------------------------------------------------------------------


def test_params_case_json(capsys):
    rc, out, err = _run(["params", "--case", "A2", "--json"], capsys)
    assert rc == 0 and err == ""
    d = json.loads(out)
    # The seed's definitions at its A2 (a1 = -0.005, a2 = 0.2, a3 = 0.005, mu = 1):
    # xi1 = pi (9 a3 / a2^2)^(1/3), xi2 = pi a1 (a2 / (3 a3^2))^(1/3), and K = xi1 / (c_r in
    # sqrt(R eps)) with c_r = (9 pi / 4)^(1/3) mu^(1/2): 3.26739, -0.21783, 1.70251 (algebra: 1e-12)
    a1, a2, a3 = -0.005, 0.2, 0.005
    xi1 = math.pi * (9 * a3 / a2**2) ** (1 / 3)
    assert d["xi1"] == pytest.approx(xi1, rel=1e-12)
    assert d["xi2"] == pytest.approx(math.pi * a1 * (a2 / (3 * a3**2)) ** (1 / 3), rel=1e-12)
    assert d["k"] == pytest.approx(xi1 / (9 * math.pi / 4) ** (1 / 3), rel=1e-12)
    assert d["a_hat"] == pytest.approx(-0.34050, abs=5e-6)
    assert d["a"] == {"a1": -0.005, "a2": 0.2, "a3": 0.005, "eps_over_r": d["a"]["eps_over_r"]}
    assert d["a"]["eps_over_r"] == pytest.approx(2.94e-3, abs=5e-6)  # printed to 3 digits
    assert d["monotonicity"]["holds"] is True and d["jump_to_contact"]["holds"] is True
    assert d["guduru_valid"] is True


def test_params_a_route_equals_case(capsys):
    _, out_case, _ = _run(["params", "--case", "A3", "--json"], capsys)
    rc, out_a, _ = _run(
        ["params", "--a1", "0.004", "--a2", "0.02", "--a3", "0.03", "--mu", "2.2", "--json"], capsys
    )
    assert rc == 0
    a, c = json.loads(out_a), json.loads(out_case)
    a.pop("source"), c.pop("source")
    assert a == c  # the same scene, computed by the same code from the same numbers


def test_params_xi_route_and_eps_over_r(capsys):
    _, out_case, _ = _run(["params", "--case", "A4", "--json"], capsys)
    case = json.loads(out_case)
    argv = ["params", "--xi1", repr(case["xi1"]), "--xi2", repr(case["xi2"]), "--mu", "1.6"]
    rc, out, _ = _run([*argv, "--json"], capsys)
    d = json.loads(out)
    assert rc == 0 and d["a"] is None  # the a's need eps / R, which the xi's do not carry
    # Both conditions fail for A4 (the seed).
    assert d["monotonicity"]["holds"] is False and d["jump_to_contact"]["holds"] is False
    assert d["guduru_valid"] is False
    rc, out, _ = _run([*argv, "--eps-over-r", repr(case["a"]["eps_over_r"]), "--json"], capsys)
    a = json.loads(out)["a"]
    # xi -> a with the case's eps / R gives the seed's a's back (float round trip: 1e-12).
    for k, want in (("a1", 0.08), ("a2", 0.007), ("a3", 0.025)):
        assert a[k] == pytest.approx(want, rel=1e-12), k


def test_params_table(capsys):
    rc, out, err = _run(["params", "--case", "A3"], capsys)
    assert rc == 0 and err == ""
    assert "monotonicity" in out and "jump to contact" in out and "a1" in out
    assert "27.5582" in out  # xi1 to 6 significant digits


def test_params_smooth_sphere_json_has_no_infinity(capsys):
    rc, out, _ = _run(["params", "--xi1", "0", "--xi2", "0", "--mu", "1", "--json"], capsys)
    assert rc == 0
    d = json.loads(out, parse_constant=lambda s: pytest.fail(f"non-JSON constant {s}"))
    assert d["wavelength"] is None and d["jump_to_contact"]["value"] is None  # inf -> null


# --- ripple analytic ------------------------------------------------------------------------------


def test_analytic_jkr_json(capsys):
    rc, out, err = _run(["analytic", "--xi1", "0", "--xi2", "0", "--json"], capsys)
    assert rc == 0 and err == ""
    d = json.loads(out)
    # Closed forms of (A4); the module finds them by brentq/Gauss-Legendre to ~1e-13.
    assert d["load_control_pull_off_force"] == pytest.approx(0.5, abs=1e-12)
    assert d["pull_off_force"] == pytest.approx(0.5, abs=1e-12)
    assert d["dissipated_energy"] == pytest.approx(0.20431, abs=5e-6)  # 5 printed decimals
    assert d["detach_delta"] == pytest.approx(-0.4368, abs=5e-5)  # 4 printed decimals
    assert d["n_jumps"] == 2 and d["valid"] is True
    assert d["units"]["force"] == "3 pi R w"


@pytest.mark.parametrize("case", ["A2", "A3"])
def test_analytic_seed_cases(case, capsys):
    # The CLI prints what the API computes (the physics is pinned in tests/test_reference.py:
    # test_seed_cases_published_pull_off); JSON carries full precision.
    rc, out, _ = _run(["analytic", "--case", case, "--json"], capsys)
    d = json.loads(out)
    assert rc == 0
    s = seed_case(case)
    cy = analytic_cycle(s.xi1, s.xi2, delta_max=s.delta_max)
    assert d["load_control_pull_off_force"] == guduru_pull_off_load_control(s.xi1, s.xi2)
    assert d["pull_off_force"] == cy.pull_off_force
    assert d["dissipated_energy"] == cy.dissipated_energy
    assert d["valid"] is cy.validity.valid is True


def test_analytic_flags_invalid_case(capsys):
    rc, out, _ = _run(["analytic", "--case", "A4"], capsys)
    assert rc == 0
    assert "NOT valid" in out  # Guduru's result is reported but flagged


def test_analytic_curves(capsys):
    rc, out, _ = _run(["analytic", "--xi1", "0", "--xi2", "0", "--curves", "--json"], capsys)
    d = json.loads(out)
    assert rc == 0 and len(d["approach"]["delta"]) == len(d["approach"]["force"]) > 10
    assert d["approach"]["delta"][-1] == pytest.approx(1.0, abs=1e-12)  # ends at delta_max


# --- bad arguments --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (
            ["params", "--xi1", "3", "--xi2", "0.1", "--mu", "-1"],
            ["mu", f"(0, {RANGES['mu'][1]:g}]"],
        ),  # the range as solver.params states it
        (["params", "--xi1", "3", "--xi2", "0.1", "--mu", "nan"], ["mu", "not finite"]),
        (["params", "--xi1", "300", "--xi2", "0.1", "--mu", "1"], ["xi1", "[0, 200]"]),
        (["params", "--a1", "0.004", "--a2", "0", "--a3", "0.03", "--mu", "1"], ["a2", "(0, inf)"]),
        (["params", "--a1", "0.004", "--a2", "0.02", "--mu", "1"], ["--a3"]),
        (["params", "--case", "A2", "--xi1", "3"], ["exactly one way"]),
        (["params"], ["exactly one way"]),
        (["params", "--case", "A2", "--mu", "2"], ["--mu"]),
        (["analytic", "--xi1", "3"], ["--xi2"]),
        (["analytic", "--xi1", "0", "--xi2", "0", "--delta-max", "0"], ["delta_max", "(0, 5]"]),
        (["analytic", "--xi1", "0", "--xi2", "0.3"], ["xi1 = 0"]),
    ],
)
def test_bad_values_give_one_line(argv, words, capsys):
    rc, out, err = _run(argv, capsys)
    assert rc == 2 and out == ""
    _one_line_error(err, f"ripple {argv[0]}: error:", *words)


@pytest.mark.parametrize(
    "argv",
    [
        ["params", "--mu", "abc", "--xi1", "1", "--xi2", "0"],
        ["params", "--case", "A9"],
        ["analytic", "--xi1", "one", "--xi2", "0"],
        ["analytic", "--bogus"],
    ],
)
def test_argparse_errors_give_one_line(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    _, err = capsys.readouterr()
    _one_line_error(err, "error:")


# --- the installed console script -----------------------------------------------------------------


def _ripple_command() -> list[str]:
    # The venv's bin directory need not be on PATH (python -m pytest from an unactivated venv).
    exe = shutil.which("ripple") or shutil.which("ripple", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "study.cli"]


def test_console_script(tmp_path):
    cmd = _ripple_command()
    ok = subprocess.run(
        [*cmd, "analytic", "--xi1", "0", "--xi2", "0", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,  # not the repo: the installed package must work on its own
    )
    assert ok.returncode == 0, ok.stderr
    assert math.isclose(json.loads(ok.stdout)["pull_off_force"], 0.5, abs_tol=1e-12)  # JKR
    bad = subprocess.run(
        [*cmd, "params", "--xi1", "3", "--xi2", "0.1", "--mu", "0"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    _one_line_error(bad.stderr, "ripple params: error:", "mu")
