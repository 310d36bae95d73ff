"""Which surface a surrogate describes: the model file's ``surface`` block, and the refusal of a
query about another one (standard library only: the query path imports it).

Units contract: the offset (the sphere axis minus the surface's origin: a crest line of
waviness, the ripples' centre) in sqrt(R eps), as :class:`solver.surface.Scene2D`'s.

A model file of format 5 names its surface, ``{"surface": {"kind": "waviness", "offset": [x,
y]}}`` (docs/surrogate-format.md, "Surface"); a file of an earlier format, written before studies
could ask for another surface, describes concentric ripples under a centred sphere.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

__all__ = ["DEFAULT", "KINDS", "check_query", "figure_title", "read_surface", "surface_block"]

#: The surfaces a study (and so a model) may describe (:data:`solver.surface.SURFACES` less the
#: height map, which no study sweeps).
KINDS = ("concentric", "waviness")
#: What a file without a ``surface`` block describes.
DEFAULT = {"kind": "concentric", "offset": [0.0, 0.0]}
#: Offsets equal within this (sqrt(R eps)) are one offset: a study's values are written once and
#: read back, so only round-off separates them.
OFFSET_TOL = 1e-12


def surface_block(kind: str = "concentric", offset: Sequence[float] = (0.0, 0.0)) -> dict:
    """The model file's ``surface`` block, checked.

    Raises
    ------
    ValueError
        ``kind`` not one of :data:`KINDS`, or an offset that is not two finite numbers.

    Examples
    --------
    >>> surface_block("waviness", (0.5, 0))
    {'kind': 'waviness', 'offset': [0.5, 0.0]}
    """
    if kind not in KINDS:
        raise ValueError(f"surface = {kind!r} is not one of {', '.join(KINDS)}")
    off = [float(v) for v in offset]
    if len(off) != 2 or not all(math.isfinite(v) for v in off):
        raise ValueError(f"offset = {list(offset)!r} must be two finite numbers [x, y]")
    return {"kind": kind, "offset": off}


def read_surface(obj: Mapping) -> dict:
    """The ``surface`` block of a model file's JSON object (:data:`DEFAULT` where it has none).

    Raises
    ------
    ValueError
        A block that is not ``{"kind": one of KINDS, "offset": [x, y]}``.

    Examples
    --------
    >>> read_surface({"schema": {"version": 4}})
    {'kind': 'concentric', 'offset': [0.0, 0.0]}
    """
    block = obj.get("surface")
    if block is None:
        return dict(DEFAULT, offset=list(DEFAULT["offset"]))
    if not isinstance(block, Mapping) or "kind" not in block:
        raise ValueError(f"surface = {block!r} must be {{'kind': ..., 'offset': [x, y]}}")
    return surface_block(block["kind"], block.get("offset", (0.0, 0.0)))


def _describe(block: Mapping) -> str:
    x, y = block["offset"]
    at = "" if (x, y) == (0.0, 0.0) else f" with the sphere offset by ({x:g}, {y:g})"
    return f"{block['kind']}{at}"


def check_query(obj: Mapping, kind: str | None, offset: Sequence[float] | None = None) -> None:
    """Refuse, in one line, a query about another surface than the model's.

    ``kind`` None and ``offset`` None ask for the concentric, centred surface (what a query
    meant before models could describe another); an ``offset`` of one value is ``(x, 0)``.

    Raises
    ------
    ValueError
        The model describes another surface or offset (the message names both and the options
        that match the model).

    Examples
    --------
    >>> check_query({"surface": {"kind": "waviness", "offset": [0, 0]}}, "waviness")
    >>> check_query({"surface": {"kind": "waviness", "offset": [0, 0]}}, None)
    Traceback (most recent call last):
        ...
    ValueError: surface: this model describes waviness, the query asks for concentric (add --surface waviness, or query a model fitted to a concentric study)
    """
    have = read_surface(obj)
    off = [0.0, 0.0] if offset is None else [float(v) for v in (*offset, 0.0)][:2]
    want = {"kind": kind or "concentric", "offset": off}
    same_offset = all(abs(a - b) <= OFFSET_TOL for a, b in zip(have["offset"], off, strict=True))
    if have["kind"] == want["kind"] and same_offset:
        return
    opts = f"--surface {have['kind']}"
    if have["offset"] != [0.0, 0.0]:
        opts += " --offset " + " ".join(f"{v:g}" for v in have["offset"])
    raise ValueError(
        f"surface: this model describes {_describe(have)}, the query asks for {_describe(want)} "
        f"(add {opts}, or query a model fitted to a {_describe(want)} study)"
    )


def figure_title(block: Mapping | None) -> str:
    """The start of a figure's title for a model of this surface ("Rippled sphere" for the
    concentric, centred one, as before models could describe another).

    Examples
    --------
    >>> figure_title({"kind": "waviness", "offset": [0.5, 0.0]})
    'Sphere on straight ripples (waviness), offset (0.5, 0)'
    """
    b = read_surface({"surface": block})
    head = (
        "Rippled sphere" if b["kind"] == "concentric" else "Sphere on straight ripples (waviness)"
    )
    x, y = b["offset"]
    return head if (x, y) == (0.0, 0.0) else f"{head}, offset ({x:g}, {y:g})"
