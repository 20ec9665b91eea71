"""Packages whose names are imported on first use (PEP 562), so that ``import rigid.model`` or
``rigid --version`` does not pull in scipy, numba, pandas or matplotlib.

A package calls :func:`lazy_exports` with the names it exports and the module each lives in.
``from rigid.model import simulate``, ``rigid.model.simulate(...)``, ``dir(rigid.model)`` and
``from rigid.model import *`` behave as with eager imports, including the names that are also
a submodule's (``rigid.model.modes`` is the function, as before, even after
``import rigid.model.modes``).  A submodule that is not an export is imported on attribute
access (``rigid.io.check`` after ``import rigid.io``), as eager imports used to provide.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from collections.abc import Mapping

__all__ = ["lazy_exports"]


def _resolve(package: str, exports: Mapping[str, str], name: str) -> object:
    target = exports[name]
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr or name)


def lazy_exports(package: str, exports: Mapping[str, str]) -> None:
    """Make the package ``package`` (already in ``sys.modules``) import ``exports`` on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : mapping of str to str
        Exported name -> ``"module"`` (the attribute of the same name) or ``"module:attr"``.
    """
    mod = sys.modules[package]
    exports = dict(exports)
    base = type(mod)

    class _LazyPackage(base):  # type: ignore[misc, valid-type]
        def __getattr__(self, name: str) -> object:
            if name in exports:
                value = _resolve(package, exports, name)
                types.ModuleType.__setattr__(self, name, value)
                return value
            if not name.startswith("__") and importlib.util.find_spec(f"{package}.{name}") is not None:
                return importlib.import_module(f"{package}.{name}")
            raise AttributeError(f"module {package!r} has no attribute {name!r}")

        def __setattr__(self, name: str, value: object) -> None:
            # the import system binds a freshly loaded submodule to its parent's attribute: where
            # that name is an export (rigid.model.modes, rigid.identify.identify) the export wins
            if (name in exports and isinstance(value, types.ModuleType)
                    and value.__name__ == f"{package}.{name}"):
                value = _resolve(package, exports, name)
            types.ModuleType.__setattr__(self, name, value)

        def __dir__(self) -> list[str]:
            return sorted(set(vars(self)) | set(exports))

    _LazyPackage.__name__ = _LazyPackage.__qualname__ = f"{base.__name__}Lazy"
    mod.__class__ = _LazyPackage
