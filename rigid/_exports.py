"""A package's exports, written once: as imports, eager or (PEP 562) on first use.

An eager package (``rigid.io``, ``rigid.estimate``, ``rigid.identify``, ``rigid.diagnose``)
imports its names and takes ``__all__ = public(globals())``.  A function that shares its
module's name (``rigid.identify.identify``) is bound after the module, so it wins.

A lazy package (``rigid``, ``rigid.model``, ``rigid.report``, ``rigid.history``: ``import rigid``
and ``rigid --version`` import them, and their names pull in numpy, scipy, numba, pandas or
SQLAlchemy) writes its exports as the imports of an ``if TYPE_CHECKING:`` block, what a type
checker reads, and calls :func:`lazy_package`, which reads that block from the package's
source and gives the package its ``__all__`` and the module ``__getattr__`` and ``__dir__``
of PEP 562: a name is imported on first use, then kept.  A submodule that is not an export is
imported on attribute access too (``rigid.model.paramfile`` after ``import rigid.model``).

An export of a lazy package named as the submodule it comes from (``rigid.model.modes``,
``rigid.model.simulate``, ``rigid.history.trend``) would lose its name to the submodule once
that is imported (``from rigid.model.modes import ModeSet``), since the import system binds a
newly loaded submodule to its package.  Such a submodule is put in :data:`sys.modules`
beforehand, unexecuted, with a ``__getattr__`` of its own that executes it on first use; an
import then finds it there and leaves the package's name to the package's ``__getattr__``,
which gives the function.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
import threading
import types
from collections.abc import Callable, Mapping

__all__ = ["public", "lazy_package"]


def public(namespace: Mapping[str, object]) -> list[str]:
    """The names of ``namespace`` (a package's ``globals()``) that are exports: not private,
    not a submodule, not ``TYPE_CHECKING``."""
    return [k for k, v in namespace.items()
            if not k.startswith("_") and k != "TYPE_CHECKING" and not isinstance(v, types.ModuleType)]


def _declared(package: str) -> dict[str, tuple[str, str]]:
    """Export -> (module, attribute) from the ``if TYPE_CHECKING:`` imports of ``package``."""
    spec = sys.modules[package].__spec__
    source = spec.loader.get_source(package) if spec is not None and spec.loader is not None else None  # type: ignore[attr-defined]
    if source is None:
        raise ImportError(f"{package}: its source is needed (its exports are read from it)", name=package)
    out: dict[str, tuple[str, str]] = {}
    for node in ast.parse(source).body:
        if not (isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"):
            continue
        for imp in node.body:
            if isinstance(imp, ast.ImportFrom) and imp.module and imp.level == 0:
                out.update({a.asname or a.name: (imp.module, a.name) for a in imp.names})
    return out


def _defer(name: str) -> None:
    """Put the module ``name`` in ``sys.modules`` unexecuted; its first attribute access executes
    it (a PEP 562 ``__getattr__`` of its own, removed once it has run; other threads wait)."""
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        return
    loader = spec.loader
    module = importlib.util.module_from_spec(spec)
    lock = threading.RLock()
    loading = threading.local()

    def __getattr__(attr: str) -> object:
        with lock:
            if module.__dict__.get("__getattr__") is __getattr__ and not getattr(loading, "now", False):
                loading.now = True
                try:
                    loader.exec_module(module)
                except BaseException:
                    sys.modules.pop(name, None)  # as a failed import: the next one starts afresh
                    raise
                finally:
                    loading.now = False
                if module.__dict__.get("__getattr__") is __getattr__:
                    del module.__dict__["__getattr__"]
        if attr in module.__dict__:
            return module.__dict__[attr]
        if getattr(loading, "now", False):  # asked while it runs (a circular import)
            raise AttributeError(f"partially initialized module {name!r} has no attribute {attr!r}")
        return getattr(module, attr)

    module.__dict__["__getattr__"] = __getattr__
    sys.modules[name] = module


def lazy_package(package: str) -> tuple[list[str], Callable[[str], object], Callable[[], list[str]]]:
    """``__all__``, ``__getattr__`` and ``__dir__`` of the lazy package ``package`` (its
    ``__name__``; called at the end of its ``__init__``).

    ``__all__`` is the imports of its ``if TYPE_CHECKING:`` block followed by the package's own
    public names (:func:`public`).
    """
    pkg = sys.modules[package]
    exports = _declared(package)
    for name, (module, _) in exports.items():
        if module == f"{package}.{name}" and module not in sys.modules:
            _defer(module)

    def __getattr__(name: str) -> object:
        if name in exports:
            module, attr = exports[name]
            value = getattr(importlib.import_module(module), attr)
            setattr(pkg, name, value)
            return value
        if not name.startswith("__") and importlib.util.find_spec(f"{package}.{name}") is not None:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(vars(pkg)) | set(exports))

    return [*exports, *public(vars(pkg))], __getattr__, __dir__
