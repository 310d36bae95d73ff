"""Lazy exports of a package: names looked up in their submodules on first use (PEP 562).

A package ``__init__`` that re-exports its submodules' public names eagerly imports everything they
import (numpy, zarr, matplotlib), even for a caller that wants one light submodule.  With
:func:`lazy_exports` it imports a submodule only when one of its names is first asked for.

No units.  Standard library only.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping


def lazy_exports(
    package: str, exports: Mapping[str, str], namespace: dict
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The module ``__getattr__`` and ``__dir__`` of a package that exports names lazily.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : mapping
        Public name -> the submodule (relative to ``package``) that defines it.
    namespace : dict
        The package's ``globals()``: a name is stored there once looked up, so later look-ups
        skip ``__getattr__``.

    Returns
    -------
    (__getattr__, __dir__)
        Assign both at module level in the package's ``__init__``.

    Examples
    --------
    The package ``json`` exporting ``JSONDecoder`` from its submodule ``decoder``, imported
    on first use and then kept in the namespace:

    >>> import json.decoder
    >>> namespace = {}
    >>> getattr_, dir_ = lazy_exports("json", {"JSONDecoder": "decoder"}, namespace)
    >>> getattr_("JSONDecoder") is json.decoder.JSONDecoder, "JSONDecoder" in namespace
    (True, True)
    >>> getattr_("loads")
    Traceback (most recent call last):
    AttributeError: module 'json' has no attribute 'loads'
    """

    def __getattr__(name: str) -> object:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*namespace, *exports})

    return __getattr__, __dir__
