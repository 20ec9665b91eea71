"""Stage packages that say how to call their verb when called themselves.

``rigid.identify`` is a package, and so is ``rigid.diagnose``: once imported, ``rigid.identify``
names the package, not the function inside it, and ``rigid.identify(logs)`` would fail with
"'module' object is not callable".  The verbs are exported at the top level under names that do
not collide (``rigid.identify_log``, ``rigid.diagnose_log``, ``rigid.calibrate_model``); a stage
package marked with :func:`callable_stage` answers a call with a :class:`TypeError` naming them.
"""

from __future__ import annotations

import sys
import types
from typing import NoReturn

__all__ = ["callable_stage"]


class _StagePackage(types.ModuleType):
    _rigid_verb: tuple[str, str] = ("", "")

    def __call__(self, *args: object, **kwargs: object) -> NoReturn:
        verb, func = self._rigid_verb
        raise TypeError(f"{self.__name__} is a package, not a function: call rigid.{verb}(...) "
                        f"or `from {self.__name__} import {func}`")


def callable_stage(module_name: str, *, verb: str, func: str) -> None:
    """Make the already imported package ``module_name`` answer a call with a helpful TypeError."""
    mod = sys.modules[module_name]
    mod.__class__ = _StagePackage
    mod._rigid_verb = (verb, func)  # type: ignore[attr-defined]
