"""The compiled kernels' cache, invalidated by a change to any source their code can depend on.

numba's on-disk cache (``cache=True``) stamps each function's compiled code with its own source
file alone: a change to a function or a constant defined in another file is not seen (numba's
"Notes on Caching", its known limitations). A kernel that calls a kernel of another module, or
reads one of its constants, links that code into its own, so it keeps the old code after the
other module changes. In a git checkout or an editable install, a ``git pull`` or a local edit
that changes one kernel module then gives its callers' old numbers, silently.

:func:`install` puts :class:`KernelSourcesLocator` first among numba's cache locators for the
functions of one package: each one's stamp is numba's own (its file) together with a fingerprint
of every module of the package that imports numba and every module of the package they import,
transitively (:func:`kernel_sources`). A change to any of them recompiles every kernel of the
package once; a change elsewhere (the command line, the report) recompiles nothing. The imports
are read from the sources by a regular expression, so nothing is imported to find them. The
cache stays where numba puts it. ``NUMBA_CACHE_LOCATOR_CLASSES``, numba's override of the
locators, takes precedence over this one.
"""

from __future__ import annotations

import functools
import hashlib
import re
from pathlib import Path
from typing import Any

from numba.core import caching

__all__ = ["KernelSourcesLocator", "install", "kernel_sources"]

# ``from PKG.x import a, b`` (also parenthesised over several lines) and ``import PKG.x``
_IMPORT = (
    r"^[ \t]*(?:from[ \t]+({0}(?:\.\w+)*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#]*)"
    r"|import[ \t]+({0}(?:\.\w+)*))"
)

_USES_NUMBA = re.compile(r"^[ \t]*(?:import|from)[ \t]+numba\b", re.M)

# numba 0.68 names it CacheImpl; the older releases of the pinned range, _CacheImpl
_CACHE_IMPL: Any = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # type: ignore[attr-defined]


def _modules(root: Path) -> dict[str, Path]:
    """The package's modules by dotted name (``root`` is the package's directory)."""
    out = {}
    for path in root.rglob("*.py"):
        parts = path.relative_to(root.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


@functools.cache
def _import_pattern(package: str) -> re.Pattern[str]:
    return re.compile(_IMPORT.format(re.escape(package)), re.M)


def _uses_numba(source: str) -> bool:
    # the substring first: the pattern alone takes 20 times as long over the whole package
    return ("import numba" in source or "from numba" in source) and bool(_USES_NUMBA.search(source))


def _imported(source: str, package: str, modules: dict[str, Path]) -> set[str]:
    """The package's modules that ``source`` imports: ``import m``, ``from m import name``, and
    ``from p import m`` for a submodule ``m`` (then ``p`` only where a name is not a module)."""
    out = set()
    for base, names, plain in _import_pattern(package).findall(source):
        if plain:
            out.add(plain)
            continue
        named = [n for n in re.findall(r"\w+", names) if n != "as"]
        submodules = {f"{base}.{n}" for n in named} & modules.keys()
        out |= submodules
        if len(submodules) < len(named):
            out.add(base)
    return out & modules.keys()


@functools.cache
def kernel_sources(root: Path) -> tuple[Path, ...]:
    """The sources the compiled code of the package at ``root`` can depend on: each module that
    imports numba and each module of the package they import, transitively; sorted."""
    modules = _modules(root)
    text = {name: path.read_text(encoding="utf-8") for name, path in modules.items()}
    todo = [name for name, source in text.items() if _uses_numba(source)]
    seen = set(todo)
    while todo:
        for name in _imported(text[todo.pop()], root.name, modules) - seen:
            seen.add(name)
            todo.append(name)
    return tuple(sorted(modules[name] for name in seen))


@functools.cache
def _fingerprint(root: Path) -> str:
    digest = hashlib.sha256()
    for path in kernel_sources(root):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


class KernelSourcesLocator(caching._CacheLocator):
    """numba's own locator for a function of the package at :attr:`root`, with the package's
    fingerprint added to its source stamp; other functions are left to numba's locators."""

    root: Path

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def ensure_cache_path(self) -> None:
        self._inner.ensure_cache_path()

    def get_cache_path(self) -> str:
        return str(self._inner.get_cache_path())

    def get_source_stamp(self) -> Any:
        return self._inner.get_source_stamp(), _fingerprint(self.root)

    def get_disambiguator(self) -> str:
        return str(self._inner.get_disambiguator())

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> KernelSourcesLocator | None:
        if not Path(py_file).resolve().is_relative_to(cls.root):
            return None
        for locator in _CACHE_IMPL._locator_classes:
            if issubclass(locator, KernelSourcesLocator):
                continue
            inner = locator.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner)
        return None


def install(root: Path) -> type[KernelSourcesLocator]:
    """Make the cached code of every function defined under ``root`` (a package's directory)
    depend on :func:`kernel_sources`; once per root. Returns the locator class."""
    root = Path(root).resolve()
    for locator in _CACHE_IMPL._locator_classes:
        if issubclass(locator, KernelSourcesLocator) and locator.root == root:
            return locator
    locator = type(f"KernelSourcesLocator_{root.name}", (KernelSourcesLocator,), {"root": root})
    _CACHE_IMPL._locator_classes.insert(0, locator)
    return locator


#: flexhdp's own kernels; each module that defines one imports this module first.
install(Path(__file__).resolve().parent)
