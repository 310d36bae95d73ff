"""A measured indentation curve: reading the CSV, its units, and approach told from retraction.

Units contract: everything stored is SI. Stage displacement ``z`` in metres, positive towards the
sample (the sphere pushes in as ``z`` grows); load ``f`` in newtons, compressive positive (a
tensile, adhesive load is negative); contact radius ``c`` in metres. A column's unit comes from
its header (``displacement_um``, ``load_mN``, ``contact_radius_um``) or from a flag.

The approach is every row up to the deepest stage position, the retraction every row after it:
the direction of motion tells them apart. The checks of what the rows hold (NaN, a stage that
moves back, no detachment) live in :mod:`study.fit_curve.checks`.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver.status import FIT_NAN, FIT_UNIT, Flag

__all__ = ["LENGTH_UNITS", "LOAD_UNITS", "Measurement", "from_arrays", "read_csv"]

#: Length units a header or flag may name, in metres.
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "nm": 1e-9}
#: Load units, in newtons.
LOAD_UNITS = {"N": 1.0, "mN": 1e-3, "uN": 1e-6, "nN": 1e-9}
#: The columns read, by the start of their header name: (key, unit table).
COLUMNS = {
    "displacement": LENGTH_UNITS,
    "load": LOAD_UNITS,
    "contact_radius": LENGTH_UNITS,
}


@dataclass
class Measurement:
    """One approach-retraction record in SI (module docstring), row by row.

    ``line`` is each row's line number in its file (1-based, the header counted), so a message can
    name it; ``n_approach`` rows are the approach, the rest the retraction.

    Examples
    --------
    >>> m = from_arrays([0.0, 1e-6, 2e-6, 1e-6, 0.0], [0.0, 1e-3, 2e-3, 1e-3, 0.0])
    >>> m.n_approach, m.retraction_slice
    (3, slice(3, 5, None))
    """

    z: np.ndarray
    f: np.ndarray
    c: np.ndarray | None
    line: np.ndarray
    source: str = "arrays"
    columns: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    #: what a message calls a row: its file's ``line``, or an array's ``row``
    row_word: str = "line"

    @property
    def n_approach(self) -> int:
        # the first deepest row ends the approach (a plateau at the top belongs to the retraction)
        return int(np.argmax(self.z)) + 1

    @property
    def approach_slice(self) -> slice:
        return slice(0, self.n_approach)

    @property
    def retraction_slice(self) -> slice:
        return slice(self.n_approach, self.z.size)

    @property
    def direction(self) -> np.ndarray:
        """+1 on the approach, -1 on the retraction, row by row."""
        d = -np.ones(self.z.size, dtype=int)
        d[self.approach_slice] = 1
        return d

    def where(self, i: int) -> str:
        """``line N of SOURCE`` (``row N`` for arrays) for row ``i``."""
        return f"{self.row_word} {int(self.line[i])} of {self.source}"


def _unit(name: str, header: str, table: dict, flag: str | None) -> tuple[str, float]:
    """The unit of column ``header`` (a ``name_unit`` header or the flag), in SI."""
    suffix = header[len(name) :].lstrip("_")
    unit = flag if flag is not None else suffix
    if unit not in table:
        known = ", ".join(table)
        raise ValueError(
            Flag(
                FIT_UNIT,
                f"column '{header}': unit {unit or '(none)'!r} is not one of {known}; name it "
                f"{name}_{next(iter(table))} or pass --{name.replace('_', '-')}-unit",
            )
        )
    return unit, table[unit]


def read_csv(
    path: str | Path,
    displacement_unit: str | None = None,
    load_unit: str | None = None,
    radius_unit: str | None = None,
) -> Measurement:
    """Read a curve: a header row naming ``displacement``, ``load`` and optionally
    ``contact_radius`` (each with its unit as a suffix unless a flag gives it); lines starting
    with ``#`` are comments.

    Raises
    ------
    ValueError
        A missing column, an unknown unit, or a row with NaN or a cell that is no number: the
        message names the column or the line.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "c.csv")
    >>> _ = open(p, "w").write("# made by hand\\ndisplacement_um,load_mN\\n0,0\\n1,1\\n0,0\\n")
    >>> m = read_csv(p)
    >>> m.z.tolist(), m.f.tolist(), m.line.tolist()
    ([0.0, 1e-06, 0.0], [0.0, 0.001, 0.0], [3, 4, 5])
    """
    path = Path(path)
    flags = {"displacement": displacement_unit, "load": load_unit, "contact_radius": radius_unit}
    with path.open(newline="") as fh:
        numbered = [(k + 1, row) for k, row in enumerate(csv.reader(fh))]
    rows = [(n, r) for n, r in numbered if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ValueError(f"{path}: no header row (displacement, load[, contact_radius])")
    header = [h.strip() for h in rows[0][1]]
    cols: dict[str, tuple[int, str, float]] = {}
    for j, h in enumerate(header):
        for name, table in COLUMNS.items():
            if h.lower().startswith(name) and name not in cols:
                _, scale = _unit(name, h, table, flags[name])
                cols[name] = (j, h, scale)
    for need in ("displacement", "load"):
        if need not in cols:
            raise ValueError(
                f"{path}: no '{need}' column in the header {header} (e.g. {need}_"
                f"{next(iter(COLUMNS[need]))})"
            )
    data, lines = [], []
    for n, r in rows[1:]:
        vals = []
        for j, h, scale in cols.values():
            cell = r[j].strip() if j < len(r) else ""
            try:
                v = float(cell)
            except ValueError:
                v = float("nan")
            if not np.isfinite(v):
                raise ValueError(
                    Flag(
                        FIT_NAN,
                        f"line {n} of {path}: column '{h}' holds {cell!r}, not a number;"
                        " remove or repair the row",
                    )
                )
            vals.append(v * scale)
        data.append(vals)
        lines.append(n)
    arr = np.array(data, dtype=float).reshape(-1, len(cols))
    names = list(cols)
    return Measurement(
        z=arr[:, names.index("displacement")],
        f=arr[:, names.index("load")],
        c=arr[:, names.index("contact_radius")] if "contact_radius" in cols else None,
        line=np.asarray(lines, dtype=int),
        source=str(path),
        columns={k: v[1] for k, v in cols.items()},
    )


def from_arrays(z_m, f_n, c_m=None, source: str = "arrays") -> Measurement:
    """A :class:`Measurement` from arrays in SI (the Python API's input).

    Raises
    ------
    ValueError
        Arrays of different lengths, or a NaN (the message names the row).

    Examples
    --------
    >>> from_arrays([0.0, 1e-6], [0.0, float("nan")])
    Traceback (most recent call last):
        ...
    ValueError: row 2 of arrays: load holds nan, not a number; remove or repair the row
    """
    z, f = np.asarray(z_m, dtype=float).ravel(), np.asarray(f_n, dtype=float).ravel()
    c = None if c_m is None else np.asarray(c_m, dtype=float).ravel()
    if f.size != z.size or (c is not None and c.size != z.size):
        raise ValueError("z_m, f_n (and c_m): arrays of one length, one row a sample")
    for name, a in (("displacement", z), ("load", f), ("contact_radius", c)):
        if a is None:
            continue
        bad = np.nonzero(~np.isfinite(a))[0]
        if bad.size:
            raise ValueError(
                Flag(
                    FIT_NAN,
                    f"row {bad[0] + 1} of {source}: {name} holds {a[bad[0]]}, not a "
                    "number; remove or repair the row",
                )
            )
    names = {"displacement": "displacement", "load": "load"}
    if c is not None:
        names["contact_radius"] = "contact_radius"
    return Measurement(
        z=z,
        f=f,
        c=c,
        line=np.arange(1, z.size + 1),
        source=source,
        columns=names,
        row_word="row",
    )
