"""The conformance file for other implementations of ``docs/surrogate-format.md``
(``tests/data/surrogate-conformance.json``): the numpy evaluator, the package's own
``Surrogate.predict`` and a JavaScript evaluator written from the page alone
(``examples/surrogate_eval.js``, where node is installed) reproduce it, refused inputs are
refused, and the page names every constant and output key the file uses."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from study.surrogate import eval as ev
from study.surrogate import from_json
from study.surrogate.surface import check_query, read_surface

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "surrogate-format.md"
CONF = json.loads((DATA / "surrogate-conformance.json").read_text())


def _query(entry: dict) -> tuple[np.ndarray, dict]:
    """The cases' inputs (xi1, xi2, mu) and, for a model with a fourth input, its delta_max."""
    pts = np.array([[c["xi1"], c["xi2"], c["mu"]] for c in entry["cases"]])
    if "delta_max" in entry["cases"][0]:
        return pts, {"delta_max": np.array([c["delta_max"] for c in entry["cases"]])}
    return pts, {}


def _refused(r: dict) -> tuple[list, dict]:
    return r["input"][:3], ({"delta_max": r["input"][3]} if len(r["input"]) > 3 else {})


def _agree(got: dict, exp: dict, where: str) -> None:
    assert list(got) == list(exp), where
    for k, e in exp.items():
        g = got[k]
        if e is None:  # W_d of a model without a W_d GP: null (NaN in numpy)
            assert g is None or math.isnan(g), (where, k, g)
        elif isinstance(e, bool) or isinstance(e, list):
            assert g == e, (where, k, g, e)
        else:
            assert math.isclose(g, e, rel_tol=CONF["rtol"], abs_tol=CONF["atol"]), (where, k, g, e)


@pytest.mark.parametrize("entry", CONF["models"], ids=lambda m: m["name"])
def test_numpy_evaluator_reproduces_the_conformance_file(entry):
    model = ev.check(json.loads(json.dumps(entry["model"])))
    pts, dm = _query(entry)
    for i, (got, exp) in enumerate(zip(ev.records(ev.predict(model, *pts.T, **dm)),
                                       entry["cases"], strict=True)):  # fmt: skip
        _agree(got, exp, f"{entry['name']} case {i}")
    for r in entry["refused"]:
        args, kw = _refused(r)
        with pytest.raises(ValueError, match=r["error"]):
            ev.predict(model, *args, **kw)
    # format 5: the surface the model describes, and queries about another one refused
    assert read_surface(model) == entry["surface"]
    check_query(model, entry["surface"]["kind"], entry["surface"]["offset"])
    for r in entry["surface_refused"]:
        with pytest.raises(ValueError, match=re.escape(r["error"])):
            check_query(model, r["surface"], r["offset"])


@pytest.mark.parametrize("entry", CONF["models"], ids=lambda m: m["name"])
def test_package_prediction_reproduces_the_conformance_file(entry):
    """scikit-learn's GP (the package's Surrogate) gives the same numbers to the file's
    tolerance: the file pins the package, not only the evaluator."""
    model = from_json(entry["model"])
    pts, dm = _query(entry)
    for i, (got, exp) in enumerate(zip(model.predict(*pts.T, **dm).records(), entry["cases"],
                                       strict=True)):  # fmt: skip
        _agree({k: got[k] for k in exp}, exp, f"{entry['name']} case {i}")
    for r in entry["refused"]:
        args, kw = _refused(r)
        with pytest.raises(ValueError, match=r["error"]):
            model.predict(*args, **kw)
    assert model.surface == entry["surface"]


def test_the_page_states_what_the_file_uses():
    text = DOC.read_text()
    assert repr(CONF["z95"]) in text and CONF["z95"] == ev.Z95
    assert "1e-9" in text and CONF["box_tolerance"] == ev.BOX_TOL == 1e-9
    assert CONF["output_keys"] == list(ev.OUTPUT_KEYS)
    for key in CONF["output_keys"]:
        assert f"`{key}`" in text, key
    assert "surrogate-conformance.json" in text


@pytest.mark.skipif(shutil.which("node") is None, reason="node (JavaScript) is not on this machine")
def test_javascript_evaluator_written_from_the_page():
    """``examples/surrogate_eval.js``, written from docs/surrogate-format.md, passes the file."""
    driver = (
        "const {predict, checkSurface, surfaceOf} = require(process.argv[1]);"
        "const c = JSON.parse(require('fs').readFileSync(process.argv[2], 'utf8'));"
        "console.log(JSON.stringify(c.models.map((m) => ({"
        "  cases: m.cases.map((q) => predict(m.model, q.xi1, q.xi2, q.mu, q.delta_max)),"
        "  refused: m.refused.map((r) => { try { predict(m.model, ...r.input); return null; }"
        "                                 catch (e) { return e.message; } }),"
        "  surface: surfaceOf(m.model),"
        "  surface_refused: m.surface_refused.map((r) => {"
        "    try { checkSurface(m.model, r.surface, r.offset); return null; }"
        "    catch (e) { return e.message; } })}))));"
    )
    out = subprocess.run(
        ["node", "-e", driver, str(REPO / "examples" / "surrogate_eval.js"),
         str(DATA / "surrogate-conformance.json")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    for entry, got in zip(CONF["models"], json.loads(out.stdout), strict=True):
        for i, (g, e) in enumerate(zip(got["cases"], entry["cases"], strict=True)):
            _agree(g, e, f"javascript {entry['name']} case {i}")
        for msg, r in zip(got["refused"], entry["refused"], strict=True):
            assert msg is not None and r["error"] in msg
        assert got["surface"] == entry["surface"], entry["name"]
        for msg, r in zip(got["surface_refused"], entry["surface_refused"], strict=True):
            assert msg is not None and msg.startswith(r["error"]), (msg, r)


@pytest.mark.skipif(shutil.which("node") is None, reason="node (JavaScript) is not on this machine")
@pytest.mark.parametrize(
    ("schema", "error"),
    [
        ({"name": "ripple-adhesion-surrogate", "version": 9}, "schema version 9 is not supported"),
        ({"name": "another-format", "version": 8}, "schema name is"),
        (None, "schema name is|missing 'schema'"),
    ],
)
def test_javascript_evaluator_refuses_another_schema(schema, error):
    """The page's rule ("Top level"): a reader refuses a schema name or version it does not
    know; the JavaScript evaluator, as the numpy one (``ev.check``), before any number."""
    model = json.loads(json.dumps(CONF["models"][-1]["model"]))
    if schema is None:
        del model["schema"]
    else:
        model["schema"] = schema
    c = CONF["models"][-1]["cases"][0]
    driver = (
        "const {predict} = require(process.argv[1]);"
        "const m = JSON.parse(process.argv[2]);"
        "try { predict(m, ...JSON.parse(process.argv[3])); console.log('answered'); }"
        "catch (e) { console.log(e.message); }"
    )
    out = subprocess.run(
        ["node", "-e", driver, str(REPO / "examples" / "surrogate_eval.js"), json.dumps(model),
         json.dumps([c["xi1"], c["xi2"], c["mu"]])],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert re.match(error, out.stdout), out.stdout
    with pytest.raises(ValueError, match=error):
        ev.check(model)
