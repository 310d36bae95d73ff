"""Helpers the store's tests share (test_store.py, test_sweep.py): reading a store as a user does."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import xarray as xr


def plain_open(path) -> xr.Dataset:
    """``xarray.open_zarr(path)`` as a user types it, with every warning an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return xr.open_zarr(str(path))


def is_consolidated(path) -> bool:
    """Whether the store's root ``zarr.json`` carries consolidated metadata."""
    doc = json.loads((Path(path) / "zarr.json").read_text(encoding="utf-8"))
    return doc.get("consolidated_metadata") is not None
