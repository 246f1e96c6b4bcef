"""Names a package exports but imports only when first used (PEP 562).

``import flexhdp`` and ``flexhdp --help`` should not wait for numba to compile the plants or for
the training modules: a package lists its exports and the module each lives in, and
:func:`lazy_exports` gives the module-level ``__getattr__`` and ``__dir__`` that import a name
on first use and keep it in the package's namespace from then on.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, namespace: dict[str, Any], modules: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` of ``package`` for the names of ``modules`` (name -> module
    below the package); ``namespace`` is the package's ``globals()``."""

    def getattr_(name: str) -> Any:
        module = modules.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value
        return value

    def dir_() -> list[str]:
        return sorted({*namespace, *modules})

    return getattr_, dir_
