"""Reading a measured curve and refusing bad records (study.fit_curve.data, .checks): each refusal
is one line naming the row or the column, and each is checked to fire on its own defect only."""

from __future__ import annotations

import numpy as np
import pytest

from solver.status import (
    FIT_LOAD_SCALE,
    FIT_NAN,
    FIT_NO_DETACHMENT,
    FIT_NON_MONOTONE,
    FIT_TOO_FEW,
    FIT_UNIT,
)
from study.fit_curve.checks import MIN_RETRACTION, check
from study.fit_curve.data import from_arrays, read_csv
from study.fit_curve.model import Geometry
from study.fit_curve.synthetic import closed_form_record

R = 1e-3
GEOM = Geometry(R)


@pytest.fixture(scope="module")
def record():
    """A clean JKR record (w = 0.05 J/m^2, E* = 1 MPa, R = 1 mm), 60 rows each way."""
    return closed_form_record(GEOM, w=0.05, e=1e6, z0=1e-6, n=60)


def _write(tmp_path, m, header="displacement_um,load_mN", scale=(1e6, 1e3), name="c.csv"):
    p = tmp_path / name
    rows = "\n".join(
        f"{float(z * scale[0])!r},{float(f * scale[1])!r}" for z, f in zip(m.z, m.f, strict=True)
    )
    p.write_text(f"# a comment line\n{header}\n{rows}\n")
    return p


def _code(exc_info) -> str:
    return exc_info.value.args[0].code


def test_clean_record_passes_and_units_convert(tmp_path, record):
    m = read_csv(_write(tmp_path, record))
    # the CSV holds repr() of the SI values times 1e6 / 1e3: back in SI to rounding
    np.testing.assert_allclose(m.z, record.z, rtol=1e-12, atol=1e-21)
    np.testing.assert_allclose(m.f, record.f, rtol=1e-12, atol=1e-18)
    assert m.line[0] == 3  # the comment and the header come first
    assert check(m, R) == []
    # approach up to the deepest row, retraction after it: the direction of motion
    assert np.all(np.diff(m.z[m.approach_slice]) > 0)
    assert np.all(np.diff(m.z[m.retraction_slice]) < 0)


def test_unit_flag_overrides_and_missing_unit_refused(tmp_path, record):
    p = _write(tmp_path, record, header="displacement,load", scale=(1e9, 1e6))
    with pytest.raises(ValueError, match="column 'displacement'") as e:
        read_csv(p)
    assert _code(e) == FIT_UNIT
    m = read_csv(p, displacement_unit="nm", load_unit="uN")
    np.testing.assert_allclose(m.f, record.f, rtol=1e-12, atol=1e-18)


def test_nan_row_named(tmp_path, record):
    p = _write(tmp_path, record)
    lines = p.read_text().splitlines()
    lines[7] = lines[7].split(",")[0] + ",nan"  # the 8th line of the file
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"line 8 of .*column 'load_mN'") as e:
        read_csv(p)
    assert _code(e) == FIT_NAN


def test_non_monotone_stage_named(record):
    z = record.z.copy()
    z[20] = z[18]  # the stage steps back during the approach at row 21
    with pytest.raises(
        ValueError, match="row 21 of arrays: the stage moves back during the approach"
    ) as e:
        check(from_arrays(z, record.f), R)
    assert _code(e) == FIT_NON_MONOTONE


def test_too_few_retraction_points(record):
    n = record.n_approach + MIN_RETRACTION - 1
    with pytest.raises(ValueError, match=f"retraction has {MIN_RETRACTION - 1} points") as e:
        check(from_arrays(record.z[:n], record.f[:n]), R)
    assert _code(e) == FIT_TOO_FEW


def test_no_detachment(record):
    # stop the retraction at its deepest tension: still in contact
    k = record.n_approach + int(np.argmin(record.f[record.retraction_slice]))
    with pytest.raises(ValueError, match="no detachment") as e:
        check(from_arrays(record.z[: k + 1], record.f[: k + 1]), R)
    assert _code(e) == FIT_NO_DETACHMENT


def test_load_in_wrong_unit_warned(record):
    # a load written in mN but read as N: 10^3 too large, w ~ 50 J/m^2 for this sphere
    flags = check(from_arrays(record.z, record.f * 1e3), R)
    assert [f.code for f in flags] == [FIT_LOAD_SCALE]
    assert "column 'load'" in flags[0] and "too large" in flags[0]
    # and 10^3 too small
    assert [f.code for f in check(from_arrays(record.z, record.f * 1e-3), R)] == [FIT_LOAD_SCALE]
