"""Read-only result containers of :func:`rigid.identify.identify`.

:class:`Modes` holds the mechanical and the integrated modes; :class:`ReadOnlyMap` the
parameters (name -> :class:`~rigid.identify.params.ParameterEstimate`) and the other
name-keyed results.  Both are :class:`collections.abc.Mapping`, so code that reads
``idn.modes["mechanical"]`` or ``idn.parameters["mass_kg"]`` and iterates ``.items()`` keeps
working, while nothing can change a result after the fact.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Generic, TypeVar

from rigid.identify.modal import IdentifiedMode

__all__ = ["Modes", "ReadOnlyMap", "MODE_KINDS"]

#: the keys of :class:`Modes`, in report order
MODE_KINDS = ("mechanical", "integrated")

V = TypeVar("V")


@dataclass(frozen=True, slots=True)
class Modes(Mapping[str, tuple[IdentifiedMode, ...]]):
    """Identified modes: ``mechanical`` and ``integrated``, each ascending in frequency.

    Modes that the logs cannot determine come last, with ``freq_hz`` None and the reason.
    Also a read-only mapping ``{"mechanical": (...), "integrated": (...)}``.
    """

    mechanical: tuple[IdentifiedMode, ...] = ()
    integrated: tuple[IdentifiedMode, ...] = ()

    def __getitem__(self, kind: str) -> tuple[IdentifiedMode, ...]:
        if kind not in MODE_KINDS:
            raise KeyError(kind)
        return self.mechanical if kind == "mechanical" else self.integrated

    def __iter__(self) -> Iterator[str]:
        return iter(MODE_KINDS)

    def __len__(self) -> int:
        return len(MODE_KINDS)

    def to_json(self) -> dict[str, list[dict]]:
        """``{"mechanical": [mode JSON, ...], "integrated": [...]}`` (the report's ``modes``)."""
        return {k: [m.to_json() for m in self[k]] for k in MODE_KINDS}


class ReadOnlyMap(Mapping[str, V], Generic[V]):
    """An immutable, picklable view of a dict (insertion order kept)."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, V] | None = None) -> None:
        object.__setattr__(self, "_data", dict(data or {}))

    def __getitem__(self, key: str) -> V:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._data!r})"

    def __reduce__(self) -> tuple:
        return (type(self), (self._data,))
